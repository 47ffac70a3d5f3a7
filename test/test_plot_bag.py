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
import struct
import subprocess
import sys

from geometry_msgs.msg import Point, WrenchStamped
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from shaftbeam_ros.bags import bag_data, bag_io
from shaftbeam_ros.tools import plot_bag
from visualization_msgs.msg import Marker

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


def _png_size(path):
    """Return (width, height) [px] from a PNG's IHDR chunk."""
    head = path.read_bytes()[:24]
    return struct.unpack('>II', head[16:24])


def _step_bag(path, duration=3.0, tail=0.5, tau_m=0.4, dt=0.01, marker_every=25):
    """Record a step at t = 0 to 1.2 rad, theta_m = 1.2 (1 - exp(-t / tau_m)), past the end."""
    scen = {'scenario': {'name': 'step', 'command_mode': 'position', 'duration': duration,
                         'model': {}},
            'derived': {'phi_s_ls': PHI, 'omega_ref': 10.0, 'beam_length': LB}}
    t = np.arange(int(round((duration + tail) / dt)) + 1) * dt
    theta_m = 1.2 * (1.0 - np.exp(-t / tau_m))
    tip = 0.002 * np.sin(2 * np.pi * t)
    xs = np.linspace(0.1, 0.6, 11)
    with bag_io.BagWriter(path) as w:
        w.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        w.add_topic('/joint_command', 'sensor_msgs/msg/JointState')
        w.add_topic('/beam_marker', 'visualization_msgs/msg/Marker')
        w.write_string('/experiment/scenario', json.dumps(scen))
        for k in range(t.size):
            js = JointState()
            _stamp(js, t[k])
            js.name = ['motor', 'disk', 'shaft_twist', 'beam_tip']
            js.position = [theta_m[k], theta_m[k], 0.0, tip[k]]
            js.velocity = [0.0] * 4
            js.effort = [0.0] * 4
            w.write_raw('/joint_states', serialize_message(js))
            c = JointState()
            c.header.stamp = js.header.stamp
            c.name = ['motor']
            c.position = [1.2]
            w.write_raw('/joint_command', serialize_message(c))
            if k % marker_every == 0:
                # the beam rotated by theta_d, deflected by a known shape (no rim: r = 0)
                m = Marker()
                m.header.stamp = js.header.stamp
                defl = 0.01 * ((xs - 0.1) / 0.5) ** 2
                c_, s_ = np.cos(theta_m[k]), np.sin(theta_m[k])
                m.points = [Point(x=float(c_ * x - s_ * y), y=float(s_ * x + c_ * y))
                            for x, y in zip(xs - 0.1, defl)]
                w.write_raw('/beam_marker', serialize_message(m))
    return t, theta_m


def test_the_record_is_cut_at_the_scenario_duration(tmp_path):
    t, _ = _step_bag(str(tmp_path / 's'))
    d = bag_data.load(str(tmp_path / 's'))
    assert d.duration == 3.0 and d.t[-1] == pytest.approx(3.5)
    cut = d.trimmed()
    assert cut.t[-1] == pytest.approx(3.0) and cut.t.size == np.sum(t <= 3.0 + 1e-9)
    assert cut.command_t.size == cut.t.size and cut.marker_t.max() <= 3.0 + 1e-9
    assert len(cut.marker_points) == cut.marker_t.size
    for args, n in (([], cut.t.size), (['--full'], t.size)):
        csv = tmp_path / f'{len(args)}.csv'
        assert plot_bag.main([str(tmp_path / 's'), '-o', str(tmp_path / 'p.png'),
                              '--csv', str(csv), *args]) == 0
        assert np.loadtxt(csv, delimiter=',', skiprows=1).shape[0] == n


def test_the_command_panel_spans_the_step_until_the_motor_settled(tmp_path):
    _step_bag(str(tmp_path / 's'))
    d = bag_data.load(str(tmp_path / 's')).trimmed()
    a, b = plot_bag.command_window(d)
    # |theta_m - 1.2| <= 2 % of 1.2 from t = tau ln 50 on; the window adds 20 %
    settle = 0.4 * np.log(50.0)
    assert a == 0.0
    assert b == pytest.approx(1.2 * settle, abs=1.2 * 0.01 + 1e-9)


@pytest.mark.parametrize('dpi', [150, 200])
def test_dpi_si_and_live_figures(tmp_path, dpi):
    _step_bag(str(tmp_path / 's'))
    out = tmp_path / 'si.png'
    assert plot_bag.main([str(tmp_path / 's'), '--si', '--dpi', str(dpi), '-o',
                          str(out)]) == 0
    assert _png_size(out) == (int(7.5 * dpi), int(10.5 * dpi))
    live = tmp_path / 'live.png'
    assert plot_bag.main([str(tmp_path / 's'), '--live', '--at', '2', '--dpi', str(dpi),
                          '-o', str(live)]) == 0
    assert _png_size(live) == (12 * dpi, 7 * dpi)


def test_default_dpi_and_bad_dpi(tmp_path, capsys):
    _step_bag(str(tmp_path / 's'))
    out = tmp_path / 'd.png'
    assert plot_bag.main([str(tmp_path / 's'), '-o', str(out)]) == 0
    assert _png_size(out)[0] == int(7.5 * 150)
    with pytest.raises(SystemExit) as e:
        plot_bag.main([str(tmp_path / 's'), '--dpi', '0'])
    assert e.value.code == 2 and 'dpi must be in [10, 1200], got 0' in capsys.readouterr().err


def test_the_live_beam_is_drawn_in_its_own_frame(tmp_path):
    t, theta_m = _step_bag(str(tmp_path / 's'))
    d = bag_data.load(str(tmp_path / 's'))
    xs = np.linspace(0.1, 0.6, 11) - 0.1
    for pts, tm in zip(d.marker_points, d.marker_t):
        th = float(np.interp(tm, d.t, d.position[:, 1]))
        x, y = plot_bag._beam_in_body_frame(pts, th)
        assert np.allclose(x, xs, atol=1e-12)
        assert np.allclose(y, 0.01 * (xs / 0.5) ** 2, atol=1e-12)
