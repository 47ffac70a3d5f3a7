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

"""Modal analysis against the paper's Tables 1-2 and the boundary conditions (27)."""

import math

import numpy as np
import pytest
from shaftbeam_ros.physics import modal

# Table 1 of the paper: mu_s, beta_s, phi_s(l_s) (typed from the paper's text).
TABLE1 = [(0.1, 0.3111, 0.3061), (0.2, 0.4328, 0.4194), (0.3, 0.5218, 0.4984),
          (0.4, 0.5932, 0.5590), (0.5, 0.6533, 0.6078)]
# Table 2 of the paper: K and the first three beta_b l_b.
TABLE2 = [(0.0, (1.8751, 4.6941, 7.8548)), (0.1, (1.7227, 4.3995, 7.4511)),
          (1.0, (1.2479, 4.0311, 7.1341)), (5.0, (0.8700, 3.9500, 7.0825)),
          (25.0, (0.5872, 3.9314, 7.0714)), (100.0, (0.4159, 3.9278, 7.0693)),
          (1000.0, (0.2340, 3.9267, 7.0687)), (math.inf, (0.0, 3.9266, 7.0686))]


@pytest.mark.parametrize('mu_s, beta, phi', TABLE1)
def test_table1(mu_s, beta, phi):
    b = modal.shaft_root(mu_s)
    assert round(b, 4) == pytest.approx(beta, abs=1e-12)
    assert b * math.tan(b) == pytest.approx(mu_s, rel=1e-13)
    # The paper's phi_s column is sin(beta_s) evaluated at the rounded beta_s; the exact
    # value differs from it by at most 6e-5 (rows 0.2 and 0.4 round the other way).
    assert round(math.sin(round(b, 4)), 4) == pytest.approx(phi, abs=1e-12)
    assert abs(modal.shaft_mode_at_tip(mu_s) - phi) < 1e-4


@pytest.mark.parametrize('K, roots', TABLE2)
def test_table2(K, roots):
    got = modal.beam_roots(K, 3)
    assert np.round(got, 4) == pytest.approx(np.array(roots), abs=1e-12)


def _f28(beta, K):
    """Eq. (28) exactly as printed (unscaled)."""
    return (K * beta * (math.sinh(beta) * math.cos(beta) - math.cosh(beta) * math.sin(beta))
            + math.cosh(beta) * math.cos(beta) + 1.0)


@pytest.mark.parametrize('K', [0.0, 1e-6, 0.03, 0.1, 0.5, 1.0, 3.0, 5.0, 17.0, 100.0, 1e4,
                               1e8, math.inf])
def test_roots_robust(K):
    n = 12
    r = modal.beam_roots(K, n)
    assert np.all(np.diff(r) > 0.5), 'roots must be distinct and increasing'
    # each is a root of eq. (28) (relative to the size of its terms)
    for b in r:
        if b == 0.0:
            continue
        scale = (abs(K) * b + 1.0) * math.cosh(b) if math.isfinite(K) else math.cosh(b) * b
        val = _f28(b, K) if math.isfinite(K) else b * (
            math.sinh(b) * math.cos(b) - math.cosh(b) * math.sin(b))
        assert abs(val) / scale < 1e-12
    # no root missed: count sign changes of the bounded frequency function on a fine grid
    grid = np.linspace(1e-3, r[-1] + 0.5 * (r[-1] - r[-2]), 40001)
    f = np.array([modal.beam_frequency_function(b, K) for b in grid])
    changes = int(np.sum(np.signbit(f[1:]) != np.signbit(f[:-1])))
    expected = n if r[0] > 1e-3 else n - 1
    assert changes == expected


def test_roots_interlace_and_monotone_in_k():
    ks = [0.0, 0.01, 0.1, 1.0, 10.0, 100.0, math.inf]
    rs = np.array([modal.beam_roots(k, 6) for k in ks])
    assert np.all(np.diff(rs, axis=0) <= 1e-12), 'roots decrease as the shaft softens'
    clamped, pinned = rs[0], rs[-1]
    assert np.all(pinned[1:] > clamped[:-1]), 'pinned-free roots interlace clamped-free'


@pytest.mark.parametrize('K', [0.0, 0.1, 1.0, 5.0, 25.0, 1000.0, math.inf])
@pytest.mark.parametrize('index', [1, 2, 3, 6])
def test_mode_boundary_conditions(K, index):
    m = modal.beam_mode(K, index)
    assert m(1.0) == pytest.approx(1.0, abs=1e-12)
    assert m(0.0) == pytest.approx(0.0, abs=1e-9)
    d1, d2 = m.derivative(0.0, 1), m.derivative(0.0, 2)
    if math.isinf(K):
        assert abs(d2) < 1e-9
    else:
        assert abs(K * d2 - d1) < 1e-9 * max(1.0, abs(d1))
    assert abs(m.derivative(1.0, 2)) < 1e-9 * max(1.0, m.beta ** 2)
    assert abs(m.derivative(1.0, 3)) < 1e-9 * max(1.0, m.beta ** 3)


@pytest.mark.parametrize('K', [0.1, 1.0, 5.0])
def test_mode_solves_beam_equation(K):
    """Check phi'''' = beta^4 phi everywhere and the first derivative by differences."""
    m = modal.beam_mode(K)
    xi = np.linspace(0.05, 0.95, 19)
    assert m.derivative(xi, 4) == pytest.approx(m.beta ** 4 * m(xi), rel=1e-10, abs=1e-12)
    h = 1e-5
    fd = (m(xi + h) - m(xi - h)) / (2 * h)
    assert m.derivative(xi, 1) == pytest.approx(fd, rel=1e-7)


def test_mode_matches_eq26_closed_form():
    """The stored basis equals eq. (26) with the coefficients solved by hand."""
    K = 1.0
    m = modal.beam_mode(K)
    b = m.beta
    a = 1.0
    c = -a
    num = math.cosh(b) + math.cos(b) - 2 * K * b * math.sin(b)
    bb = -a * num / (math.sinh(b) + math.sin(b))
    d = 2 * K * b * a - bb
    xi = np.linspace(0, 1, 11)
    ref = a * np.cosh(b * xi) + bb * np.sinh(b * xi) + c * np.cos(b * xi) + d * np.sin(b * xi)
    ref = ref / ref[-1]
    assert m(xi) == pytest.approx(ref, abs=1e-12)


def test_hinge_mode_is_rigid_rotation():
    m = modal.beam_mode(math.inf)
    xi = np.linspace(0, 1, 5)
    assert m.beta == 0.0
    assert m(xi) == pytest.approx(xi)
    i1, i2 = m.integrals(0.2)
    assert i1 == pytest.approx(0.1 + 1 / 3)
    assert i2 == pytest.approx(1 / 3)


def test_alpha_gamma_against_quadrature():
    from scipy.integrate import quad
    K, mu_s, r = 1.0, 0.1, 0.2
    m = modal.beam_mode(K)
    i1 = quad(lambda x: (r + x) * m(x), 0, 1, epsabs=1e-14)[0]
    i2 = quad(lambda x: m(x) ** 2, 0, 1, epsabs=1e-14)[0]
    alpha, gamma = modal.alpha_gamma(K, mu_s, r)
    assert alpha == pytest.approx(i1 / i2, rel=1e-12)
    assert gamma == pytest.approx(i1 / math.sin(modal.shaft_root(mu_s)), rel=1e-12)


@pytest.mark.parametrize('bad, name', [(-1.0, 'K'), (float('nan'), 'K')])
def test_bad_k(bad, name):
    with pytest.raises(ValueError, match=name):
        modal.beam_roots(bad)


@pytest.mark.parametrize('bad', [0.0, -0.1, float('nan'), float('inf')])
def test_bad_mu_s(bad):
    with pytest.raises(ValueError, match='mu_s'):
        modal.shaft_root(bad)


@pytest.mark.parametrize('K', [1e-20, 1e-13, 1e13, 1e20])
def test_extreme_k_roots_and_modes(K):
    """Near the limits the roots sit within round-off of the limit roots; still exact BCs."""
    r = modal.beam_roots(K, 4)
    limit = modal.beam_roots(0.0 if K < 1 else math.inf, 4)
    if K < 1:
        assert r == pytest.approx(limit, rel=1e-12)
    else:
        # first root -> 0 like (3 / K)^(1/4) (hinged beam on a soft spring), others converge
        assert r[0] == pytest.approx((3.0 / K) ** 0.25, rel=1e-3)
        assert r[1:] == pytest.approx(limit[1:], rel=1e-12)
    m = modal.beam_mode(K)
    assert np.all(np.abs(m.boundary_residuals()) < 1e-9)


@pytest.mark.parametrize('mu_s', [1e-200, 1e-100, 1e-20, 1e-8, 0.999])
def test_extreme_mu_s_root(mu_s):
    b = modal.shaft_root(mu_s)
    assert b * math.tan(b) == pytest.approx(mu_s, rel=1e-14)
    if mu_s < 1e-6:
        assert b == pytest.approx(math.sqrt(mu_s) * (1 - mu_s / 6), rel=1e-12)
