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
The rig behind ros2_control's topic-based system, emulated as upstream codes it.

:class:`TopicSystem` ports ``read()`` / ``write()`` of the C++ plugin line by line, in the
three behaviours an apt Jazzy machine may have:

- ``tbrc-0.3``: topic_based_ros2_control <= 0.3.0 (``TopicBasedSystem``; in Jazzy until
  rosdistro dropped it in Oct 2025).  write() skips while sum over *all* joints of the tag
  |position state - position command| <= threshold (a joint without a position command
  interface counts with command 0).
- ``jsthi-1.0``: joint_state_topic_hardware_interface 1.0 (its successor; it also registers
  the old plugin name): the sum runs over the *position command interfaces* only.
- ``jsthi-1.1``: 1.1 (the Jazzy release now): over every position / velocity / effort
  command interface, |state - command| of the same interface.

Both: the message names every joint of the tag, with ``position`` / ``velocity`` /
``effort`` entries only for the joints that have that command interface; the threshold is
the hardware parameter ``trigger_joint_command_threshold`` (default 1e-5; -1 = always);
read() takes the latest joint_states by joint name (1.x: finite values only, and setting
an undeclared state interface throws).  Not modelled: the values before a controller has
written its first command (the controllers here write before the first write()).
"""

import math
import threading
import xml.etree.ElementTree as ET

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from rclpy.qos import qos_profile_sensor_data, QoSProfile
from ros_helpers import diag_values, RosClient, spawn_node, stamp_ns, wait_until
from sensor_msgs.msg import JointState
from shaftbeam_ros.parameters import robot_description as rd

SIM = 'shaftbeam_ros.ros.sim_node'
VARIANTS = ('tbrc-0.3', 'jsthi-1.0', 'jsthi-1.1')
STANDARD = ('position', 'velocity', 'acceleration', 'effort')
JS_FIELDS = ('position', 'velocity', 'effort')


class TopicSystem:
    """
    Python port of the topic-based ros2_control system's read() and write().

    Parameters
    ----------
    urdf : str
        URDF with one ``<ros2_control>`` block.
    variant : str
        One of :data:`VARIANTS`.

    """

    def __init__(self, urdf, variant='jsthi-1.1'):
        assert variant in VARIANTS
        self.variant = variant
        rc = ET.fromstring(urdf).find('ros2_control')
        hw = rc.find('hardware')
        self.params = {p.get('name'): p.text for p in hw.findall('param')}
        self.threshold = float(self.params.get('trigger_joint_command_threshold', 1e-5))
        self.joints = [(j.get('name'), [c.get('name') for c in j.findall('command_interface')],
                        [s.get('name') for s in j.findall('state_interface')])
                       for j in rc.findall('joint')]
        names = [n for n, _, _ in self.joints]
        if variant == 'tbrc-0.3':
            # joint_states_[interface][joint] for every standard interface and joint
            self.state = {(n, i): 0.0 for n in names for i in STANDARD}
            self.command = {(n, i): 0.0 for n in names for i in STANDARD}
        else:
            # the framework's handles: only the declared interfaces exist
            self.state = {(n, i): 0.0 for n, _, st in self.joints for i in st}
            self.command = {(n, i): 0.0 for n, cmd, _ in self.joints for i in cmd}
        self.latest = None

    def set_command(self, joint, interface, value):
        """Write a command interface (what a controller does)."""
        if (joint, interface) not in self.command:
            raise KeyError(f'command interface {joint}/{interface} not found')
        self.command[(joint, interface)] = float(value)

    def read(self):
        """Copy the latest joint_states into the state interfaces, by joint name."""
        msg = self.latest
        if msg is None:
            return
        names = [n for n, _, _ in self.joints]
        for i, name in enumerate(msg.name):
            if name not in names:
                continue
            for field in JS_FIELDS:
                values = getattr(msg, field)
                if self.variant == 'tbrc-0.3':
                    if field == 'position' or len(values):
                        self.state[(name, field)] = values[i]
                elif len(values) and math.isfinite(values[i]):
                    if (name, field) not in self.state:     # set_state(): runtime_error
                        raise KeyError(f'state interface {name}/{field} not found')
                    self.state[(name, field)] = values[i]

    def _diff(self):
        if self.variant == 'tbrc-0.3':
            return sum(abs(self.state[(n, 'position')] - self.command[(n, 'position')])
                       for n, _, _ in self.joints)
        kinds = ('position',) if self.variant == 'jsthi-1.0' else JS_FIELDS
        total = 0.0
        for n, cmd, _ in self.joints:
            for i in cmd:
                if i in kinds:
                    if (n, i) not in self.state:             # get_state(): runtime_error
                        raise KeyError(f'state interface {n}/{i} not found')
                    total += abs(self.state[(n, i)] - self.command[(n, i)])
        return total

    def write(self):
        """Return the JointState command to publish, or None when upstream skips it."""
        if self._diff() <= self.threshold:      # a NaN difference does not skip
            return None
        msg = JointState()
        for n, cmd, _ in self.joints:
            msg.name.append(n)
            for i in cmd:
                if i in JS_FIELDS:
                    getattr(msg, i).append(self.command[(n, i)])
        return msg


def _urdf(command_interface='position', threshold=None):
    extra = {'ros2_control': 'true', 'command_interface': command_interface,
             'joint_commands_topic': '/joint_command', 'joint_states_topic': '/joint_states'}
    if threshold is not None:
        extra['trigger_joint_command_threshold'] = repr(threshold)
    return rd.robot_description(rd.xacro_mappings('bench_rig', **extra))


def _sample(pos, vel=None, eff=None):
    names = ['motor', 'disk', 'shaft_twist', 'beam_tip']
    return JointState(name=names, position=list(pos), velocity=list(vel or [0.0] * 4),
                      effort=list(eff or [0.0] * 4))


# ------------------------------------------------------------------ the port alone
@pytest.mark.parametrize('variant', VARIANTS)
def test_the_port_skips_held_positions_and_packs_by_tag_order(variant):
    ts = TopicSystem(_urdf(threshold=1e-5), variant)
    assert ts.threshold == 1e-5
    ts.latest = _sample([0.2, 0.2, 0.0, 0.0])
    ts.read()
    ts.set_command('motor', 'position', 1.0)
    msg = ts.write()
    # every joint named, one position entry (motor's): sim_node finds 'motor' at index 0
    assert list(msg.name) == ['motor', 'shaft_twist', 'beam_tip']
    assert list(msg.position) == [1.0] and not msg.velocity and not msg.effort
    ts.latest = _sample([1.0 - 5e-6, 1.0 - 5e-6, 0.0, 0.0])
    ts.read()
    assert ts.write() is None                       # within 1e-5: nothing is sent
    ts.latest = _sample([1.0, 1.0 + 3e-5, 3e-5, 0.0])
    ts.read()
    # 0.3 counts the twist (a state-only joint, command 0); 1.x the motor only
    assert (ts.write() is None) == (variant != 'tbrc-0.3')


def test_effort_only_commands_by_variant():
    sent = {}
    for variant in VARIANTS:
        ts = TopicSystem(_urdf('effort', threshold=1e-5), variant)
        ts.latest = _sample([0.0] * 4)
        ts.read()
        ts.set_command('motor', 'effort', 0.5)
        first = ts.write()
        ts.latest = _sample([0.0] * 4, eff=[0.5, 0.0, 0.0, 0.0])    # the sim applied it
        ts.read()
        sent[variant] = (first is not None, ts.write() is not None)
    # at rest at 0: 0.3 and 1.0 never send the torque; 1.1 sends it until the effort
    # state equals it, then stops (the sim's watchdog then drops it: see below)
    assert sent == {'tbrc-0.3': (False, False), 'jsthi-1.0': (False, False),
                    'jsthi-1.1': (True, False)}
    always = TopicSystem(_urdf('effort', threshold=-1), 'jsthi-1.0')
    always.set_command('motor', 'effort', 0.5)
    assert list(always.write().effort) == [0.5]            # the workaround: -1


def test_every_effort_the_sim_publishes_has_a_declared_interface():
    ts = TopicSystem(_urdf(), 'jsthi-1.1')
    ts.latest = _sample([0.1, 0.2, 0.1, 0.01], [1, 2, 1, 0.1], [0.3, 0.4, 0.5, 0.6])
    ts.read()                                       # 1.x would throw on a missing one
    assert ts.state[('beam_tip', 'effort')] == 0.6 and ('disk', 'effort') not in ts.state
    gap = _urdf().replace('<joint name="beam_tip"><state_interface name="position"/>'
                          '<state_interface name="velocity"/><state_interface name="effort"/>',
                          '<joint name="beam_tip"><state_interface name="position"/>'
                          '<state_interface name="velocity"/>')
    assert gap != _urdf()
    broken = TopicSystem(gap, 'jsthi-1.1')
    broken.latest = ts.latest
    with pytest.raises(KeyError, match='beam_tip/effort'):
        broken.read()


# ---------------------------------------------------- through a running sim_node
class Loop:
    """A controller-manager cycle per received joint_states: read, controller, write."""

    def __init__(self, ros, system, controller):
        self.system, self.controller = system, controller
        self.lock = threading.Lock()
        self.samples, self.sent = [], []
        self.t0 = None
        self.pub = ros.node.create_publisher(JointState, 'joint_command', QoSProfile(depth=1))
        self.sub = ros.node.create_subscription(JointState, 'joint_states', self._on_state,
                                                qos_profile_sensor_data)

    def _on_state(self, msg):
        with self.lock:
            self.system.latest = msg
            self.system.read()
            # controller time from the first sample seen (the sim ran before we joined)
            t = stamp_ns(msg.header.stamp) / 1e9
            if self.t0 is None:
                self.t0 = t
            t -= self.t0
            self.controller(self.system, t)
            out = self.system.write()
            self.samples.append((t, list(msg.position), list(msg.effort)))
            if out is not None:
                self.pub.publish(out)
                self.sent.append(t)

    def sim_time(self):
        with self.lock:
            return self.samples[-1][0] if self.samples else 0.0


def _run(ros_domain, sim_args, system, controller, until):
    args = ['-p', 'preset:=bench_rig', '-p', 'publish_rate_hz:=100', '-p',
            'diagnostics_rate_hz:=20.0', '-p', 'marker_rate_hz:=0.0', *sim_args]
    with spawn_node(SIM, args) as sim, RosClient(ros_domain) as ros:
        diags = ros.collect(DiagnosticArray, 'diagnostics')
        loop = Loop(ros, system, controller)
        wait_until(lambda: loop.pub.get_subscription_count() >= 1
                   and loop.sub.get_publisher_count() >= 1, what='the sim on the graph')
        wait_until(lambda: loop.sim_time() >= until, timeout=60, what=f'{until} s of samples')
        t_end = loop.sim_time() + loop.t0
        last = diags.wait_for_match(
            lambda m: float(diag_values(m)['sim_time_s']) >= t_end - 1e-9, timeout=10)
    assert sim.returncode == 0, sim.describe()
    return loop, diag_values(last), last.status[0]


TARGET = 1.0          # [rad]
RAMP = 0.5            # [s] of the trajectory 0 -> TARGET
COMMAND_TIMEOUT = 0.5  # [s] sim_node's default


def _trajectory(system, t):
    """Ramp the motor reference (as joint_trajectory_controller would), then hold it."""
    system.set_command('motor', 'position', TARGET * min(1.0, t / RAMP))


@pytest.mark.ros
@pytest.mark.timeout(120)
def test_position_trajectory_moves_then_holds_without_messages(ros_domain):
    ts = TopicSystem(_urdf(threshold=1e-5), 'jsthi-1.1')     # upstream's default threshold
    # servo at 20 rad/s: within 1e-5 rad of the target ~1 s after the ramp
    loop, kv, status = _run(ros_domain, ['-p', 'servo_omega_c:=20.0'], ts, _trajectory,
                            until=4.0)
    t_last = max(loop.sent)
    assert t_last < 3.0 - COMMAND_TIMEOUT, f'still sending at {t_last} s'
    held = [(t, pos) for t, pos, _ in loop.samples if t > t_last]
    assert held[-1][0] - t_last > 2 * COMMAND_TIMEOUT
    # the rig reached the target and stays there with no command for > 2 command_timeout
    for _, pos in held[-50:]:
        assert pos[0] == pytest.approx(TARGET, abs=2e-5)
    # position mode: the timeout holds the last reference, the normal hold: OK, no fault
    assert kv['command_mode'] == 'position' and float(kv['command']) == TARGET
    assert kv['fault'] == 'none' and kv['watchdog'] == 'holding'
    assert int(kv['watchdog_trips']) >= 1
    # not a watchdog warning (a loaded machine may still WARN for loop overruns)
    assert 'watchdog' not in status.message
    assert (status.level == status.OK and 'holding last reference' in status.message) or (
        status.level == status.WARN and int(kv['overruns']) > 0)
    assert int(kv['rejected_missing_motor']) == int(kv['rejected_missing_field']) == 0


@pytest.mark.ros
@pytest.mark.timeout(120)
def test_position_with_threshold_minus_one_keeps_the_watchdog_ok(ros_domain):
    ts = TopicSystem(_urdf(), 'jsthi-1.1')                  # the URDF's default: -1
    assert ts.threshold == -1.0
    loop, kv, status = _run(ros_domain, ['-p', 'servo_omega_c:=20.0'], ts, _trajectory,
                            until=2.5)
    assert len(loop.sent) == len(loop.samples)
    assert loop.samples[-1][1][0] == pytest.approx(TARGET, abs=2e-5)
    assert kv['watchdog'] == 'ok' and kv['fault'] == 'none' and int(kv['watchdog_trips']) == 0
    # OK, or WARN for loop overruns only (a stall of the machine during the suite), never
    # for the watchdog
    assert status.level == status.OK or (status.level == status.WARN
                                         and status.message == 'loop overruns'), status.message


TORQUE = 0.002        # [N m] on bench_rig (J_T = 7.7e-3 kg m^2): < 1 rad in 2.5 s


def _constant_torque(system, t):
    system.set_command('motor', 'effort', TORQUE)


@pytest.mark.ros
@pytest.mark.timeout(120)
@pytest.mark.parametrize('threshold', [1e-5, -1.0])
def test_effort_interface_and_the_watchdog(ros_domain, threshold):
    ts = TopicSystem(_urdf('effort', threshold=threshold), 'jsthi-1.1')
    loop, kv, _ = _run(ros_domain, ['-p', 'command_mode:=torque'], ts, _constant_torque,
                       until=2.5)
    first = loop.sent[0]
    efforts = [eff[0] for t, _, eff in loop.samples if t > first + 0.05]
    trips = int(kv['watchdog_trips'])
    if threshold == -1.0:
        # the workaround: a command every cycle, the torque never drops
        assert len(loop.sent) == len(loop.samples) and trips == 0
        assert set(efforts) == {TORQUE}
    else:
        # the limitation: sent only when the effort state differs from the command, so
        # the sim's watchdog drops the torque to 0 every command_timeout until it is resent
        # (a resend goes out on the few cycles until the sim reports the torque applied)
        assert trips >= 3 and len(loop.sent) <= 3 * (1 + trips) < len(loop.samples) / 10
        assert 0.0 in efforts and TORQUE in efforts
