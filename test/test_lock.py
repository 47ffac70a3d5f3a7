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
The lock files: exact versions, complete, and an extras lock safe next to an apt ROS.

``requirements.lock`` must pin every input of ``requirements.txt`` and
``requirements-dev.txt`` as ``name==version``.  ``requirements-extras.lock`` (for a
``--system-site-packages`` venv on an apt ROS install) must name no ROS wheel, none of the
packages rosdep installs from apt (apt's rclpy messages are compiled against apt's numpy),
every requirements.txt entry without a rosdep key, each at the main lock's version, and be
closed under the dependencies pip would otherwise fetch (checked with the installed
packages' metadata).  The lock has no entry for the ``*.egg-info`` folders the PyPI ROS wheels
ship among their files (``pip freeze`` lists them, but no index has them).
"""

import hashlib
from importlib import metadata
import os
from pathlib import Path
import re
import sys

from packaging.requirements import Requirement
import pytest
from ros_helpers import REPO

LOCK = REPO / 'requirements.lock'
EXTRAS = REPO / 'requirements-extras.lock'
NO_KEY = '# [no-rosdep-key]'
PIN = re.compile(r'^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;@]+)$')
ROS_WHEEL = re.compile(r'^(ros-|rclpy$|rcl-|rcutils$|rmw|rosidl)')


def _norm(name):
    """PEP 503 normalised project name."""
    return re.sub(r'[-_.]+', '-', name).lower()


def _pins(path):
    """Return {normalised name: version} of a lock file, failing on any other line."""
    pins = {}
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip() or line.startswith('#'):
            continue
        m = PIN.match(line)
        assert m, f'{path.name}:{n}: not name==version: {line!r}'
        name = _norm(m.group(1))
        assert name not in pins, f'{path.name}:{n}: {name} pinned twice'
        pins[name] = m.group(2)
    assert pins, f'{path.name} pins nothing'
    return pins


def _inputs(path):
    """Return the requirement lines of an input file as (section, Requirement)."""
    out, section = [], 'rosdep'
    for line in path.read_text().splitlines():
        if line.startswith(NO_KEY):
            section = 'no-key'
        if not line.strip() or line.startswith('#'):
            continue
        out.append((section, Requirement(line)))
    return out


def _python_line(path):
    found = [line for line in path.read_text().splitlines() if line.startswith('# python: ')]
    assert len(found) == 1, f'{path.name}: expected one "# python:" line, got {found}'
    return found[0]


def test_the_lock_pins_every_input_exactly():
    pins = _pins(LOCK)
    for name in ('requirements.txt', 'requirements-dev.txt'):
        for _, req in _inputs(REPO / name):
            assert _norm(req.name) in pins, f'{name}: {req.name} is not in requirements.lock'
            assert not req.specifier or pins[_norm(req.name)] in req.specifier, (
                f'{name}: {req} but the lock has {pins[_norm(req.name)]}')
    # the toolchain setup.sh installs first and the build needs
    for name in ('pip', 'setuptools', 'colcon-core', 'pytest'):
        assert name in pins, f'requirements.lock does not pin {name}'
    # the PyPI ROS wheels and their transitive ROS packages are in
    assert 'ros-jazzy-rclpy' in pins and 'ros-rmw-fastrtps-cpp' in pins
    # ... but not the egg-info folders inside them (pip cannot install those by name)
    shipped = sorted(n for n in ('rclpy', 'sensor-msgs', 'rosidl-parser') if n in pins)
    assert not shipped, f'requirements.lock pins files of the ROS wheels: {shipped}'
    assert _python_line(LOCK) == _python_line(EXTRAS)


def test_the_extras_lock_is_safe_next_to_an_apt_ros():
    pins, extras = _pins(LOCK), _pins(EXTRAS)
    ros = sorted(n for n in extras if ROS_WHEEL.match(n))
    assert not ros, f'requirements-extras.lock would install ROS packages: {ros}'
    inputs = _inputs(REPO / 'requirements.txt')
    rosdep = {_norm(r.name) for s, r in inputs if s == 'rosdep'}
    no_key = {_norm(r.name) for s, r in inputs if s == 'no-key'}
    assert 'numpy' in rosdep and 'rosbags' in no_key, 'requirements.txt sections changed'
    shadowed = sorted(rosdep & set(extras))
    assert not shadowed, f'requirements-extras.lock would shadow apt packages: {shadowed}'
    assert no_key <= set(extras), f'missing from the extras lock: {sorted(no_key - set(extras))}'
    differ = {n: (v, pins.get(n)) for n, v in extras.items() if pins.get(n) != v}
    assert not differ, f'extras lock version != requirements.lock version: {differ}'


def _requires(name):
    """Return the normalised names a distribution needs (markers of this Python)."""
    try:
        reqs = metadata.requires(name) or []
    except metadata.PackageNotFoundError:
        pytest.fail(f'{name} is locked but not installed in {sys.prefix}')
    out = set()
    for text in reqs:
        req = Requirement(text)
        if req.marker is None or req.marker.evaluate({'extra': ''}):
            out.add(_norm(req.name))
    return out


def _closure(names):
    todo, seen = list(names), set()
    while todo:
        name = todo.pop()
        if name not in seen:
            seen.add(name)
            todo.extend(_requires(name))
    return seen


def test_the_extras_lock_is_closed_under_its_dependencies():
    extras = set(_pins(EXTRAS))
    rosdep = {_norm(r.name) for s, r in _inputs(REPO / 'requirements.txt') if s == 'rosdep'}
    apt = _closure(rosdep)                      # apt installs these with their dependencies
    for name in sorted(extras):
        missing = _requires(name) - extras - apt
        assert not missing, f'{name} needs {sorted(missing)}: not in the extras lock or apt'


def test_a_venv_made_by_setup_sh_holds_exactly_the_lock():
    stamp = Path(sys.prefix) / '.requirements.sha256'
    want = hashlib.sha256(LOCK.read_bytes()).hexdigest()
    if not stamp.is_file() or stamp.read_text().strip() != want:
        pytest.skip(f'{sys.prefix} was not made by scripts/setup.sh from this lock')
    prefix = os.path.realpath(sys.prefix)
    dists = [d for d in metadata.distributions()
             if os.path.realpath(str(d.locate_file(''))).startswith(prefix)]
    installed = {_norm(d.metadata['Name']): d.version for d in dists}
    pins = _pins(LOCK)
    differ = {n: (v, installed.get(n)) for n, v in pins.items() if installed.get(n) != v}
    assert not differ, f'locked vs installed: {differ}'
    # not locked, and rightly so: the egg-info folders the ROS wheels ship as their files
    listed = {_norm(str(f.parts[0]).split('-')[0]) for d in dists for f in d.files or ()
              if len(f.parts) > 1 and f.parts[0].endswith('.egg-info')}
    extra = sorted(set(installed) - set(pins) - listed)
    assert not extra, f'installed but not locked: {extra}'
