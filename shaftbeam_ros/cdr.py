# Copyright 2026 shaftbeam_ros contributors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
CDR bytes of the messages on sim_node's hot path, without rclpy's message objects.

At 1-2 kHz, building a ``sensor_msgs/JointState`` object, converting it to C and
serialising it costs more CPU than the physics step (docs/performance.md); so does the
reverse for every command.  This module writes and reads the serialised form directly:
OMG CDR (XCDR1, little endian: encapsulation ``00 01 00 00``), the form rmw_fastrtps_cpp
puts on the wire for ROS 2 types and that ``rclpy.serialization`` produces, which a
publisher can send as ``bytes`` and a ``raw=True`` subscription receives.

- Writers keep one pre-built buffer per message shape (names and frame_id fixed) and only
  overwrite the stamp and the numbers: a few struct calls per message.
- Readers are strict: any bound, alignment, length or encoding problem returns ``None``
  (the caller falls back to ``rclpy.serialization.deserialize_message`` and, if that fails
  too, rejects the message).  A big-endian or XCDR2 payload also returns ``None``.

Pure Python (struct); no rclpy import.  ``test/test_cdr.py`` checks every writer and reader
against rclpy's own serialisation.
"""

import struct

ENCAPSULATION_LE = b'\x00\x01\x00\x00'
_HEADER = 4                       # CDR alignment counts from the end of the encapsulation
_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_F64 = struct.Struct('<d')
MAX_ITEMS = 4096                  # joint_command entries / array elements read at most


class _Builder:
    """Append CDR fields to a buffer, aligned as XCDR1 wants (relative to the payload)."""

    def __init__(self):
        self.buf = bytearray(ENCAPSULATION_LE)

    def align(self, n):
        pad = -(len(self.buf) - _HEADER) % n
        self.buf += b'\x00' * pad

    def u32(self, v):
        self.align(4)
        self.buf += _U32.pack(v)

    def string(self, s):
        raw = s.encode('utf-8')
        if 0 in raw:
            raise ValueError(f'CDR strings cannot hold NUL characters, got {s!r}')
        self.u32(len(raw) + 1)
        self.buf += raw + b'\x00'

    def stamp(self):
        self.align(4)
        off = len(self.buf)
        self.buf += _STAMP.pack(0, 0)
        return off

    def doubles(self, n):
        self.align(8)
        off = len(self.buf)
        self.buf += b'\x00' * (8 * n)
        return off


def _fmt_from(offsets_sizes, start):
    """Struct format writing fields at given absolute offsets, padding between them."""
    fmt, pos = '<', start
    for off, code, size in offsets_sizes:
        if off < pos:
            raise ValueError('overlapping CDR fields')
        fmt += f'{off - pos}x' if off > pos else ''
        fmt += code
        pos = off + size
    return struct.Struct(fmt)


class JointStateWriter:
    """
    ``sensor_msgs/JointState`` bytes for fixed names, with the stamp and arrays filled in.

    Parameters
    ----------
    names : sequence of str
        Joint names (the ``name`` array), in order.
    frame_id : str
        ``header.frame_id``.

    """

    def __init__(self, names, frame_id=''):
        n = len(names)
        b = _Builder()
        self._stamp_off = b.stamp()
        b.string(frame_id)
        b.u32(n)
        for name in names:
            b.string(name)
        fields = []
        for _ in range(3):
            b.u32(n)
            cnt = len(b.buf) - 4
            off = b.doubles(n)
            fields.append((cnt, off))
        self.n = n
        self._buf = b.buf
        start = fields[0][0]
        spec = []
        for cnt, off in fields:
            spec.append((cnt, 'I', 4))
            spec.append((off, f'{n}d', 8 * n))
        self._arrays = _fmt_from(spec, start)
        self._arrays_off = start

    def pack(self, sec, nanosec, values):
        """
        Return the message as bytes.

        Parameters
        ----------
        sec, nanosec : int
            ``header.stamp``.
        values : sequence of float
            position, velocity and effort concatenated (the first 3 n values are used,
            any further ones ignored).

        Returns
        -------
        bytes
            The serialised message (with its encapsulation header).

        """
        n, buf = self.n, self._buf
        _STAMP.pack_into(buf, self._stamp_off, sec, nanosec)
        self._arrays.pack_into(buf, self._arrays_off, n, *values[0:n], n, *values[n:2 * n],
                               n, *values[2 * n:3 * n])
        return bytes(buf)


class WrenchStampedWriter:
    """
    ``geometry_msgs/WrenchStamped`` bytes for a fixed frame_id.

    Parameters
    ----------
    frame_id : str
        ``header.frame_id``.

    """

    def __init__(self, frame_id):
        b = _Builder()
        self._stamp_off = b.stamp()
        b.string(frame_id)
        self._wrench_off = b.doubles(6)
        self._buf = b.buf
        self._wrench = struct.Struct('<6d')

    def pack(self, sec, nanosec, force, torque):
        """
        Return the message as bytes.

        Parameters
        ----------
        sec, nanosec : int
            ``header.stamp``.
        force, torque : sequence of float
            (x, y, z) of each [N], [N m].

        Returns
        -------
        bytes
            The serialised message.

        """
        buf = self._buf
        _STAMP.pack_into(buf, self._stamp_off, sec, nanosec)
        self._wrench.pack_into(buf, self._wrench_off, *force, *torque)
        return bytes(buf)


def pack_clock(sec, nanosec):
    """
    Return ``rosgraph_msgs/Clock`` bytes.

    Parameters
    ----------
    sec, nanosec : int
        The clock's time.

    Returns
    -------
    bytes
        The serialised message.

    """
    return ENCAPSULATION_LE + _STAMP.pack(sec, nanosec)


def pack_float64(value):
    """Return ``std_msgs/Float64`` bytes for a float."""
    return ENCAPSULATION_LE + _F64.pack(value)


def read_float64(data):
    """
    Read ``std_msgs/Float64`` bytes.

    Parameters
    ----------
    data : bytes
        Serialised message.

    Returns
    -------
    float or None
        ``data``, or None if the bytes are not a little-endian XCDR1 Float64.

    """
    if len(data) < 12 or data[:2] != ENCAPSULATION_LE[:2]:
        return None
    return _F64.unpack_from(data, 4)[0]


class _Reader:
    __slots__ = ('data', 'pos', 'end')

    def __init__(self, data):
        self.data, self.pos, self.end = data, _HEADER, len(data)

    def align(self, n):
        self.pos += -(self.pos - _HEADER) % n

    def u32(self):
        self.align(4)
        p = self.pos
        if p + 4 > self.end:
            raise ValueError('truncated')
        self.pos = p + 4
        return _U32.unpack_from(self.data, p)[0]

    def string(self):
        n = self.u32()
        p = self.pos
        if n == 0:                    # tolerated: an empty string without its NUL
            return ''
        if p + n > self.end or self.data[p + n - 1] != 0:
            raise ValueError('bad string')
        if 0 in self.data[p:p + n - 1]:
            # rclpy reads C strings ('motor\0x' is 'motor'): leave such bytes to it
            raise ValueError('NUL inside a string')
        self.pos = p + n
        return self.data[p:p + n - 1].decode('utf-8')

    def doubles(self):
        n = self.u32()
        if n == 0:
            return []
        if n > MAX_ITEMS:
            raise ValueError('too many values')
        self.align(8)
        p = self.pos
        if p + 8 * n > self.end:
            raise ValueError('truncated')
        self.pos = p + 8 * n
        return list(struct.unpack_from(f'<{n}d', self.data, p))


def read_joint_state(data):
    """
    Read ``sensor_msgs/JointState`` bytes.

    Parameters
    ----------
    data : bytes
        Serialised message.

    Returns
    -------
    tuple or None
        ``(names, position, velocity, effort)`` (lists), or None if the bytes are not a
        well-formed little-endian XCDR1 JointState with at most :data:`MAX_ITEMS` names
        and values per array (the caller then falls back to rclpy's deserialiser).

    """
    if len(data) < 8 or data[:2] != ENCAPSULATION_LE[:2]:
        return None
    r = _Reader(data)
    try:
        names = _header_and_names(r)
        position = r.doubles()
        velocity = r.doubles()
        effort = r.doubles()
    except (ValueError, struct.error, UnicodeDecodeError):
        return None
    return names, position, velocity, effort


def _header_and_names(r):
    """Read a JointState's header and names with a :class:`_Reader`; return the names."""
    r.pos += 8                        # header.stamp (read by read_joint_state_stamp)
    r.string()                        # header.frame_id
    count = r.u32()
    if count > MAX_ITEMS:
        raise ValueError('too many names')
    return [r.string() for _ in range(count)]


def position_offset(data):
    """
    Locate the position array in ``sensor_msgs/JointState`` bytes.

    Parameters
    ----------
    data : bytes
        Serialised message.

    Returns
    -------
    tuple of int or None
        ``(offset of position[0] in data, number of positions)``, or None if the bytes are
        not a well-formed little-endian XCDR1 JointState up to the end of that array.

    """
    if len(data) < 12 or data[:2] != ENCAPSULATION_LE[:2]:
        return None
    r = _Reader(data)
    try:
        _header_and_names(r)
        n = r.u32()
    except (ValueError, struct.error, UnicodeDecodeError):
        return None
    r.align(8)
    if r.pos + 8 * n > r.end:
        return None
    return r.pos, n


def read_joint_state_stamp(data):
    """Return ``(sec, nanosec)`` of JointState (or any Header-first message) bytes, or None."""
    if len(data) < 12 or data[:2] != ENCAPSULATION_LE[:2]:
        return None
    return _STAMP.unpack_from(data, 4)
