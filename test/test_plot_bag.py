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

"""plot_bag on synthesised bags: PNG written, CSV equal to the series put in, no rclpy."""

import json
import subprocess
import sys

from geometry_msgs.msg import WrenchStamped
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from shaftbeam_ros.bags import bag_data, bag_io
from shaftbeam_ros.tools import plot_bag

PHI = 0.3061            # phi_s(l_s) stored as a derived value
LB = 0.5


def _stamp(m, t):
    m.header.stamp.sec = int(t)
    m.header.stamp.nanosec = int(round((t - int(t)) * 1e9))


def _bag(path, decay, n=400, dt=0.01, mode='position'):
    scen = {'scenario': {'name': 'syn', 'command_mode': mode, 'model': {}},
            'derived': {'phi_s_ls': PHI, 'omega_ref': 10.0, 'beam_length': LB}}
    t = np.arange(n) * dt
    tip = 0.01 * np.exp(-decay * t) * np.sin(2 * np.pi * 2.0 * t)
    psi = 0.05 * np.exp(-decay * t) * np.cos(2 * np.pi * 2.0 * t)
    with bag_io.BagWriter(path) as w:
        w.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        w.add_topic('/beam_root_wrench', 'geometry_msgs/msg/WrenchStamped')
        w.add_topic('/joint_command', 'sensor_msgs/msg/JointState')
        w.write_string('/experiment/scenario', json.dumps(scen))
        for k in range(n):
            js = JointState()
            _stamp(js, t[k])
            js.name = ['motor', 'disk', 'shaft_twist', 'beam_tip']
            js.position = [0.3, 0.3 + psi[k], psi[k], tip[k]]
            js.velocity = [0.0] * 4
            js.effort = [0.0, 0.0, 0.0, 50.0 * tip[k]]
            w.write_raw('/joint_states', serialize_message(js))
            wr = WrenchStamped()
            wr.header.stamp = js.header.stamp
            wr.wrench.force.y = 50.0 * tip[k]
            w.write_raw('/beam_root_wrench', serialize_message(wr))
            c = JointState()
            c.header.stamp = js.header.stamp
            c.name = ['motor']
            if mode == 'position':
                c.position = [0.3]
            else:
                c.effort = [0.1]
            w.write_raw('/joint_command', serialize_message(c))
    return t, tip, psi


def test_plot_and_csv_match_the_series(tmp_path):
    t, tip, psi = _bag(str(tmp_path / 'a'), 0.5)
    _bag(str(tmp_path / 'b'), 2.0)
    png = tmp_path / 'cmp.png'
    code = plot_bag.main([str(tmp_path / 'a'), str(tmp_path / 'b'), '--labels', 'off', 'on',
                          '-o', str(png), '--csv', str(tmp_path / 'a.csv')])
    assert code == 0
    head = png.read_bytes()[:8]
    assert head == b'\x89PNG\r\n\x1a\n' and 10_000 < png.stat().st_size < 400_000
    with open(tmp_path / 'a.csv') as f:
        cols = f.readline().strip().split(',')
    table = np.loadtxt(tmp_path / 'a.csv', delimiter=',', skiprows=1)
    col = {c: table[:, i] for i, c in enumerate(cols)}
    assert np.allclose(col['t'], t)
    assert np.allclose(col['tip'], tip, atol=1e-12)
    assert np.allclose(col['q_b'], tip / LB, atol=1e-12)
    assert np.allclose(col['q_s'], psi / PHI, atol=1e-9)
    assert np.allclose(col['command'], 0.3)
    assert np.allclose(col['shear'], 50.0 * tip, atol=1e-12)


def test_residual_vibration_measures_the_decay(tmp_path):
    _bag(str(tmp_path / 'a'), 0.8)
    m = bag_data.residual_vibration(bag_data.load(str(tmp_path / 'a')), 0.5)
    assert m['decay_rate'] == pytest.approx(0.8, rel=0.02)


def test_torque_bag_and_tau_axis(tmp_path):
    _bag(str(tmp_path / 'tq'), 1.0, mode='torque')
    d = bag_data.load(str(tmp_path / 'tq'))
    assert d.command_mode == 'torque' and np.allclose(d.command, 0.1)
    assert plot_bag.main([str(tmp_path / 'tq'), '--tau', '-o', str(tmp_path / 'tq.png')]) == 0


def test_errors_and_no_rclpy_import(tmp_path):
    assert plot_bag.main([str(tmp_path / 'missing')]) == 2
    code = subprocess.run([sys.executable, '-c', 'import sys, shaftbeam_ros.tools.plot_bag; '
                           'sys.exit(int("rclpy" in sys.modules))']).returncode
    assert code == 0
