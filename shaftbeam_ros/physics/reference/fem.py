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
Independent finite-element model of the shaft-disk-beam rig (reference for the modal models).

Nondimensional as in :mod:`shaftbeam_ros.physics.reference.exact_frequency` (energies over J_T
Omega^2, zeta = z / l_s, xi = x / l_b, tau = Omega t), so K, mu_b, mu_s and r/l_b fix the result:

- shaft: n_shaft linear torsion elements on zeta in [0, 1]; the nodal unknowns are absolute
  rotations theta(zeta_j) = theta_m + psi(zeta_j); element stiffness (mu_b / K) / h [[1, -1],
  [-1, 1]], consistent mass mu_s h / 6 [[2, 1], [1, 2]];
- disk: the last shaft node, with the lumped inertia j_d = J_d / J_T;
- beam: n_beam Hermite cubic elements for the absolute transverse displacement W = w / l_b,
  nodal unknowns (W, dW/dxi); stiffness mu_b int W''^2, consistent mass mu_b int W^2;
- coupling: the beam root is clamped to the disk at radius r, W(0) = (r/l_b) theta_d and
  W'(0) = theta_d (a rigid constraint, eliminated by the transformation T = [r/l_b, 1]^T);
- motor: held fixed (theta_m = 0, position mode) or free with inertia j_m = J_m / J_T.

The generalised eigenproblem K v = omega^2 M v is solved with scipy.linalg.eigh.  Linear
shaft elements converge as h^2, so :func:`natural_frequencies` by default Richardson-
extrapolates two meshes (h and h / 2).  No ROS imports.
"""

import math

import numpy as np
from scipy.linalg import eigh

from ..params import NondimParams


def _hermite(h):
    """
    Hermite cubic beam element on length h, unknowns (W1, h W1', W2, h W2') [-].

    Scaling the slopes by h keeps both matrices O(1) per element, so the global
    eigenproblem stays well conditioned on fine meshes.
    """
    k = np.array([[12.0, 6.0, -12.0, 6.0], [6.0, 4.0, -6.0, 2.0],
                  [-12.0, -6.0, 12.0, -6.0], [6.0, 2.0, -6.0, 4.0]]) / h ** 3
    m = np.array([[156.0, 22.0, 54.0, -13.0], [22.0, 4.0, 13.0, -3.0],
                  [54.0, 13.0, 156.0, -22.0], [-13.0, -3.0, -22.0, 4.0]]) * h / 420.0
    return k, m


def _scatter(glob, cols, t, elem):
    """Add t^T elem t to glob[cols, cols] (t maps the global cols to the element dofs)."""
    glob[np.ix_(cols, cols)] += t.T @ elem @ t


def assemble(params, n_shaft=200, n_beam=40, motor='fixed'):
    """
    Assemble the global mass and stiffness matrices.

    Parameters
    ----------
    params : NondimParams
        K (0 <= K <= inf), mu_b, mu_s, r_ratio (and jm_ratio for a free motor).
    n_shaft : int
        Number of shaft elements (ignored for K = 0: the shaft is rigid).
    n_beam : int
        Number of beam elements.
    motor : {'fixed', 'free'}
        Motor held (position mode) or free (torque mode, inertia jm_ratio).

    Returns
    -------
    tuple of numpy.ndarray
        (M, K) over J_T Omega^2 [-].  Unknowns: shaft node rotations [rad] (node 0, the
        motor, only if free; the last one is the disk), then (W, h W') at beam nodes
        1..n_beam (h = 1 / n_beam).

    """
    if not isinstance(params, NondimParams):
        raise TypeError(f'params must be NondimParams, got {type(params).__name__}')
    if motor not in ('fixed', 'free'):
        raise ValueError(f"motor must be 'fixed' or 'free', got {motor!r}")
    n_shaft, n_beam = int(n_shaft), int(n_beam)
    if n_shaft < 1 or n_beam < 1:
        raise ValueError(f'need at least one element each, got {n_shaft}, {n_beam}')
    p = params
    free = motor == 'free'
    jd = max(p.disk_ratio, 0.0)
    if p.K == 0.0:
        # rigid shaft: motor, shaft and disk turn together (held, or one free rotation)
        n_rot = 1 if free else 0
    else:
        n_rot = n_shaft + (1 if free else 0)
    n = n_rot + 2 * n_beam
    m_g, k_g = np.zeros((n, n)), np.zeros((n, n))
    disk = n_rot - 1 if n_rot else None
    if p.K == 0.0:
        if free:
            m_g[0, 0] += p.jm_ratio + jd + p.mu_s
    else:
        h = 1.0 / n_shaft
        ks = 0.0 if math.isinf(p.K) else p.mu_b / p.K / h
        ke = ks * np.array([[1.0, -1.0], [-1.0, 1.0]])
        me = p.mu_s * h / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])
        first = 0 if free else -1          # dof of shaft node j is j + first (node 0: motor)
        for e in range(n_shaft):
            dofs = [d for d in (e + first, e + 1 + first) if d >= 0]
            t = np.eye(2)[[i for i, d in enumerate((e + first, e + 1 + first)) if d >= 0]].T
            _scatter(m_g, dofs, t, me)
            _scatter(k_g, dofs, t, ke)
        m_g[disk, disk] += jd
        if free:
            m_g[0, 0] += p.jm_ratio
    hb = 1.0 / n_beam
    kb, mb = _hermite(hb)
    kb, mb = p.mu_b * kb, p.mu_b * mb
    for e in range(n_beam):
        tip = [n_rot + 2 * e, n_rot + 2 * e + 1]
        if e > 0:
            cols = [n_rot + 2 * (e - 1), n_rot + 2 * (e - 1) + 1] + tip
            t = np.eye(4)
        elif disk is not None:
            # clamped to the disk: W(0) = (r / l_b) theta_d, h W'(0) = h theta_d
            cols = [disk] + tip
            t = np.zeros((4, 3))
            t[0, 0], t[1, 0], t[2, 1], t[3, 2] = p.r_ratio, hb, 1.0, 1.0
        else:
            cols = tip
            t = np.zeros((4, 2))
            t[2, 0], t[3, 1] = 1.0, 1.0
        _scatter(m_g, cols, t, mb)
        _scatter(k_g, cols, t, kb)
    return m_g, k_g


def mesh_frequencies(params, n=3, n_shaft=200, n_beam=40, motor='fixed'):
    """
    Lowest n positive natural frequencies of one mesh [rad per tau].

    Zero frequencies (the free motor's rigid rotation; for K = inf the shaft nodes and the
    disk-beam rotation, which no stiffness holds) are dropped.

    Parameters
    ----------
    params : NondimParams
        Parameters.
    n : int
        How many frequencies.
    n_shaft, n_beam : int
        Mesh.
    motor : {'fixed', 'free'}
        Motor held or free.

    Returns
    -------
    numpy.ndarray
        Frequencies, increasing [rad per tau].

    """
    m_g, k_g = assemble(params, n_shaft, n_beam, motor)
    n_zero = 1 if motor == 'free' else 0
    if math.isinf(params.K):
        n_zero += n_shaft
    top = min(n + n_zero, m_g.shape[0])
    # Solve M v = mu (K + s M) v for the largest mu = 1 / (omega^2 + s): the low
    # frequencies then come out with relative accuracy, which K v = omega^2 M v on a fine
    # mesh (cond(K) ~ 1e9) does not give; s = 1 [per tau^2] keeps K + s M definite when
    # there are zero frequencies.
    shift = 1.0
    mu = eigh(m_g, k_g + shift * m_g, eigvals_only=True,
              subset_by_index=[m_g.shape[0] - top, m_g.shape[0] - 1], driver='gvx')
    w2 = np.sort(1.0 / mu - shift)
    return np.sqrt(np.clip(w2[n_zero:], 0.0, None))[:n]


def natural_frequencies(params, n=3, n_shaft=200, n_beam=40, motor='fixed',
                        extrapolate=True):
    """
    Lowest n positive natural frequencies, Richardson-extrapolated in the mesh [rad per tau].

    Parameters
    ----------
    params : NondimParams
        Parameters.
    n : int
        How many frequencies.
    n_shaft, n_beam : int
        Coarse mesh; the fine one has twice the elements.
    motor : {'fixed', 'free'}
        Motor held or free.
    extrapolate : bool
        If True return (4 f(h/2) - f(h)) / 3 (shaft elements converge as h^2), else the
        coarse-mesh values.

    Returns
    -------
    numpy.ndarray
        Frequencies, increasing [rad per tau].

    """
    coarse = mesh_frequencies(params, n, n_shaft, n_beam, motor)
    if not extrapolate:
        return coarse
    fine = mesh_frequencies(params, n, 2 * n_shaft, 2 * n_beam, motor)
    return (4.0 * fine - coarse) / 3.0
