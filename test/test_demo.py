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
First contact: ``scripts/demo.sh`` ends by itself, on Ctrl-C and on errors, leaving nothing.

Every run gets a unique environment marker; after the script has exited, no process on the
machine may carry it (sim_node, step_commander and the monitor inherit it).  The script
runs in a session of its own, so SIGINT to its process group is what Ctrl-C in a terminal
sends.  Setup is skipped (``SHAFTBEAM_SETUP=0``) and the suite's own venv is used, so the
test never installs anything; colcon builds into a temporary workspace.
"""

import json
import os
from pathlib import Path
import queue
import re
import shutil
import signal
import struct
import subprocess
import sys
import threading
import time
import uuid

import pytest
from ros_helpers import child_env, REPO

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(400)]

DEMO = REPO / 'scripts' / 'demo.sh'
MARK = 'SHAFTBEAM_DEMO_TEST'
# a reading: sim t, theta_m, theta_d, twist, tip [mm], shear, all numbers
READING = re.compile(r'^\s*-?\d+\.\d+(\s+-?\d+\.\d+(e[-+]\d+)?){5}\s*$')
SUMMARY = re.compile(r'demo_monitor: (\d+) joint_states received')
SERVING = re.compile(r'live_view: serving / on ws://127\.0\.0\.1:(\d+) ')
BOUND = 240.0        # [s] colcon build + node start + DURATION: a hang detector, not a timing


@pytest.fixture(scope='module')
def ws(tmp_path_factory):
    """Return a colcon workspace shared by the runs (the first one builds it)."""
    path = tmp_path_factory.mktemp('demo_ws')
    yield path
    shutil.rmtree(path, ignore_errors=True)


def _marked():
    """Return {pid: cmdline} of every process whose environment holds a demo marker."""
    found = {}
    for d in Path('/proc').iterdir():
        if not d.name.isdigit() or int(d.name) == os.getpid():
            continue
        try:
            environ = (d / 'environ').read_bytes().split(b'\0')
            cmd = (d / 'cmdline').read_bytes().replace(b'\0', b' ').decode(errors='replace')
        except OSError:           # gone meanwhile, or not ours to read
            continue
        for item in environ:
            if item.startswith(MARK.encode() + b'='):
                found[int(d.name)] = (item.decode(errors='replace'), cmd)
    return found


class Demo:
    """``bash scripts/demo.sh`` in a session of its own; stdout lines arrive in a queue."""

    def __init__(self, ws, duration, args=(), extra=None):
        self.marker = uuid.uuid4().hex
        env = child_env({'SHAFTBEAM_WS': str(ws), 'SHAFTBEAM_VENV': sys.prefix,
                         'SHAFTBEAM_SETUP': '0', 'DURATION': str(duration),
                         MARK: self.marker, **(extra or {})})
        # the programs must come from the colcon install, not from the source tree
        env['PYTHONPATH'] = os.pathsep.join(
            p for p in env['PYTHONPATH'].split(os.pathsep) if Path(p) != REPO)
        self.proc = subprocess.Popen(
            ['bash', str(DEMO), *args], cwd=str(ws), env=env, stdout=subprocess.PIPE,
            stderr=subprocess.PIPE, text=True, start_new_session=True)
        self.lines = queue.Queue()
        self.out, self.err = [], []
        self._readers = [threading.Thread(target=self._read, args=(s, keep, q), daemon=True)
                         for s, keep, q in ((self.proc.stdout, self.out, self.lines),
                                            (self.proc.stderr, self.err, None))]
        for t in self._readers:
            t.start()

    @staticmethod
    def _read(stream, keep, q):
        for line in stream:
            keep.append(line.rstrip('\n'))
            if q is not None:
                q.put(line)
        if q is not None:
            q.put(None)             # end of output: the script has exited

    def wait_for_reading(self, timeout=BOUND):
        """Block until the monitor printed its first reading (fail if the demo ended)."""
        while True:
            try:
                line = self.lines.get(timeout=timeout)
            except queue.Empty:
                pytest.fail(f'no reading within {timeout} s\n{self.describe()}')
            if line is None:
                pytest.fail(f'the demo ended before any reading\n{self.describe()}')
            if READING.match(line):
                return

    def wait_for_line(self, pattern, timeout=BOUND):
        """Return the first match of ``pattern`` in stdout (fail if the demo ended first)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for line in list(self.out):
                m = pattern.search(line)
                if m:
                    return m
            if self.proc.poll() is not None and not any(t.is_alive() for t in self._readers):
                break
            time.sleep(0.1)
        pytest.fail(f'no line matching {pattern.pattern}\n{self.describe()}')

    def finish(self, timeout=BOUND):
        """Wait for the script's exit; return its code (killing everything on a hang)."""
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            pytest.fail(f'demo.sh did not end within {timeout} s\n{self.describe()}')
        for t in self._readers:
            t.join(timeout=10)
        return self.proc.returncode

    def left(self):
        """Return the processes of this run still alive (the script itself has exited)."""
        return {p: c for p, (m, c) in _marked().items() if m == f'{MARK}={self.marker}'}

    def kill(self):
        """SIGKILL the script's process group and anything else carrying the marker."""
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except OSError:
            pass
        for pid in self.left():
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
        self.proc.wait(timeout=10)

    def describe(self):
        return ('--- stdout\n' + '\n'.join(self.out[-40:]) + '\n--- stderr\n'
                + '\n'.join(self.err[-40:]))

    def check_nothing_left(self):
        left = self.left()
        if left:
            self.kill()
        assert not left, f'processes of the demo still alive: {left}\n{self.describe()}'

    def received(self):
        """Return the monitor's joint_states count (fail if it printed no summary)."""
        # search, not match: the programs share stdout, so another one's line can be
        # written just before the summary's (a race of two writes, not a defect)
        counts = [int(m.group(1)) for m in map(SUMMARY.search, self.out) if m]
        assert len(counts) == 1, f'expected one monitor summary\n{self.describe()}'
        return counts[0]


def test_demo_ends_by_itself_after_duration(ws, ros_domain):
    demo = Demo(ws, duration=3)
    try:
        rc = demo.finish()
    finally:
        demo.check_nothing_left()
    assert rc == 0, demo.describe()
    readings = [line for line in demo.out if READING.match(line)]
    assert readings, f'no reading printed\n{demo.describe()}'
    assert demo.received() > 0
    assert any('DURATION=3 s reached' in line for line in demo.out), demo.describe()
    sim_t = [float(line.split()[0]) for line in readings]
    assert sim_t == sorted(sim_t), f'sim time went backwards: {sim_t}'
    assert f'ROS_DOMAIN_ID={ros_domain} ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST' in demo.out


@pytest.mark.parametrize('target', ['process_group', 'script'])
def test_sigint_ends_a_run_without_end_at_once(ws, ros_domain, target):
    # DURATION=0 runs until Ctrl-C (SIGINT to the foreground process group) or a SIGINT to
    # the script alone (kill -INT <pid>); either ends it with 130 and nothing left running
    demo = Demo(ws, duration=0)
    try:
        demo.wait_for_reading()
        assert demo.proc.poll() is None, demo.describe()
        if target == 'process_group':
            os.killpg(demo.proc.pid, signal.SIGINT)
        else:
            os.kill(demo.proc.pid, signal.SIGINT)
        rc = demo.finish(timeout=60)
    finally:
        demo.check_nothing_left()
    assert rc == 130, demo.describe()
    assert demo.received() > 0
    assert 'demo: stopped by SIGINT' in demo.err, demo.describe()


def test_a_failing_node_ends_the_demo_with_its_error(ws, ros_domain):
    # DURATION=0 would run forever: only the failure can end it
    demo = Demo(ws, duration=0, args=['-p', 'preset:=nope'])
    try:
        rc = demo.finish()
    finally:
        demo.check_nothing_left()
    assert rc == 2, demo.describe()
    assert any("no preset 'nope'" in line for line in demo.err), demo.describe()
    assert 'demo: sim_node exited with code 2 before the demo ended' in demo.err, \
        demo.describe()


def test_bad_duration_is_refused(ws, ros_domain):
    demo = Demo(ws, duration='-1')
    try:
        rc = demo.finish(timeout=60)
    finally:
        demo.check_nothing_left()
    assert rc == 2, demo.describe()
    assert "demo: DURATION must be a number of seconds >= 0, got '-1'" in demo.err
    assert not demo.out, demo.describe()


def test_live_view_option_serves_the_rig_and_stops_with_the_demo(ws, ros_domain):
    # LIVE_VIEW=1 adds live_view (here on a free port): a Foxglove client gets the rig's
    # joint_states over the WebSocket; Ctrl-C stops it with the rest, nothing left
    sync_client = pytest.importorskip('websockets.sync.client')
    demo = Demo(ws, duration=0, extra={'LIVE_VIEW': '1', 'LIVE_VIEW_PORT': '0'})
    try:
        demo.wait_for_reading()
        port = int(demo.wait_for_line(SERVING).group(1))
        with sync_client.connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1'],
                                 open_timeout=20) as conn:
            channels = {}
            while '/joint_states' not in channels:
                msg = json.loads(conn.recv(timeout=20))
                channels.update({c['topic']: c['id'] for c in msg.get('channels', [])})
            conn.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                {'id': 1, 'channelId': channels['/joint_states']}]}))
            frame = conn.recv(timeout=20)
            while isinstance(frame, str) or frame[0] != 1:
                frame = conn.recv(timeout=20)
        assert struct.unpack_from('<I', frame, 1)[0] == 1 and len(frame) > 13
        os.killpg(demo.proc.pid, signal.SIGINT)
        rc = demo.finish(timeout=60)
    finally:
        demo.check_nothing_left()
    assert rc == 130, demo.describe()
    # anywhere in a line: the processes of the demo share its stdout, and a fresh-clone run
    # once had another process's line, then this one, then that line's newline
    assert any('live_view: forwarded joint_states=' in line for line in demo.out), \
        demo.describe()


@pytest.mark.parametrize('env, message', [
    ({'LIVE_VIEW': 'yes'}, "demo: LIVE_VIEW must be 0 or 1, got 'yes'"),
    ({'LIVE_VIEW': '1', 'LIVE_VIEW_PORT': '70000'},
     "demo: LIVE_VIEW_PORT must be a TCP port in [0, 65535], got '70000'")])
def test_bad_live_view_settings_are_refused(ws, ros_domain, env, message):
    demo = Demo(ws, duration=1, extra=env)
    try:
        rc = demo.finish(timeout=60)
    finally:
        demo.check_nothing_left()
    assert rc == 2, demo.describe()
    assert message in demo.err
    assert not demo.out, demo.describe()
