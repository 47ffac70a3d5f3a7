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
Benchmark 4: the paper's offline cases, exact ZOH against solve_ivp.

For the nine step cases (PAPER_CASES, theta_max = pi/2, consistent forcing) and the six
free vibrations (PAPER_FREE_CASES, mu_b = mu_s = 0.1, q_b(0) or q_s(0) = 0.1, no input) over
tau 0..600, sampled every dtau = 0.01, this measures side by side, case by case:

- ``zoh``: the package's exact zero-order hold (ShaftBeamModel + ZohStepper.run_constant,
  the states q_s = psi / phi_s and q_b only);
- ``paper_step_response``: the public API, which also forms all 19 outputs;
- ``batch``: all 15 cases at once with :func:`shaftbeam_ros.sim.sweep.step_series` (the same
  exact ZOH, batched; time per case = total / 15);
- ``rk45``: scipy solve_ivp RK45 at its default tolerances on eq. (32) as printed;
- ``dop853``: the reference, solve_ivp DOP853 at rtol 1e-12, atol 1e-14 on the same equations.

Errors are max |q_s - ref| and max |q_b - ref| over the samples.  The reference integrates
eq. (32) in (q_s, q_b) with its own eq. (26) mode and quadrature, independent of the package.

Run: ``python bench/bench_offline.py [--quick]`` (prints JSON).
"""

import argparse
import math
import time

from common import emit, summary  # noqa: I100  (bench-local module, sets sys.path)
import numpy as np
from scipy.integrate import quad, solve_ivp
from shaftbeam_ros.physics import modal
from shaftbeam_ros.physics.paper_model import ShaftBeamModel
from shaftbeam_ros.physics.params import PAPER_CASES, PAPER_FREE_CASES, paper_params, ServoParams
from shaftbeam_ros.sim.integrate import paper_step_response, ZohStepper
from shaftbeam_ros.sim.jobs import single_threaded_blas
from shaftbeam_ros.sim.sweep import _shaft_root, step_series

SERVO = ServoParams(0.06, 0.7)
THETA_MAX = math.pi / 2
FREE_INIT = 0.1


def _eq26_mode(K):
    """Eq. (26) with its coefficients solved by hand; normalised phi(1) = 1 [-]."""
    b = float(modal.beam_roots(K, 1)[0])
    bb = -(math.cosh(b) + math.cos(b) - 2 * K * b * math.sin(b)) / (math.sinh(b) + math.sin(b))
    d = 2 * K * b - bb

    def phi(x):
        return math.cosh(b * x) + bb * math.sinh(b * x) - math.cos(b * x) + d * math.sin(b * x)
    tip = phi(1.0)
    return b, (lambda x: phi(x) / tip)


def eq32_rhs(K, mu_b, mu_s, theta_max, r=0.2, zs=0.02, zb=0.02):
    """
    Right-hand side of eq. (32) in (q_s, q_b, q_s', q_b'), driven by eq. (37)'s theta_m''.

    Parameters
    ----------
    K, mu_b, mu_s : float
        The paper's three parameters [-].
    theta_max : float
        Servo step [rad] (0: free vibration).
    r, zs, zb : float
        r / l_b and the modal damping ratios [-].

    Returns
    -------
    callable
        f(tau, y) for solve_ivp (nondimensional time).

    """
    beta_s = modal.shaft_root(mu_s)
    phi_s = math.sin(beta_s)
    bb, phi = _eq26_mode(K)
    i1 = quad(lambda x: (r + x) * phi(x), 0, 1, epsabs=1e-14, epsrel=1e-13, limit=200)[0]
    i2 = quad(lambda x: phi(x) ** 2, 0, 1, epsabs=1e-14, epsrel=1e-13, limit=200)[0]
    alpha, gamma = i1 / i2, i1 / phi_s
    mu_bs = mu_b / mu_s
    msi = np.linalg.inv(np.array([[1.0, mu_b * gamma], [phi_s * alpha, 1.0]]))
    cs = 2 * zs * beta_s * math.sqrt(mu_bs / K)
    ks = beta_s ** 2 * mu_bs / K
    cb, kb = 2 * zb * bb ** 2, bb ** 4
    m00, m01, m10, m11 = msi.ravel()
    z, w = SERVO.zeta_c, SERVO.omega_ratio
    sq = math.sqrt(1.0 - z * z)
    ph = math.atan2(sq, z)
    amp = -theta_max * w * w / sq

    def rhs(t, y):
        qs, qb, vs, vb = y
        a = amp * math.exp(-z * w * t) * math.sin(w * sq * t - ph) if theta_max else 0.0
        f0 = -a / phi_s - cs * vs - ks * qs
        f1 = -alpha * a - cb * vb - kb * qb
        return [vs, vb, m00 * f0 + m01 * f1, m10 * f0 + m11 * f1]
    return rhs


def _cases(quick):
    step = [('step', k, mb, ms) for k, mb, ms in PAPER_CASES]
    free = [(f'free_{init}', k, 0.1, 0.1) for k, init in PAPER_FREE_CASES]
    if quick:
        return step[:2] + free[:1]
    return step + free


def zoh_states(K, mu_b, mu_s, kind, tau_end, dtau):
    """
    Integrate one case with the exact ZOH and return (q_s, q_b) at the samples [-].

    This is the package's offline path without the output matrix: model, stepper,
    run_constant (held input), then q_s = psi / phi_s(l_s) and q_b from the state.
    """
    model = ShaftBeamModel(paper_params(K, mu_b, mu_s), SERVO, 'position')
    x0, u = _initial(model, kind)
    x = ZohStepper(model, dtau).run_constant(x0, u, int(round(tau_end / dtau)))
    return x[:, 1] / model.phi_s, x[:, 2]


def _initial(model, kind):
    if kind == 'step':
        return np.zeros(model.n_states), THETA_MAX
    init = kind.split('_', 1)[1]
    return model.state_from(**{init: FREE_INIT}), 0.0


def api_states(K, mu_b, mu_s, kind, tau_end, dtau):
    """Run the public paper_step_response and return (q_s, q_b) from its outputs [-]."""
    p = paper_params(K, mu_b, mu_s)
    model = ShaftBeamModel(p, SERVO)
    x0, u = _initial(model, kind)
    _, _, y = paper_step_response(p, SERVO, theta_max=u, tau_end=tau_end, dtau=dtau, x0=x0)
    return y[:, 3], y[:, 4]


def ivp_states(K, mu_b, mu_s, kind, tau_end, dtau, method, **tol):
    """Integrate eq. (32) with solve_ivp; return (q_s, q_b) at the samples and nfev."""
    n = int(round(tau_end / dtau))
    t_eval = np.arange(n + 1) * dtau
    y0 = [0.0, 0.0, 0.0, 0.0]
    theta = THETA_MAX
    if kind != 'step':
        theta = 0.0
        y0[0 if kind == 'free_q_s' else 1] = FREE_INIT
    rhs = eq32_rhs(K, mu_b, mu_s, theta)
    sol = solve_ivp(rhs, (0.0, t_eval[-1]), y0, method=method, t_eval=t_eval, **tol)
    if not sol.success:
        raise RuntimeError(f'{method} failed: {sol.message}')
    return sol.y[0], sol.y[1], int(sol.nfev)


def batch_states(cases, tau_end, dtau):
    """
    All cases in one sweep.step_series call: {case index: (q_s, q_b)} [-].

    Step cases hold theta_max = pi/2 from rest, free vibrations theta_max = 0 from x0.
    """
    k, mb, ms = (np.array([c[j] for c in cases]) for j in (1, 2, 3))
    phi_s = np.sin([_shaft_root(m) for m in ms])
    x0 = np.zeros((len(cases), 6))
    theta = np.zeros(len(cases))
    for n, c in enumerate(cases):
        if c[0] == 'step':
            theta[n] = THETA_MAX
        elif c[0] == 'free_q_s':
            x0[n, 1] = phi_s[n] * FREE_INIT
        else:
            x0[n, 2] = FREE_INIT
    y = step_series(k, mb, ms, tau_end, dtau, theta, x0=x0, outputs=('q_s', 'q_b'))
    return {n: (y[n, 0], y[n, 1]) for n in range(len(cases))}


def _timed(fn, repeat):
    times, res = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), res


def run(quick=False, tau_end=None, dtau=0.01, repeat=None):
    """Run :func:`run_cases` with OpenBLAS on one thread (every method alike)."""
    with single_threaded_blas():
        return run_cases(quick, tau_end, dtau, repeat)


def run_cases(quick=False, tau_end=None, dtau=0.01, repeat=None):
    """
    Run the offline benchmark.

    Every method runs with the same single-threaded BLAS: on this 2-core shared machine a
    multi-threaded OpenBLAS makes 7x7 products up to 20x slower through spin-waits.

    Parameters
    ----------
    quick : bool
        Three cases over tau 0..60, one repetition (smoke run).
    tau_end, dtau : float, optional
        Horizon and sample step [-] (default 600 and 0.01).
    repeat : int, optional
        Timing repetitions (median reported); default 5 (ZOH) and 3 (RK45), 1 if quick.

    Returns
    -------
    dict
        Per-case rows and totals.

    """
    tau_end = tau_end or (60.0 if quick else 600.0)
    rep_fast = repeat or (1 if quick else 5)
    rep_rk = repeat or (1 if quick else 3)
    rows = []
    cases = _cases(quick)
    t0 = time.perf_counter()
    batch_states(cases, tau_end, dtau)          # first call: fills the mode cache
    t_batch_cold = time.perf_counter() - t0
    t_batch, batch = _timed(lambda: batch_states(cases, tau_end, dtau), rep_fast)
    for n, (kind, K, mb, ms) in enumerate(cases):
        args = (K, mb, ms, kind, tau_end, dtau)
        t0 = time.perf_counter()
        ref = ivp_states(*args, 'DOP853', rtol=1e-12, atol=1e-14)
        t_ref = time.perf_counter() - t0
        t_zoh, z = _timed(lambda: zoh_states(*args), rep_fast)
        t_api, a = _timed(lambda: api_states(*args), rep_fast)
        t_rk, rk = _timed(lambda: ivp_states(*args, 'RK45'), rep_rk)
        scale = max(np.max(np.abs(ref[0])), np.max(np.abs(ref[1])))

        def err(s):
            return float(max(np.max(np.abs(s[0] - ref[0])), np.max(np.abs(s[1] - ref[1]))))
        rows.append({
            'case': kind, 'K': K, 'mu_b': mb, 'mu_s': ms, 'peak_abs': float(scale),
            't_zoh_s': t_zoh, 't_api_s': t_api, 't_rk45_s': t_rk, 't_dop853_s': t_ref,
            'rk45_nfev': rk[2], 'dop853_nfev': ref[2],
            'err_zoh': err(z), 'err_api': err(a), 'err_rk45': err(rk),
            'err_batch': err(batch[n]), 't_batch_per_case_s': t_batch / len(cases),
            'speedup_zoh': t_rk / t_zoh, 'speedup_api': t_rk / t_api,
        })
        r = rows[-1]
        r['err_ratio_zoh'] = r['err_rk45'] / max(r['err_zoh'], 1e-300)
        r['err_ratio_api'] = r['err_rk45'] / max(r['err_api'], 1e-300)
    tot = {k: float(sum(r[k] for r in rows))
           for k in ('t_zoh_s', 't_api_s', 't_rk45_s', 't_dop853_s')}
    tot['t_batch_s'] = t_batch
    tot['t_batch_cold_s'] = t_batch_cold
    res = {
        'tau_end': tau_end, 'dtau': dtau, 'n_samples': int(round(tau_end / dtau)) + 1,
        'repeat_zoh': rep_fast, 'repeat_rk45': rep_rk, 'cases': rows, 'totals': tot,
        'speedup_total_zoh': tot['t_rk45_s'] / tot['t_zoh_s'],
        'speedup_total_api': tot['t_rk45_s'] / tot['t_api_s'],
        'speedup_total_batch': tot['t_rk45_s'] / t_batch,
        'speedup_total_batch_cold': tot['t_rk45_s'] / t_batch_cold,
        'speedup_min_zoh': min(r['speedup_zoh'] for r in rows),
        'err_max_batch': max(r['err_batch'] for r in rows),
        'err_ratio_min_batch': min(r['err_rk45'] for r in rows) / max(
            max(r['err_batch'] for r in rows), 1e-300),
        'err_max_zoh': max(r['err_zoh'] for r in rows),
        'err_max_api': max(r['err_api'] for r in rows),
        'err_max_rk45': max(r['err_rk45'] for r in rows),
        'err_ratio_min_zoh': min(r['err_ratio_zoh'] for r in rows),
        'err_ratio_min_api': min(r['err_ratio_api'] for r in rows),
        'speedup_zoh': summary([r['speedup_zoh'] for r in rows], quantiles=(50,)),
    }
    res['target'] = {'speedup': 100.0, 'err_ratio': 1000.0,
                     'met_batch': res['speedup_total_batch'] >= 100.0
                     and min(r['err_rk45'] / max(r['err_batch'], 1e-300) for r in rows)
                     >= 1000.0,
                     'met_zoh': res['speedup_min_zoh'] >= 100.0
                     and res['err_ratio_min_zoh'] >= 1000.0,
                     'met_api': min(r['speedup_api'] for r in rows) >= 100.0
                     and res['err_ratio_min_api'] >= 1000.0}
    return res


def main(argv=None):
    """Parse the arguments, run and print the result as one JSON line."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='three short cases')
    ap.add_argument('--tau-end', type=float, default=None)
    ap.add_argument('--repeat', type=int, default=None)
    a = ap.parse_args(argv)
    emit(run(a.quick, a.tau_end, repeat=a.repeat))


if __name__ == '__main__':
    main()
