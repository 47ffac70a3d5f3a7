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
The naive baseline of benchmark 1: the same work from ``create_timer`` under ``rclpy.spin``.

What a first ROS 2 Python version of the simulator would do: one node, a wall timer of
period 1 / rate on the default (single-threaded) executor, and per tick the same work as
sim_node's loop: one ``Simulator.advance_period`` (the same exact ZOH step), then the same
``joint_states`` and ``beam_root_wrench`` messages.  Commands on ``joint_command`` are held
from the next tick.  The timer callback records its own start times; rcl timers skip the
periods they miss, so lost steps are the ticks that were due but never ran.

Run: ``python bench/naive_node.py --rate 1000 --window FILE`` (stop with SIGINT; prints
JSON over the window written into FILE by the parent).
"""

import argparse
import os
import time

from common import emit, period_stats, read_window  # noqa: I100  (bench-local, sets path)
from geometry_msgs.msg import WrenchStamped
import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from shaftbeam_ros.interface import JOINT_NAMES
from shaftbeam_ros.physics.params import paper_params
from shaftbeam_ros.sim.config import SimConfig
from shaftbeam_ros.sim.simulator import NS_PER_S, Simulator


class NaiveSim(Node):
    """create_timer + publish, the textbook way."""

    def __init__(self, rate_hz):
        super().__init__('naive_sim')
        self.sim = Simulator(SimConfig(params=paper_params(1.0, 0.1, 0.1),
                                       physics_rate_hz=int(rate_hz), command_timeout=0.0))
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE)
        self.js_pub = self.create_publisher(JointState, 'joint_states', qos)
        self.w_pub = self.create_publisher(WrenchStamped, 'beam_root_wrench', qos)
        self.create_subscription(JointState, 'joint_command', self.on_command, qos)
        self.ticks = []
        self.create_timer(1.0 / rate_hz, self.tick)

    def on_command(self, msg):
        """Hold the motor command from the next tick on."""
        try:
            self.sim.set_command(msg.position[list(msg.name).index('motor')])
        except (ValueError, IndexError):
            pass

    def tick(self):
        """One period: step, then publish joint_states and beam_root_wrench."""
        self.ticks.append(time.monotonic_ns())
        vals = self.sim.advance_period().tolist()
        ns = self.sim.sim_time_ns
        js = JointState()
        js.header.stamp.sec, js.header.stamp.nanosec = ns // NS_PER_S, ns % NS_PER_S
        js.name = list(JOINT_NAMES)
        js.position = vals[0:4]
        js.velocity = vals[4:8]
        js.effort = vals[8:12]
        w = WrenchStamped()
        w.header.stamp = js.header.stamp
        w.header.frame_id = 'beam_root'
        w.wrench.force.y = vals[11]
        w.wrench.torque.z = vals[9]
        self.js_pub.publish(js)
        self.w_pub.publish(w)


def result(ticks, window, rate_hz):
    """Statistics of the timer ticks inside the window."""
    t = np.asarray(ticks, dtype=np.int64)
    if window is None:
        return {'ticks_total': int(t.size)}
    t = t[(t >= window[0]) & (t <= window[1])]
    el = (window[1] - window[0]) / 1e9
    out = period_stats(np.diff(t), 1.0 / rate_hz)
    expected = el * rate_hz
    out.update(window_s=el, steps=int(t.size), expected_steps=expected,
               steps_short=expected - t.size,
               lost_steps=max(0, int(round(expected - t.size))), overruns=out['long_periods'])
    return out


def main(argv=None):
    """Spin the naive node until SIGINT, then print its statistics."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--rate', type=float, default=1000.0, help='timer rate [Hz]')
    ap.add_argument('--window', default=None, help='file with the window (monotonic ns)')
    a = ap.parse_args(argv)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    rclpy.init()
    node = NaiveSim(a.rate)
    print('READY', flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:       # a tick that publishes while SIGINT shuts the context down
        if rclpy.ok():
            raise
    emit(result(node.ticks, read_window(a.window) if a.window else None, a.rate))
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
