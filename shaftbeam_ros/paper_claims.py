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
The paper's simulations (Figs. 2-13) and the quantitative statements of its section 3.

Everything is nondimensional (tau = Omega t, q_b = tip deflection / l_b, angles in rad).
:func:`run_case` simulates one case; :func:`run_all` the paper's set for one forcing;
:func:`evaluate` measures each case and checks each section-3 statement against the
numbers.  No ROS imports.
"""

from dataclasses import asdict, dataclass
import math

import numpy as np
from scipy import fft as sp_fft

from . import integrate, modal
from .model import OUTPUT_NAMES, ShaftBeamModel
from .params import NondimParams, PAPER_CASES, PAPER_FREE_CASES, ServoParams

FORCINGS = ('consistent', 'paper-eq38')
COLUMNS = ('tau', 'theta_m', 'q_s', 'q_b', 'theta_d')
STEP_FIGURES = {3 + i: case for i, case in enumerate(PAPER_CASES)}
"""Figure number -> (K, mu_b, mu_s) of the step responses (Figs. 3-11)."""
FREE_FIGURES = {12: ('q_b', 'q_s'), 13: ('q_s', 'q_b')}
"""Figure number -> (coordinate given 0.1 at tau = 0, coordinate plotted) (Figs. 12-13)."""
FREE_K = tuple(k for k, init in PAPER_FREE_CASES if init == 'q_b')
FREE_INITIAL = 0.1
N_CASES = len(STEP_FIGURES) + len(FREE_FIGURES) * len(FREE_K)
"""Cases :func:`run_all` simulates per forcing."""
SETTLING_FRACTION = 0.05
TREND_TOLERANCE = 0.05
RATIO_TOLERANCE = 0.15
DISK_EFFECT_LIMIT = 0.1
SAME_AMPLITUDE_LIMIT = 1.5
LOW_AMPLITUDE_LIMIT = 0.1

MEASURES = {
    'peak': 'max |x(tau)| over the whole horizon 0 <= tau <= tau_end (samples every dtau)',
    'frequency': ('angular frequency [rad per unit tau] of the dominant peak of |FFT| of the '
                  'residual x - mean(x) (Hann window, 8x zero padding), searched above '
                  'w_min = 2 omega_c / Omega so that the slow servo-driven (quasi-static) '
                  'part of the response is excluded'),
    'settling': (f'last tau at which |x(tau)| >= {SETTLING_FRACTION:g} * peak (the envelope '
                 f'falls below {SETTLING_FRACTION:g} of its peak after it); null if |x| '
                 'reaches it less than one dominant period 2 pi / frequency before tau_end '
                 '(not settled within the horizon)'),
    'disk_effect': 'max |theta_d - theta_m| / theta_max (elastic share of the disk rotation)',
    'trend': (f'"increased" means ratio > 1 + {TREND_TOLERANCE:g}, "decreased" ratio < '
              f'1 - {TREND_TOLERANCE:g}, "does not change" |ratio - 1| <= '
              f'{TREND_TOLERANCE:g}'),
    'secondary': ('|FFT| peak above 1.5 times the dominant frequency over the dominant '
                  '|FFT| peak (relative size of a coexisting higher-frequency component)'),
}


@dataclass(frozen=True)
class Settings:
    """
    The fixed values of the paper's section 3 (all nondimensional).

    Attributes
    ----------
    r_ratio : float
        Disk radius over beam length r / l_b [-].
    zeta_s, zeta_b : float
        Shaft and beam damping ratios [-].
    theta_max : float
        Servo step amplitude [rad].
    zeta_c : float
        Servo damping ratio [-].
    omega_c : float
        Servo frequency over the time scale, omega_c / Omega [-].
    tau_end, dtau : float
        Horizon and sample step in tau = Omega t [-].

    """

    r_ratio: float = 0.2
    zeta_s: float = 0.02
    zeta_b: float = 0.02
    theta_max: float = math.pi / 2
    zeta_c: float = 0.7
    omega_c: float = 0.06
    tau_end: float = 600.0
    dtau: float = 0.01


def _check_time(tau_end, dtau):
    """Validate horizon and step before the core divides by dtau (it checks the rest)."""
    for name, v in (('dtau', dtau), ('tau_end', tau_end)):
        if not math.isfinite(v) or v <= 0.0:
            raise ValueError(f'{name} (--{name.replace("_", "-")}) must be a finite number '
                             f'> 0 [-], got {v!r}')
    if tau_end / dtau > 2e7:
        raise ValueError(f'tau_end / dtau = {tau_end / dtau:.3g} samples is too many '
                         '(at most 2e7)')


def run_case(K, mu_b, mu_s, forcing='consistent', settings=Settings(), free=None):
    """
    Simulate one case of the paper: a servo step, or a free vibration.

    Parameters
    ----------
    K, mu_b, mu_s : float
        Rigidity factor and inertia ratios [-].
    forcing : {'consistent', 'paper-eq38'}
        theta_m'' that drives eq. (32): the servo's own (second derivative of eq. 37) or
        eq. (38) as printed.
    settings : Settings
        The other values (paper defaults).
    free : tuple, optional
        (coordinate, value): free vibration with no input (theta_max = 0) from
        q_b(0) = value or q_s(0) = value [-].

    Returns
    -------
    dict
        numpy arrays for COLUMNS: tau [-], theta_m [rad], q_s [-], q_b [-], theta_d [rad].

    """
    s = settings
    _check_time(s.tau_end, s.dtau)
    if not math.isfinite(s.theta_max):
        raise ValueError(f'theta_max must be finite [rad], got {s.theta_max!r}')
    p = NondimParams(K=K, mu_b=mu_b, mu_s=mu_s, r_ratio=s.r_ratio, zeta_s=s.zeta_s,
                     zeta_b=s.zeta_b)
    servo = ServoParams(omega_ratio=s.omega_c, zeta_c=s.zeta_c)
    if forcing == 'paper-eq38' and not s.zeta_c < 1.0:
        raise ValueError(f'zeta_c must be < 1 [-] for eqs. (37)-(38), got {s.zeta_c!r}')
    theta_max, x0 = s.theta_max, None
    if free is not None:
        coord, value = free
        theta_max = 0.0
        x0 = ShaftBeamModel(p, servo).state_from(**{coord: value})
    tau, _, y = integrate.paper_step_response(p, servo, theta_max=theta_max,
                                              tau_end=s.tau_end, dtau=s.dtau,
                                              forcing=forcing, x0=x0)
    out = {'tau': tau}
    for name in COLUMNS[1:]:
        out[name] = y[:, OUTPUT_NAMES.index(name)].copy()
    return out


def run_all(forcing, settings=Settings(), on_case=None):
    """
    Simulate every case of Figs. 2-13 for one forcing.

    Parameters
    ----------
    forcing : {'consistent', 'paper-eq38'}
        Forcing of eq. (32).
    settings : Settings
        Paper values.
    on_case : callable, optional
        Called with no argument after each of the :data:`N_CASES` cases (progress).

    Returns
    -------
    dict
        'step': {fig: series} for Figs. 3-11 (Fig. 2 is theta_m of any of them);
        'free': {fig: {K: series}} for Figs. 12-13.

    """
    def case(*args):
        series = run_case(*args)
        if on_case is not None:
            on_case()
        return series
    step = {fig: case(*c, forcing, settings) for fig, c in STEP_FIGURES.items()}
    free = {fig: {k: case(k, 0.1, 0.1, forcing, settings, (init, FREE_INITIAL))
                  for k in FREE_K} for fig, (init, _) in FREE_FIGURES.items()}
    return {'step': step, 'free': free}


# ------------------------------------------------------------------------ measures
def peak(x):
    """Return max |x| [same unit as x]."""
    return float(np.max(np.abs(x)))


def spectrum(tau, x):
    """
    One-sided |FFT| of the residual x - mean(x) (Hann window, >= 8x zero padding).

    Parameters
    ----------
    tau : numpy.ndarray
        Uniform sample times [-].
    x : numpy.ndarray
        Signal.

    Returns
    -------
    tuple of numpy.ndarray
        (w, |X|): angular frequencies [rad per unit tau] and magnitudes.

    """
    x = np.asarray(x, float) - np.mean(x)
    nfft = sp_fft.next_fast_len(8 * x.size, real=True)
    mag = np.abs(sp_fft.rfft(x * np.hanning(x.size), nfft))
    return 2.0 * np.pi * sp_fft.rfftfreq(nfft, tau[1] - tau[0]), mag


def dominant_frequency(tau, x, w_min, spec=None):
    """
    Angular frequency of the dominant |FFT| peak above w_min.

    Parameters
    ----------
    tau : numpy.ndarray
        Uniform sample times [-].
    x : numpy.ndarray
        Signal.
    w_min : float
        Lowest frequency searched [rad per unit tau].
    spec : tuple, optional
        Precomputed :func:`spectrum` of x.

    Returns
    -------
    float
        The frequency [rad per unit tau].

    """
    w, mag = spec if spec is not None else spectrum(tau, x)
    sel = np.nonzero(w > w_min)[0]
    return float(w[sel[np.argmax(mag[sel])]])


def secondary_ratio(tau, x, w_min, spec=None):
    """
    Largest |FFT| above 1.5 times the dominant frequency over the dominant |FFT| [-].

    Parameters
    ----------
    tau : numpy.ndarray
        Uniform sample times [-].
    x : numpy.ndarray
        Signal.
    w_min : float
        Lowest frequency searched for the dominant peak [rad per unit tau].
    spec : tuple, optional
        Precomputed :func:`spectrum` of x.

    Returns
    -------
    float
        The ratio [-].

    """
    w, mag = spec if spec is not None else spectrum(tau, x)
    sel = np.nonzero(w > w_min)[0]
    i = sel[np.argmax(mag[sel])]
    return float(np.max(mag[w > 1.5 * w[i]]) / mag[i])


def settling_time(tau, x, fraction=SETTLING_FRACTION, period=0.0):
    """
    Last time at which |x| reaches fraction * max|x|; None when not settled by the end.

    An oscillation only shows its envelope at its peaks, so x counts as not settled when
    |x| last reaches the threshold less than one period before the end of the horizon.

    Parameters
    ----------
    tau : numpy.ndarray
        Sample times [-].
    x : numpy.ndarray
        Signal.
    fraction : float
        Threshold as a fraction of the peak [-].
    period : float
        Oscillation period [same unit as tau] (e.g. of the dominant frequency).

    Returns
    -------
    float or None
        Settling time [same unit as tau].

    """
    ax = np.abs(x)
    last = np.nonzero(ax >= fraction * ax.max())[0][-1]
    if last == ax.size - 1 or tau[-1] - tau[last] < period:
        return None
    return float(tau[last])


def measure(series, settings=Settings()):
    """
    Measure one simulated case.

    Parameters
    ----------
    series : dict
        Output of :func:`run_case`.
    settings : Settings
        Gives w_min = 2 omega_c and theta_max.

    Returns
    -------
    dict
        peak_q_s, peak_q_b, freq_q_s, freq_q_b [rad per unit tau], settle_q_s, settle_q_b,
        secondary_q_b [-] and disk_effect [-] (null for a free vibration).

    """
    tau, w_min = series['tau'], 2.0 * settings.omega_c
    out = {}
    for c in ('q_s', 'q_b'):
        spec = spectrum(tau, series[c])
        out['peak_' + c] = peak(series[c])
        out['freq_' + c] = dominant_frequency(tau, series[c], w_min, spec)
        out['settle_' + c] = settling_time(tau, series[c],
                                           period=2.0 * np.pi / out['freq_' + c])
        if c == 'q_b':
            out['secondary_q_b'] = secondary_ratio(tau, series[c], w_min, spec)
    dth = peak(series['theta_d'] - series['theta_m'])
    out['disk_effect'] = dth / settings.theta_max if peak(series['theta_m']) > 0 else None
    return out


# -------------------------------------------------------------------------- claims
def _trend(ratio, word):
    tol = TREND_TOLERANCE
    return {'increased': ratio > 1 + tol, 'decreased': ratio < 1 - tol,
            'unchanged': abs(ratio - 1) <= tol}[word]


def _settle(v):
    return math.inf if v is None else v


def _pair(m, a, b, quantity, word):
    """Compare one measure of Fig. b against Fig. a; return (values, ok)."""
    va, vb = m[a][quantity], m[b][quantity]
    out = {f'fig{a:02d}': va, f'fig{b:02d}': vb, 'expected': word}
    if quantity.startswith('settle') and (va is None or vb is None):
        out['ratio'] = None       # not settled within the horizon counts as infinite
        ok = {'increased': va is not None, 'decreased': vb is not None,
              'unchanged': va is None and vb is None}[word]
        out['ok'] = ok
        return out, ok
    out['ratio'] = vb / va
    out['ok'] = _trend(vb / va, word)
    return out, out['ok']


def _check_trends(m, a, b, wanted):
    """Check [(quantity, word), ...] between Figs. a and b; return (values, ok)."""
    values, ok = {}, True
    for q, word in wanted:
        values[q], good = _pair(m, a, b, q, word)
        ok = ok and good
    return values, ok


def _claim_specs():
    """Each section-3 statement: id, figures, quote, criterion and its check."""
    beta = float(modal.beam_roots(0.1)[0])

    def c_beta(m, f):
        return {'beta_b_l_b_1': beta, 'paper': 1.7227}, round(beta, 4) == 1.7227

    def c_trend(a, b, wanted):
        return lambda m, f: _check_trends(m, a, b, wanted)

    def c_disk(m, f):
        v = {f'fig{i:02d}': m[i]['disk_effect'] for i in (3, 4, 5)}
        return v, all(x < DISK_EFFECT_LIMIT for x in v.values())

    def c_ratio(m, f):
        base = m[3]['peak_q_s']
        r1, r2 = m[6]['peak_q_s'] / base, m[9]['peak_q_s'] / base
        v = {'peak_q_s': {'fig03': base, 'fig06': m[6]['peak_q_s'], 'fig09': m[9]['peak_q_s']},
             'ratio_K1': r1, 'ratio_K5': r2, 'paper': {'ratio_K1': 10, 'ratio_K5': 40}}
        ok = abs(r1 / 10 - 1) <= RATIO_TOLERANCE and abs(r2 / 40 - 1) <= RATIO_TOLERANCE
        return v, ok

    def c_free_fd(fig, coord):
        def check(m, f):
            fr = [f[fig][k]['freq_' + coord] for k in FREE_K]
            st = [f[fig][k]['settle_' + coord] for k in FREE_K]
            v = {'K': list(FREE_K), 'freq_' + coord: fr, 'settle_' + coord: st}
            ok = fr[0] > fr[1] > fr[2] and _settle(st[0]) < _settle(st[1]) < _settle(st[2])
            return v, ok
        return check

    def c_free_same(m, f):
        pk = [f[12][k]['peak_q_s'] for k in FREE_K]
        v = {'K': list(FREE_K), 'peak_q_s': pk, 'max_over_min': max(pk) / min(pk)}
        return v, max(pk) / min(pk) <= SAME_AMPLITUDE_LIMIT

    def c_free_small(m, f):
        pk = [f[13][k]['peak_q_b'] for k in FREE_K]
        return {'K': list(FREE_K), 'peak_q_b': pk}, pk[0] > pk[1] > pk[2]

    def c_free_coexist(m, f):
        r = f[13][FREE_K[-1]]['secondary_q_b']
        return {'K': FREE_K[-1], 'secondary_q_b': r}, 0.0 < r < LOW_AMPLITUDE_LIMIT

    fd_crit = ('dominant frequency of {c} decreases and settling time of {c} increases '
               'strictly as K increases (0.1, 1, 5)')
    return [
        ('beta_b_K0.1', [3, 4, 5], 'the rigidity factor K is assumed as 0.1, which will give '
         '(beta_b l_b)_1 = 1.7227', 'first root of eq. (28) at K = 0.1 rounds to 1.7227',
         c_beta),
        ('mu_b_trend_K0.1', [3, 4], 'if the beam inertia is increased relative to the shaft '
         'inertia, the system vibration frequency is increased and the shaft vibration '
         'amplitudes are decreased', 'freq_q_s increased and peak_q_s decreased (Fig. 4 / '
         'Fig. 3)', c_trend(3, 4, [('freq_q_s', 'increased'), ('peak_q_s', 'decreased')])),
        ('mu_s_trend_K0.1', [3, 5], 'if the shaft inertia is increased relative to the beam '
         'inertia, system vibration frequency does not change but again shaft vibration '
         'amplitudes are decreased', 'freq_q_s unchanged and peak_q_s decreased (Fig. 5 / '
         'Fig. 3)', c_trend(3, 5, [('freq_q_s', 'unchanged'), ('peak_q_s', 'decreased')])),
        ('disk_rotation_K0.1', [3, 4, 5], 'In all cases, disk rotation is not affected much by '
         'the elasticity of the system', f'disk_effect < {DISK_EFFECT_LIMIT:g} in Figs. 3-5',
         c_disk),
        ('mu_b_trend_K1', [6, 7], 'when the beam inertia is increased relative to the shaft '
         'inertia, system vibration frequency in increased, shaft vibration amplitudes are '
         'decreased and also the effect of system elasticity on the disk rotation is reduced',
         'freq_q_s increased, peak_q_s and disk_effect decreased (Fig. 7 / Fig. 6)',
         c_trend(6, 7, [('freq_q_s', 'increased'), ('peak_q_s', 'decreased'),
                        ('disk_effect', 'decreased')])),
        ('mu_s_trend_K1', [6, 8], 'relative increase of the shaft inertia with respect to the '
         'beam inertia reduces the shaft vibration amplitudes but the beam vibration '
         'amplitudes are proportionally increased. Settling time for the vibration is also '
         'longer', 'peak_q_s decreased, peak_q_b increased, settle_q_s and settle_q_b '
         'increased (Fig. 8 / Fig. 6)',
         c_trend(6, 8, [('peak_q_s', 'decreased'), ('peak_q_b', 'increased'),
                        ('settle_q_s', 'increased'), ('settle_q_b', 'increased')])),
        ('amplitude_ratio_K', [3, 6, 9], 'shaft vibration amplitudes are 10 times bigger for '
         'K = 1, and 40 times bigger for K = 5 than the vibration amplitudes of the case for '
         'K = 0.1', f'peak_q_s ratios Fig. 6 / Fig. 3 and Fig. 9 / Fig. 3 within '
         f'{RATIO_TOLERANCE:.0%} of 10 and 40', c_ratio),
        ('free_qb_freq_damping', [12], 'If the shaft is relatively rigid, high frequency but '
         'quickly damped shaft vibration is excited. If the shaft is relatively flexible, '
         'low-frequency sustained vibration is excited', fd_crit.format(c='q_s'),
         c_free_fd(12, 'q_s')),
        ('free_qb_same_amplitude', [12], 'for all cases the amplitudes are almost same',
         f'max/min of peak_q_s over the three K <= {SAME_AMPLITUDE_LIMIT:g}', c_free_same),
        ('free_qs_freq_damping', [13], 'If the shaft is relatively rigid, high frequency, '
         'quickly damped beam vibration is excited. If the shaft is relatively [flexible], '
         '[low] frequency sustained beam vibration is excited', fd_crit.format(c='q_b'),
         c_free_fd(13, 'q_b')),
        ('free_qs_coexisting', [13], '[flexible shaft:] high-frequency and very low amplitude '
         'vibration of the beam coexists', f'K = 5: 0 < secondary_q_b < '
         f'{LOW_AMPLITUDE_LIMIT:g}', c_free_coexist),
        ('free_qs_beam_smaller', [13], 'Beam vibration amplitudes get smaller while the shaft '
         'flexibility is increased', 'peak_q_b decreases strictly with K (0.1 > 1 > 5)',
         c_free_small),
    ]


def measure_all(runs, settings=Settings()):
    """
    Measure every case of :func:`run_all`.

    Parameters
    ----------
    runs : dict
        Output of :func:`run_all`.
    settings : Settings
        Paper values.

    Returns
    -------
    tuple of dict
        ({fig: measures} for Figs. 3-11, {fig: {K: measures}} for Figs. 12-13).

    """
    m = {fig: measure(s, settings) for fig, s in runs['step'].items()}
    f = {fig: {k: measure(s, settings) for k, s in by_k.items()}
         for fig, by_k in runs['free'].items()}
    return m, f


def evaluate(runs_by_forcing, settings=Settings()):
    """
    Check every section-3 statement for every forcing.

    Parameters
    ----------
    runs_by_forcing : dict
        forcing -> output of :func:`run_all`.
    settings : Settings
        Paper values (recorded in the result).

    Returns
    -------
    dict
        JSON-ready: 'settings', 'measures' (definitions), 'cases' (measures per forcing and
        figure) and 'claims' (id, figures, statement, criterion, per-forcing values and
        verdict 'reproduced' / 'not reproduced').

    """
    meas = {fc: measure_all(runs, settings) for fc, runs in runs_by_forcing.items()}
    cases = {}
    for fc, (m, f) in meas.items():
        cases[fc] = {f'fig{fig:02d}': dict(zip(('K', 'mu_b', 'mu_s'), STEP_FIGURES[fig]),
                                           **m[fig]) for fig in m}
        for fig, by_k in f.items():
            init = FREE_FIGURES[fig][0]
            cases[fc][f'fig{fig:02d}'] = [dict(K=k, mu_b=0.1, mu_s=0.1, initial={init: 0.1},
                                               **v) for k, v in by_k.items()]
    claims = []
    for cid, figs, quote, crit, check in _claim_specs():
        res = {}
        for fc, (m, f) in meas.items():
            values, ok = check(m, f)
            res[fc] = {'values': values,
                       'verdict': 'reproduced' if ok else 'not reproduced'}
        claims.append({'id': cid, 'figures': figs, 'statement': quote, 'criterion': crit,
                       'results': res})
    return {'settings': asdict(settings), 'free_initial_value': FREE_INITIAL,
            'measures': MEASURES, 'cases': cases, 'claims': claims}


def claims_markdown(result):
    """
    Render the result of :func:`evaluate` as a short Markdown summary.

    Parameters
    ----------
    result : dict
        Output of :func:`evaluate`.

    Returns
    -------
    str
        Markdown text.

    """
    forcings = list(next(iter(result['claims']))['results'])
    s = result['settings']
    lines = ['# Section 3 claims vs the model', '',
             f"Horizon tau = 0..{s['tau_end']:g}, dtau = {s['dtau']:g}; theta_max = "
             f"{s['theta_max']:.6g} rad, zeta_c = {s['zeta_c']:g}, omega_c/Omega = "
             f"{s['omega_c']:g}, r/l_b = {s['r_ratio']:g}, zeta_s = {s['zeta_s']:g}, "
             f"zeta_b = {s['zeta_b']:g}.", '',
             '| claim | figs | criterion | ' + ' | '.join(forcings) + ' |',
             '|---|---|---|' + '---|' * len(forcings)]
    for c in result['claims']:
        cells = [f"{c['results'][fc]['verdict']}: {_brief(c['results'][fc]['values'])}"
                 for fc in forcings]
        figs = ', '.join(str(x) for x in c['figures'])
        lines.append(f"| {c['id']} | {figs} | {c['criterion']} | " + ' | '.join(cells) + ' |')
    lines += ['', 'Measures:', '']
    lines += [f'- {k}: {v}' for k, v in result['measures'].items()]
    return '\n'.join(lines) + '\n'


def _fmt(v):
    if v is None:
        return 'not settled'
    if isinstance(v, bool):
        return 'ok' if v else 'FAILS'
    if isinstance(v, float):
        return f'{v:.5g}'
    if isinstance(v, (list, tuple)):
        return '[' + ', '.join(_fmt(x) for x in v) + ']'
    return str(v)


def _brief(values):
    parts = []
    for k, v in values.items():
        if k in ('paper', 'K'):
            continue
        if isinstance(v, dict):
            inner = ', '.join(_fmt(vv) if kk == 'ok' else f'{kk} {_fmt(vv)}'
                              for kk, vv in v.items() if kk != 'expected')
            parts.append(f'{k} ({inner})')
        else:
            parts.append(f'{k} {_fmt(v)}')
    return '; '.join(parts)
