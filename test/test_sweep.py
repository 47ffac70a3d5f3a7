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

"""The vectorised sweep against the per-case exact ZOH of integrate.paper_step_response."""

import math

import numpy as np
import pytest
from shaftbeam_ros.physics.paper_model import ShaftBeamModel
from shaftbeam_ros.physics.params import paper_params, ServoParams
from shaftbeam_ros.sim import sweep
from shaftbeam_ros.sim.integrate import paper_step_response

SERVO = ServoParams(0.06, 0.7)
CASES = [(0.1, 0.1, 0.1), (5.0, 0.1, 0.3), (0.01, 0.8, 0.02), (100.0, 0.05, 0.5),
         (1.0, 0.3, 0.1)]


def _arrays(cases):
    return tuple(np.array(v) for v in zip(*cases))


def _reference(case, tau_end, dtau, theta_max=math.pi / 2, x0=None):
    _, x, _ = paper_step_response(paper_params(*case), SERVO, theta_max=theta_max,
                                  tau_end=tau_end, dtau=dtau, x0=x0)
    return x


def test_matrices_are_the_model():
    a, b, phi_s = sweep.build_systems(*_arrays(CASES))
    for i, c in enumerate(CASES):
        m = ShaftBeamModel(paper_params(*c), SERVO, 'position')
        assert a[i] == pytest.approx(m.A, abs=1e-12)
        assert b[i] == pytest.approx(m.B[:, 0], abs=1e-14)
        assert phi_s[i] == pytest.approx(m.phi_s, rel=1e-14)


def test_series_equals_per_case_zoh():
    y = sweep.step_series(*_arrays(CASES), tau_end=150.0, dtau=0.05)
    assert y.shape == (len(CASES), 2, 3001)
    for i, c in enumerate(CASES):
        x = _reference(c, 150.0, 0.05)
        scale = np.max(np.abs(x[:, 1:3]))
        assert np.max(np.abs(y[i, 0] - x[:, 1])) < 1e-11 * scale
        assert np.max(np.abs(y[i, 1] - x[:, 2])) < 1e-11 * scale


def test_shaft_coordinate_outputs():
    """q_s = psi / phi_s(l_s), per case, as in the model's outputs."""
    from shaftbeam_ros.physics.paper_model import OUTPUT_NAMES
    col = OUTPUT_NAMES.index('q_s')
    y = sweep.step_series(*_arrays(CASES), tau_end=60.0, dtau=0.05, outputs=('q_s', 'psi'))
    pk = sweep.peak_sweep(*_arrays(CASES), tau_end=60.0, dtau=0.05, outputs=('q_s',))
    for i, c in enumerate(CASES):
        _, _, out = paper_step_response(paper_params(*c), SERVO, tau_end=60.0, dtau=0.05)
        assert np.max(np.abs(y[i, 0] - out[:, col])) < 1e-11 * np.max(np.abs(out[:, col]))
        assert pk[i, 0] == pytest.approx(np.max(np.abs(out[:, col])), rel=1e-10)


def test_per_case_input_and_initial_state():
    """One call mixing a servo step from rest and a free vibration (theta_max per case)."""
    case = (1.0, 0.1, 0.1)
    m = ShaftBeamModel(paper_params(*case), SERVO)
    x0 = np.stack([np.zeros(6), m.state_from(q_b=0.1)])
    y = sweep.step_series(*_arrays([case, case]), tau_end=50.0, dtau=0.05,
                          theta_max=[math.pi / 2, 0.0], x0=x0)
    step = _reference(case, 50.0, 0.05)
    free = _reference(case, 50.0, 0.05, theta_max=0.0, x0=x0[1])
    assert np.max(np.abs(y[0].T - step[:, 1:3])) < 1e-12
    assert np.max(np.abs(y[1].T - free[:, 1:3])) < 1e-12


def test_free_vibration_series():
    case = (5.0, 0.1, 0.1)
    m = ShaftBeamModel(paper_params(*case), SERVO)
    x0 = m.state_from(q_s=0.1)
    y = sweep.step_series(*_arrays([case]), tau_end=100.0, dtau=0.05, theta_max=0.0, x0=x0,
                          outputs=('psi', 'q_b', 'q_b_dot'))
    x = _reference(case, 100.0, 0.05, theta_max=0.0, x0=x0)
    assert np.max(np.abs(y[0].T - x[:, [1, 2, 5]])) < 1e-12


@pytest.mark.parametrize('tau_end, dtau', [(600.0, 0.01), (7.3, 0.01), (5.0, 1.0)])
def test_peaks_equal_per_case_peaks(tau_end, dtau):
    """Also short horizons still rising at the end: samples past tau_end must not count."""
    pk = sweep.peak_sweep(*_arrays(CASES), tau_end=tau_end, dtau=dtau)
    for i, c in enumerate(CASES):
        x = _reference(c, tau_end, dtau)
        ref = [np.max(np.abs(x[:, 1])), np.max(np.abs(x[:, 2]))]
        assert pk[i] == pytest.approx(ref, rel=1e-10)


def test_all_states_chunked_buffer():
    """Six outputs over 60,000 samples need several buffer chunks per case."""
    outputs = ('theta_m', 'psi', 'q_b', 'theta_m_dot', 'psi_dot', 'q_b_dot')
    pk = sweep.peak_sweep(*_arrays(CASES[:2]), tau_end=600.0, dtau=0.01, outputs=outputs,
                          chunk=1)
    for i, c in enumerate(CASES[:2]):
        x = _reference(c, 600.0, 0.01)
        assert pk[i] == pytest.approx(np.max(np.abs(x), axis=0), rel=1e-10)


def test_two_workers_same_result():
    (_, _, _), (k, mb, ms) = sweep.paper_grid(3, 2, 2)
    one = sweep.peak_sweep(k, mb, ms, tau_end=60.0, chunk=3)
    two = sweep.peak_sweep(k, mb, ms, tau_end=60.0, chunk=3, workers=2)
    assert np.array_equal(one, two)


def test_grid_is_valid_and_contains_paper_values():
    (k, mb, ms), (kk, bb, ss) = sweep.paper_grid()
    assert kk.size == 10_000
    for v in (0.1, 1.0):
        assert np.any(np.isclose(k, v, rtol=1e-12))
    for v in (0.1, 0.3):
        assert np.any(np.isclose(mb, v, rtol=1e-12)) and np.any(np.isclose(ms, v, rtol=1e-12))
    assert np.all(ss + bb * (1.2 ** 3 - 0.2 ** 3) / 3 <= 1.0)


@pytest.mark.parametrize('K, mu_b, mu_s, match', [
    (0.0, 0.1, 0.1, 'K must be > 0'), (math.inf, 0.1, 0.1, 'K must be finite'),
    (1.0, 1.0, 0.5, 'negative disk inertia'), (1.0, 0.1, 1.0, 'mu_s must be in'),
    (1.0, -0.1, 0.1, 'mu_b must be > 0')])
def test_invalid_cases_are_named(K, mu_b, mu_s, match):
    with pytest.raises(ValueError, match=match):
        sweep.peak_sweep([1.0, K], [0.1, mu_b], [0.1, mu_s], tau_end=1.0)


def test_bad_horizon_and_output():
    with pytest.raises(ValueError, match='multiple of dtau'):
        sweep.peak_sweep(1.0, 0.1, 0.1, tau_end=1.005, dtau=0.01)
    with pytest.raises(ValueError, match='unknown output'):
        sweep.peak_sweep(1.0, 0.1, 0.1, tau_end=1.0, outputs=('theta_d',))
