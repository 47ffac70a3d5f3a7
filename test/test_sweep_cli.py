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
The ``sweep`` command: serial against a real dask scheduler with two worker processes.

Everything binds 127.0.0.1: the external cluster of the module fixture (a scheduler and two
nanny-managed worker processes), and the local cluster ``--workers 2`` starts in a child
process.  Results must equal the serial run bit for bit (the JSON byte for byte without its
``timing`` and ``scheduler`` entries); the peaks of a few cases are checked against the
per-case exact ZOH (integrate.paper_step_response), independent of the sweep code.
"""

import json
import logging
import math
import os
import select
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from ros_helpers import child_env, REPO
from shaftbeam_ros.physics.params import NondimParams, ServoParams
from shaftbeam_ros.sim import sweep
from shaftbeam_ros.sim.integrate import paper_step_response
from shaftbeam_ros.tools import sweep_cli

pytestmark = pytest.mark.timeout(120)

SMALL = ['--K', '0.1:10:7:log', '--mu-b', '0.1,0.3', '--mu-s', '0.05:0.3:4',
         '--r-ratio', '0.1,0.2', '--tau-end', '100']


def _run(args, capsys):
    code = sweep_cli.main(args)
    out, err = capsys.readouterr()
    return code, out, err


def _load(path):
    return json.loads(path.read_text())


def _comparable(result):
    """Return the results JSON without the entries that may differ between runs."""
    r = dict(result)
    r.pop('timing')
    r.pop('scheduler')
    return json.dumps(r, indent=1, allow_nan=False)


def _reference_peaks(case, r_ratio, tau_end, theta_max=math.pi / 2, dtau=0.01):
    """Peak |psi|, |q_b| of one case by the per-case exact ZOH (not the sweep code)."""
    k, mb, ms = case
    p = NondimParams(K=k, mu_b=mb, mu_s=ms, r_ratio=r_ratio, zeta_s=0.02, zeta_b=0.02)
    _, x, _ = paper_step_response(p,
                                  ServoParams(0.06, 0.7), theta_max=theta_max,
                                  tau_end=tau_end, dtau=dtau)
    return np.max(np.abs(x[:, 1])), np.max(np.abs(x[:, 2]))


def test_external_scheduler_equals_serial_bit_for_bit(cluster, tmp_path, capsys):
    ser, ext = tmp_path / 'serial.json', tmp_path / 'external.json'
    base = ['--grid', 'paper', '--tau-end', '60', '--quiet']
    assert _run(base + ['--serial', '--out', str(ser)], capsys)[0] == 0
    code, _, err = _run(base + ['--scheduler', cluster.scheduler_address, '--chunk', '700',
                                '--out', str(ext)], capsys)
    assert code == 0, err
    a, b = _load(ser), _load(ext)
    assert b['scheduler']['mode'] == 'external' and b['scheduler']['workers'] == 2
    assert b['scheduler']['tasks'] == 15                  # ceil(10,000 / 700)
    assert a['scheduler']['mode'] == 'serial'
    assert _comparable(a) == _comparable(b)
    # the grid is sweep.paper_grid's, in its order (K slowest)
    _, (kk, bb, ss) = sweep.paper_grid()
    assert a['count'] == 10_000
    assert np.array_equal(a['cases']['K'], kk) and np.array_equal(a['cases']['mu_s'], ss)
    assert np.array_equal(a['cases']['mu_b'], bb)
    for i in (0, 4321, 9999):
        ref = _reference_peaks((kk[i], bb[i], ss[i]), 0.2, 60.0)
        got = (a['peaks']['psi'][i], a['peaks']['q_b'][i])
        assert got == pytest.approx(ref, rel=1e-10)


def test_peak_sweep_with_a_client_equals_serial(cluster):
    from distributed import Client
    _, (kk, bb, ss) = sweep.paper_grid(5, 4, 3)
    with Client(cluster, set_as_default=False) as client:
        remote = sweep.peak_sweep(kk, bb, ss, tau_end=80.0, chunk=7, client=client)
    assert np.array_equal(remote, sweep.peak_sweep(kk, bb, ss, tau_end=80.0))


def test_a_scheduler_without_workers_is_refused(tmp_path, capsys):
    from distributed import LocalCluster
    with LocalCluster(n_workers=0, processes=True, host='127.0.0.1',
                      dashboard_address='127.0.0.1:0', silence_logs=logging.ERROR) as empty:
        code, _, err = _run(['--scheduler', empty.scheduler_address, '--connect-timeout', '1',
                             '--out', str(tmp_path / 'r.json')], capsys)
    assert code == 2
    assert err == (f'sweep: error: the scheduler at {empty.scheduler_address} has no worker '
                   '(waited 1 s)\n')


def test_local_cluster_of_two_workers_equals_serial(tmp_path, capsys):
    ser, loc = tmp_path / 'serial.json', tmp_path / 'local.json'
    assert _run(SMALL + ['--serial', '--quiet', '--out', str(ser)], capsys)[0] == 0
    res = subprocess.run(
        [sys.executable, '-m', 'shaftbeam_ros.tools.sweep_cli', *SMALL, '--workers', '2',
         '--chunk', '5', '--progress', '--out', str(loc)],
        env=child_env(), cwd=str(tmp_path), capture_output=True, text=True, timeout=90)
    assert res.returncode == 0, res.stderr
    a, b = _load(ser), _load(loc)
    assert b['scheduler']['mode'] == 'local' and b['scheduler']['workers'] == 2
    assert b['scheduler']['address'].startswith('tcp://127.0.0.1:')
    assert b['scheduler']['tasks'] == 2 * math.ceil(56 / 5)   # two r_ratio groups
    assert _comparable(a) == _comparable(b)
    assert 'Traceback' not in res.stderr
    assert 'sweep: 112/112 cases (100 %)' in res.stderr and ', done' in res.stderr
    # r_ratio is the outer axis: the second half of the cases is r_ratio = 0.2
    assert a['cases']['r_ratio'] == [0.1] * 56 + [0.2] * 56
    i = 56 + 13
    case = (a['cases']['K'][i], a['cases']['mu_b'][i], a['cases']['mu_s'][i])
    assert (a['peaks']['psi'][i], a['peaks']['q_b'][i]) == pytest.approx(
        _reference_peaks(case, 0.2, 100.0), rel=1e-10)


def test_grid_file_with_overrides(tmp_path, capsys):
    grid = tmp_path / 'grid.yaml'
    # unquoted ranges: YAML 1.1 would read 1:10:10 as the base-60 integer 4210
    grid.write_text('K: 1:10:10\nmu_b: [0.1, 0.2]\nmu_s: 0.1\ntau_end: 50\n'
                    'theta_max: pi/4\noutputs: [psi, q_b]\n')
    out = tmp_path / 'r.json'
    code, _, err = _run(['--grid', str(grid), '--mu-s', '0.05,0.15', '--serial', '--quiet',
                         '--out', str(out)], capsys)
    assert code == 0, err
    r = _load(out)
    assert r['grid']['source'] == str(grid)
    assert r['settings']['tau_end'] == 50.0 and r['settings']['theta_max'] == math.pi / 4
    assert np.array_equal(r['grid']['axes']['K'], np.linspace(1.0, 10.0, 10))
    assert r['grid']['axes']['mu_s'] == [0.05, 0.15]           # the option wins
    assert r['count'] == 40
    i = r['cases']['K'].index(4.0)
    assert (r['cases']['mu_b'][i], r['cases']['mu_s'][i]) == (0.1, 0.05)
    ref = _reference_peaks((4.0, 0.1, 0.05), 0.2, 50.0, theta_max=math.pi / 4)
    assert (r['peaks']['psi'][i], r['peaks']['q_b'][i]) == pytest.approx(ref, rel=1e-10)


def test_skip_invalid_drops_exactly_the_negative_disk_inertia_cases(tmp_path, capsys):
    out = tmp_path / 'r.json'
    args = ['--K', '1', '--mu-b', '0.2:1.0:9', '--mu-s', '0.1:0.9:9', '--tau-end', '10',
            '--serial', '--out', str(out)]
    code, _, err = _run(args, capsys)
    assert code == 2 and 'negative disk inertia' in err and '--skip-invalid' in err
    assert not out.exists()
    code, _, err = _run(args + ['--skip-invalid'], capsys)
    assert code == 0, err
    mb, ms = np.meshgrid(np.linspace(0.2, 1.0, 9), np.linspace(0.1, 0.9, 9), indexing='ij')
    frac = (1.2 ** 3 - 0.2 ** 3) / 3.0
    valid = (1.0 - ms - mb * frac) >= -1e-12
    r = _load(out)
    assert r['count'] == int(valid.sum()) and r['skipped_invalid'] == int((~valid).sum())
    assert all(s + b * frac <= 1.0 + 1e-12
               for b, s in zip(r['cases']['mu_b'], r['cases']['mu_s']))


@pytest.mark.parametrize('content, args, match', [
    (None, [], 'cannot read grid file'),
    ('K: [1, 2\n', [], 'not valid YAML'),
    ('- 1\n- 2\n', [], 'must be a mapping'),
    ('K: 1\nkay: 2\n', [], 'unknown key(s) kay'),
    ('K: "1:2"\n', [], 'a range is lo:hi:n'),
    ('K: a:b:3\n', [], 'a range is lo:hi:n'),
    ('K: -1:2:3:log\n', [], 'log range needs lo, hi > 0'),
    ('K: 0\n', [], 'K must be finite and > 0'),
    ('mu_s: [0.1, 1.5]\n', [], 'mu_s must be finite and in (0, 1)'),
    ('K: .nan\n', [], 'K: expected a number'),
    ('tau_end: 1.005\n', [], 'multiple of dtau'),
    ('outputs: [psi, theta_d]\n', [], 'unknown output(s) theta_d'),
    ('theta_max: pi/zero\n', [], 'invalid angle'),
    ('K: 1\n', ['--workers', '0'], '--workers must be in 1..1024'),
    ('K: 1\n', ['--chunk', '0'], '--chunk must be >= 1'),
    ('K: 1\n', ['--bogus'], 'unrecognized arguments'),
])
def test_bad_input_is_one_message_and_exit_2(tmp_path, capsys, content, args, match):
    grid = tmp_path / 'grid.yaml'
    if content is not None:
        grid.write_text(content)
    out = tmp_path / 'r.json'
    code, stdout, err = _run(['--grid', str(grid), '--out', str(out), *(args or ['--serial'])],
                             capsys)          # the option checks fail before any cluster
    assert code == 2, err
    assert match in err and err.startswith('sweep: error: '), err
    assert err.count('\n') == 1 and 'Traceback' not in err
    assert not out.exists() and stdout == ''


def test_out_into_a_missing_directory(tmp_path, capsys):
    code, _, err = _run(['--serial', '--out', str(tmp_path / 'no' / 'r.json')], capsys)
    assert code == 2 and 'cannot write into' in err and err.count('\n') == 1


def _closed_port():
    s = socket.socket()
    s.bind(('127.0.0.1', 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.mark.parametrize('address', [f'tcp://127.0.0.1:{_closed_port()}', 'nonsense://x'])
def test_unreachable_scheduler_exit_2(tmp_path, capsys, address):
    out = tmp_path / 'r.json'
    t0 = time.monotonic()
    code, _, err = _run(['--scheduler', address, '--connect-timeout', '2', '--out', str(out)],
                        capsys)
    assert code == 2, err
    assert err.startswith(f'sweep: error: cannot connect to the scheduler at {address}: ')
    assert err.count('\n') == 1 and 'Traceback' not in err and not out.exists()
    assert time.monotonic() - t0 < 30.0        # it gave up (bounded: not a timing claim)


def test_a_runtime_failure_is_exit_1_and_writes_nothing(tmp_path, capsys, monkeypatch):
    def broken(job):
        raise FloatingPointError('a broken worker')
    monkeypatch.setattr(sweep, '_peak_chunk', broken)
    out = tmp_path / 'r.json'
    code, _, err = _run(['--serial', '--quiet', '--out', str(out)], capsys)
    assert code == 1
    assert err == 'sweep: error: FloatingPointError: a broken worker\n'
    assert not out.exists() and not list(tmp_path.iterdir())


def test_out_dash_writes_the_json_to_stdout(capsys):
    code, out, err = _run(['--serial', '--quiet', '--tau-end', '5', '--out', '-'], capsys)
    assert code == 0 and err == ''
    r = json.loads(out)
    assert r['count'] == 1 and r['cases']['K'] == [1.0]
    assert r['peaks']['psi'][0] == pytest.approx(
        _reference_peaks((1.0, 0.1, 0.1), 0.2, 5.0)[0], rel=1e-10)


def _start_long_sweep(tmp_path, *args):
    """Start a sweep that runs for tens of seconds; return it once it shows progress."""
    out = tmp_path / 'never.json'
    p = subprocess.Popen(
        [sys.executable, '-m', 'shaftbeam_ros.tools.sweep_cli', '--grid', 'paper', '--tau-end',
         '6000', '--progress', '--out', str(out), *args],
        env=child_env(), cwd=str(REPO), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, start_new_session=True)
    deadline = time.monotonic() + 60.0
    first = ''
    while time.monotonic() < deadline and not first.startswith('sweep: '):
        ready, _, _ = select.select([p.stderr], [], [], 1.0)
        if ready:
            first = p.stderr.readline()
            if first == '':
                break
    if not first.startswith('sweep: '):
        os.killpg(p.pid, signal.SIGKILL)
        pytest.fail(f'no progress line: {first!r} {p.communicate()}')
    return p, out, first


def _group_gone(pgid, wait=15.0):
    deadline = time.monotonic() + wait
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.1)
    return False


def test_ctrl_c_closes_the_cluster_and_exits_130(tmp_path):
    p, out, first = _start_long_sweep(tmp_path, '--workers', '2')
    os.killpg(p.pid, signal.SIGINT)           # what a terminal's Ctrl-C does: the group
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, first + err
    assert 'interrupted; cluster closed, no results written' in err
    assert 'Traceback' not in err and 'KeyboardInterrupt' not in err, err
    assert _group_gone(p.pid), 'processes of the sweep still running'
    assert not out.exists()


def test_sigterm_on_a_serial_run_exits_143(tmp_path):
    p, out, first = _start_long_sweep(tmp_path, '--serial', '--chunk', '100')
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 143, first + err
    assert 'terminated' in err and 'Traceback' not in err
    assert _group_gone(p.pid) and not out.exists()
