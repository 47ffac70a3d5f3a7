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

"""Controller nodes over topics: one command per input, values from hand-computed laws."""

import math
import threading
import time

from geometry_msgs.msg import WrenchStamped
import pytest
from rcl_interfaces.msg import ParameterType
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState

from shaftbeam_ros.ros.controllers.pd_controller import PdController
from shaftbeam_ros.ros.controllers.shear_feedback_controller import ShearFeedbackController
from shaftbeam_ros.ros.controllers.step_commander import StepCommander

pytestmark = pytest.mark.ros


class Harness:
    """A controller and a test node in one context, spun in a thread."""

    def __init__(self, domain, cls, params):
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.ctrl = cls(parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
                        context=self.ctx)
        self.node = Node('harness', context=self.ctx)
        self.cmds = []
        self.sub = self.node.create_subscription(JointState, 'joint_command',
                                                 self.cmds.append, 100)
        self.js = self.node.create_publisher(JointState, 'joint_states', 100)
        self.wr = self.node.create_publisher(WrenchStamped, 'beam_root_wrench', 100)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.ctrl)
        self.ex.add_node(self.node)
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()
        wrench = self.ctrl.needs_wrench     # subscribed only when its law reads it
        self.wait(lambda: self.js.get_subscription_count() >= 1 and
                  self.sub.get_publisher_count() >= 1 and
                  (not wrench or self.wr.get_subscription_count() >= 1))

    def _spin(self):
        try:
            while self.ctx.ok() and not self.stop.is_set():
                self.ex.spin_once(timeout_sec=0.02)
        except Exception:      # noqa: B902 - context shut down
            pass

    @staticmethod
    def wait(cond, timeout=10.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return True
            time.sleep(0.005)
        raise TimeoutError('condition not met')

    def state(self, t, theta=0.0, vel=0.0, shear=0.0):
        m = JointState()
        m.header.stamp.sec = int(t)
        m.header.stamp.nanosec = int(round((t - int(t)) * 1e9))
        m.name = ['motor', 'disk', 'shaft_twist', 'beam_tip']
        m.position = [theta, theta, 0.0, 0.0]
        m.velocity = [vel, vel, 0.0, 0.0]
        m.effort = [0.0, 0.0, 0.0, shear]
        return m

    def wrench(self, t, shear):
        w = WrenchStamped()
        w.header.stamp = self.state(t).header.stamp
        w.header.frame_id = 'beam_root'
        w.wrench.force.y = shear
        return w

    def close(self):
        self.stop.set()
        self.thread.join(timeout=5)
        self.ex.shutdown()
        self.ctrl.destroy_node()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def _stamp(msg):
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_step_commander_answers_each_state_with_the_sequence(ros_domain):
    seq = '{initial: 0.0, segments: [{type: ramp, at: 0.1, duration: 0.2, to: 1.0}]}'
    h = Harness(ros_domain, StepCommander, {'sequence': seq})
    try:
        times = [0.5 + 0.05 * k for k in range(10)]      # the sequence starts at 0.5 s
        for t in times:
            h.js.publish(h.state(t))
            h.wait(lambda: len(h.cmds) >= times.index(t) + 1)
        assert [_stamp(c) for c in h.cmds] == pytest.approx(times)
        for t, c in zip(times, h.cmds):
            s = t - 0.5
            want = 0.0 if s < 0.1 else min((s - 0.1) / 0.2, 1.0)
            assert c.name == ['motor'] and c.position[0] == pytest.approx(want)
            assert list(c.effort) == []
        assert h.ctrl.publish_counts['joint_command'] == len(times)
    finally:
        h.close()


def test_shear_controller_waits_for_the_pair_and_adds_k_f_shear(ros_domain):
    h = Harness(ros_domain, ShearFeedbackController,
                {'k_f': -0.05, 'step_value': 0.3, 'k_r': 0.0})
    try:
        h.js.publish(h.state(1.0))
        time.sleep(0.3)
        assert h.cmds == []                          # no wrench of that stamp yet
        h.wr.publish(h.wrench(1.0, 2.0))
        h.wait(lambda: len(h.cmds) == 1)
        assert h.cmds[0].position[0] == pytest.approx(0.3 - 0.05 * 2.0)
        h.wr.publish(h.wrench(1.001, -1.0))          # wrench first this time
        h.js.publish(h.state(1.001))
        h.wait(lambda: len(h.cmds) == 2)
        time.sleep(0.2)
        assert len(h.cmds) == 2
        assert h.cmds[1].position[0] == pytest.approx(0.3 + 0.05 * 1.0)
        assert _stamp(h.cmds[1]) == pytest.approx(1.001)
    finally:
        h.close()


def test_shear_controller_torque_mode_pd_plus_shear_rate(ros_domain):
    kp, kd, kf, kr, tf = 4.0, 0.5, 0.2, 0.01, 0.004
    h = Harness(ros_domain, ShearFeedbackController,
                {'command_mode': 'torque', 'kp': kp, 'kd': kd, 'k_f': kf, 'k_r': kr,
                 'rate_filter': tf, 'step_value': 1.0, 'shear_source': 'joint_states'})
    try:
        dt = 0.001
        shears = [0.0, 1.0, 1.5]
        for k, f in enumerate(shears):
            h.js.publish(h.state(2.0 + k * dt, theta=0.1, vel=0.2, shear=f))
            h.wait(lambda: len(h.cmds) == k + 1)
        # dirty derivative by hand: z_0 = F_0, z_k = z_{k-1} + a (F_{k-1} - z_{k-1})
        a = 1.0 - math.exp(-dt / tf)
        z = shears[0]
        want = []
        for k, f in enumerate(shears):
            if k:
                z += a * (shears[k - 1] - z)
            rate = (f - z) / tf
            want.append(kp * (1.0 - 0.1) - kd * 0.2 + kf * f + kr * rate)
        assert [c.effort[0] for c in h.cmds] == pytest.approx(want, rel=1e-9)
        assert all(list(c.position) == [] for c in h.cmds)
    finally:
        h.close()


def test_pd_controller_torque_and_saturation(ros_domain):
    h = Harness(ros_domain, PdController, {'command_mode': 'torque', 'kp': 10.0, 'kd': 1.0,
                                           'torque_limit': 3.0, 'step_value': 0.5})
    try:
        h.js.publish(h.state(0.0, theta=0.45, vel=0.1))
        h.wait(lambda: len(h.cmds) == 1)
        assert h.cmds[0].effort[0] == pytest.approx(10.0 * 0.05 - 1.0 * 0.1)
        h.js.publish(h.state(0.01, theta=-1.0, vel=0.0))
        h.wait(lambda: len(h.cmds) == 2)
        assert h.cmds[1].effort[0] == pytest.approx(3.0)
    finally:
        h.close()


def test_pd_controller_refuses_position_mode(ros_domain):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    try:
        with pytest.raises(ValueError):
            PdController(context=ctx)
    finally:
        rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize('cls', [StepCommander, PdController, ShearFeedbackController])
def test_every_parameter_is_described_with_a_range(ros_domain, cls):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    try:
        kw = {'parameter_overrides': [Parameter('command_mode', value='torque')]} \
            if cls is PdController else {}
        node = cls(context=ctx, **kw)
        names = [n for n in node._parameters if n != 'use_sim_time']
        assert len(names) >= 9
        for name in names:
            d = node.describe_parameter(name)
            assert d.description, name
            if d.type in (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_INTEGER):
                assert d.floating_point_range or d.integer_range, name
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=ctx)
