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
step_commander: the paper's servo step (Fig. 2) and step / ramp / trajectory sequences.

Publishes ``joint_command`` (sensor_msgs/JointState, entry 'motor': ``position`` [rad] in
position mode, ``effort`` [N m] in torque mode).  With ``trigger: state`` (default) it
answers every ``joint_states`` with one command stamped with that state's time, so it runs
unchanged against the real-time node, the lockstep node and hardware; with ``trigger:
timer`` it publishes at ``command_rate_hz`` on the node clock.  The sequence time starts at
the stamp of the first command published (the first state, or tick, that got one); a later
stamp before that start evaluates the sequence before its start (its ``initial`` value)
and changes nothing.  :class:`CommandNode` is the base of the other controllers.

Bad input never poisons a controller: a sample whose command would not be finite (a joint
or field missing from joint_states, NaN / inf / out-of-range values: the laws of
:mod:`shaftbeam_ros.control.laws` refuse it and keep their state) gets no command, is counted in
``refused`` (printed with the publish counts at exit) and leaves every held value (the
sequence start, the law's filter) as it was, so the next valid sample gets the command a
fresh controller given only the valid samples would publish.
"""

import json
import math
import os
import signal
import sys
import threading

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

from ...control.trajectory import Trajectory


def describe(text, lo=None, hi=None, integer=False, choices=None):
    """Build a ParameterDescriptor with a description and a range (or choices)."""
    d = ParameterDescriptor(description=text)
    if choices:
        d.additional_constraints = 'one of: ' + ', '.join(choices)
    if lo is not None:
        if integer:
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
    return d


class CommandNode(Node):
    """
    Base of the controllers: parameters, the target sequence, state input, command output.

    Subclasses override :meth:`compute` (value from the target and the latest inputs) and
    :meth:`declare_own_parameters` (their parameters, and :attr:`needs_wrench`).

    Attributes
    ----------
    needs_wrench : bool
        Whether the node also subscribes to beam_root_wrench and waits for it; fixed when
        the node is built.

    """

    needs_wrench = False

    def __init__(self, node_name, **kwargs):
        super().__init__(node_name, **kwargs)
        p = self.declare_parameter
        p('command_mode', 'position', describe(
            "'position': command = servo reference theta_ref [rad] (joint_command position); "
            "'torque': command = motor torque [N m] (joint_command effort)",
            choices=('position', 'torque')))
        p('trigger', 'state', describe(
            "'state': one command per joint_states (stamped with it); 'timer': publish at "
            'command_rate_hz', choices=('state', 'timer')))
        p('command_rate_hz', 1000.0, describe('timer trigger rate [Hz]', 0.1, 100000.0))
        p('step_value', 0.0, describe(
            'step target when no sequence is given [rad or N m] (paper: pi/2 rad)',
            -1.0e6, 1.0e6))
        p('step_time', 0.0, describe('time of that step from the start [s]', 0.0, 1.0e6))
        p('sequence', '', describe(
            'YAML command sequence {initial, segments: [...]} (shaftbeam_ros.control.trajectory); '
            'overrides step_value'))
        p('sequence_file', '', describe('YAML file with the sequence (overrides sequence)'))
        p('qos_reliability', 'reliable', describe(
            'QoS reliability of joint_command and the inputs',
            choices=('reliable', 'best_effort')))
        p('qos_depth', 10, describe('keep-last depth of the command and input topics', 1,
                                    10000, integer=True))
        self.declare_own_parameters()
        g = self.get_parameter
        self.mode = g('command_mode').value
        if self.mode not in ('position', 'torque'):
            raise ValueError(f"command_mode must be 'position' or 'torque', got {self.mode!r}")
        self.trigger = g('trigger').value
        if self.trigger not in ('state', 'timer'):
            raise ValueError(f"trigger must be 'state' or 'timer', got {self.trigger!r}")
        if g('sequence_file').value:
            self.trajectory = Trajectory.from_file(g('sequence_file').value)
        elif g('sequence').value:
            try:
                self.trajectory = Trajectory.from_yaml(g('sequence').value)
            except ValueError as exc:
                raise ValueError(f'parameter sequence: {exc}') from None
        else:
            self.trajectory = Trajectory.step(g('step_value').value, g('step_time').value)
        rel = ReliabilityPolicy.RELIABLE if g('qos_reliability').value == 'reliable' else \
            ReliabilityPolicy.BEST_EFFORT
        qos = QoSProfile(depth=g('qos_depth').value, reliability=rel)
        self.publish_counts = {'joint_command': 0}
        #: samples (states, pairs or ticks) that got no command: an input missing or refused
        self.refused = 0
        self._t0 = None
        self.state = None
        self.wrench = None
        self._pub = self.create_publisher(JointState, 'joint_command', qos)
        self.create_subscription(JointState, 'joint_states', self._on_state, qos)
        if self.needs_wrench:
            from geometry_msgs.msg import WrenchStamped
            self.create_subscription(WrenchStamped, 'beam_root_wrench', self._on_wrench, qos)
        if self.trigger == 'timer':
            self.create_timer(1.0 / g('command_rate_hz').value, self._on_timer)

    def declare_own_parameters(self):
        """Declare a subclass's parameters and set :attr:`needs_wrench` (before the inputs)."""

    # ---------------------------------------------------------------- inputs
    def _on_state(self, msg):
        self.state = msg
        if self.trigger == 'state':
            self._maybe_publish(msg.header.stamp)

    def _on_wrench(self, msg):
        self.wrench = msg
        if self.trigger == 'state' and self.state is not None:
            self._maybe_publish(msg.header.stamp)

    def _on_timer(self):
        self._emit(self.get_clock().now().to_msg())

    def _maybe_publish(self, stamp):
        """Publish once the inputs for this stamp are all in (state, and wrench if used)."""
        if self.state is None or self.state.header.stamp != stamp:
            return
        if self.needs_wrench and (self.wrench is None or self.wrench.header.stamp != stamp):
            return
        self._emit(stamp)

    def _emit(self, stamp):
        t = stamp.sec + 1e-9 * stamp.nanosec
        t0 = t if self._t0 is None else self._t0   # kept only once a command is published
        target, rate = self.trajectory.evaluate(t - t0)
        value = self.compute(t, target, rate)
        if value is None or not math.isfinite(value):
            self.refused += 1
            return
        self._t0 = t0
        cmd = JointState()
        cmd.header.stamp = stamp
        cmd.name = ['motor']
        if self.mode == 'position':
            cmd.position = [float(value)]
        else:
            cmd.effort = [float(value)]
        self._pub.publish(cmd)
        self.publish_counts['joint_command'] += 1

    def joint(self, name, field='position'):
        """Return a joint_states value of the latest state (NaN when absent: refused)."""
        s = self.state
        if s is None or name not in s.name:
            return math.nan
        arr = getattr(s, field)
        i = list(s.name).index(name)
        return float(arr[i]) if len(arr) > i else math.nan

    def compute(self, t, target, target_rate):
        """Return the command for time t: here the sequence value itself."""
        return target


class StepCommander(CommandNode):
    """Open-loop command sequences (the paper's input)."""

    def __init__(self, node_name='step_commander', **kwargs):
        super().__init__(node_name, **kwargs)
        self.get_logger().info(
            f'{self.mode} mode, trigger {self.trigger}: sequence '
            f'{json.dumps(self.trajectory.as_mapping())}')


def run(node_class, args=None):
    """
    Spin a controller node until SIGINT / SIGTERM; then print its counts as one JSON line.

    ``{"node": name, "published": {"joint_command": n}, "refused": m}``.

    The signals only set a flag checked between callbacks, so a command is never cut
    between being published and being counted.
    """
    # StepCommander -> step_commander, the executable's name
    prog = ''.join('_' + c.lower() if c.isupper() and i else c.lower()
                   for i, c in enumerate(node_class.__name__))

    def fail(exc):
        print(f'{prog}: error: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2
    # DDS stays on this machine unless the user opened it (docs/reliability.md)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:       # noqa: B902 - rcl refused the command line (-p rule, ...)
        return fail(exc)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    node = None
    code = 0
    try:
        node = node_class()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, ParameterException, OSError) as exc:
        # a bad parameter (type, range, choice) or sequence: one line, no traceback
        code = fail(exc)
    finally:
        if node is not None:
            print(json.dumps({'node': node.get_name(), 'published': node.publish_counts,
                              'refused': node.refused}), flush=True)
            node.destroy_node()
        rclpy.try_shutdown()
    return code


def main(args=None):
    """Run step_commander."""
    return run(StepCommander, args)


if __name__ == '__main__':
    sys.exit(main())
