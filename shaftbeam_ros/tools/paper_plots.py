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
Figures 2-13 of the paper in its layout, drawn with matplotlib's Agg canvas (no display).

Uses ``matplotlib.figure.Figure`` with ``FigureCanvasAgg`` directly (no pyplot state), so
it works headless and in threads.  All axes are nondimensional: Omega t [-], q_s [-],
q_b / l_b [-], angles [rad].  No ROS imports.
"""

import os

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from .paper_claims import FREE_FIGURES, FREE_INITIAL, FREE_K, Settings, STEP_FIGURES
from ..physics.paper_model import eq37, eq38_printed
from ..physics.params import ServoParams

DPI = 100
SIZE = (6.4, 6.4)
_LABELS = {'q_s': r'$q_s$ [-]', 'q_b': r'$q_b/l_b$ [-]', 'theta_d': r'$\theta_d$ [rad]',
           'theta_m': r'$\theta_m$ [rad]'}
_FORCING_TEXT = {'consistent': r'forcing: $\ddot\theta_m$ = d$^2$(37)/d$\tau^2$',
                 'paper-eq38': r'forcing: $\ddot\theta_m$ = eq. (38) as printed'}


def _new(nrows, sharey=False):
    fig = Figure(figsize=SIZE, dpi=DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, 1, sharex=True, sharey=sharey, squeeze=False)[:, 0]
    return fig, axes


def _finish(fig, axes, title, path):
    for ax in axes:
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.margins(x=0)
    axes[-1].set_xlabel(r'$\Omega t$ [-]')
    fig.suptitle(title, fontsize=10)
    fig.align_ylabels(axes)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI, pil_kwargs={'optimize': True})


def fig2(series, forcing, settings, path):
    """
    Draw Fig. 2: servo rotation theta_m [rad] vs Omega t, and the theta_m'' that drives eq. 32.

    Parameters
    ----------
    series : dict
        Any step case from :func:`paper_claims.run_case` (theta_m does not depend on it).
    forcing : str
        'consistent' or 'paper-eq38'.
    settings : paper_claims.Settings
        Servo values.
    path : str
        Output PNG file.

    """
    tau = series['tau']
    servo = ServoParams(omega_ratio=settings.omega_c, zeta_c=settings.zeta_c)
    _, _, acc37 = eq37(tau, settings.theta_max, servo)
    acc38 = eq38_printed(tau, settings.theta_max, servo)
    used, other = (acc37, acc38) if forcing == 'consistent' else (acc38, acc37)
    other_name = 'eq. (38) as printed' if forcing == 'consistent' else r'd$^2$(37)/d$\tau^2$'
    fig, (a1, a2) = _new(2)
    a1.plot(tau, series['theta_m'], 'k', linewidth=1.0)
    a1.set_ylabel(_LABELS['theta_m'])
    used_name = r'd$^2$(37)/d$\tau^2$' if forcing == 'consistent' else 'eq. (38) as printed'
    a2.plot(tau, used, 'k', linewidth=1.0, label=f'used: {used_name}')
    a2.plot(tau, other, color='0.55', linestyle='--', linewidth=0.9,
            label=f'not used: {other_name}')
    a2.set_ylabel(r'd$^2\theta_m$/d$\tau^2$ [rad]')
    a2.legend(fontsize=8, loc='upper right')
    _finish(fig, (a1, a2), 'Fig. 2. Servomotor input rotation, eq. (37)\n'
            + _FORCING_TEXT[forcing], path)


def step_figure(number, series, forcing, path):
    """
    Draw one of Figs. 3-11: q_s, q_b / l_b and theta_d [rad] stacked against Omega t.

    Parameters
    ----------
    number : int
        Figure number, 3 to 11.
    series : dict
        Output of :func:`paper_claims.run_case`.
    forcing : str
        'consistent' or 'paper-eq38'.
    path : str
        Output PNG file.

    """
    k, mb, ms = STEP_FIGURES[number]
    fig, axes = _new(3)
    for ax, name in zip(axes, ('q_s', 'q_b', 'theta_d')):
        ax.plot(series['tau'], series[name], 'k', linewidth=0.7)
        ax.set_ylabel(_LABELS[name])
    title = (f'Fig. {number}. Shaft, beam and disk response for K = {k:g}, '
             rf'$\mu_b$ = {mb:g}, $\mu_s$ = {ms:g}' + '\n' + _FORCING_TEXT[forcing])
    _finish(fig, axes, title, path)


def free_figure(number, by_k, forcing, path):
    """
    Draw Fig. 12 (shaft q_s after q_b(0) = 0.1) or 13 (beam q_b after q_s(0) = 0.1).

    Parameters
    ----------
    number : int
        12 or 13.
    by_k : dict
        K -> output of :func:`paper_claims.run_case` (free vibration).
    forcing : str
        Label only: with no input both forcings give the same free vibration.
    path : str
        Output PNG file.

    """
    init, shown = FREE_FIGURES[number]
    fig, axes = _new(len(FREE_K), sharey=True)
    for ax, k in zip(axes, FREE_K):
        ax.plot(by_k[k]['tau'], by_k[k][shown], 'k', linewidth=0.7)
        ax.set_ylabel(_LABELS[shown])
        ax.set_title(f'K = {k:g}', fontsize=9, loc='left')
    init_label = {'q_b': r'$q_b(0)/l_b$', 'q_s': r'$q_s(0)$'}[init]
    who = {'q_s': 'shaft', 'q_b': 'beam'}[shown]
    title = (f'Fig. {number}. Free vibration, {init_label} = {FREE_INITIAL:g}, no input: '
             f'{who} response\n' + rf'$\mu_b$ = $\mu_s$ = 0.1 ({forcing}; '
             'identical for both forcings)')
    _finish(fig, axes, title, path)


def write_figures(runs_by_forcing, out_dir, settings=Settings()):
    """
    Write figNN_<forcing>.png for Figs. 2-13 and every forcing given.

    Parameters
    ----------
    runs_by_forcing : dict
        forcing -> output of :func:`paper_claims.run_all`.
    out_dir : str
        Directory (created if missing).
    settings : paper_claims.Settings
        Values used for the runs.

    Returns
    -------
    list of str
        The files written.

    """
    os.makedirs(out_dir, exist_ok=True)
    written = []
    for forcing, runs in runs_by_forcing.items():
        def name(n):
            return os.path.join(out_dir, f'fig{n:02d}_{forcing}.png')
        fig2(runs['step'][3], forcing, settings, name(2))
        written.append(name(2))
        for n, series in runs['step'].items():
            step_figure(n, series, forcing, name(n))
            written.append(name(n))
        for n, by_k in runs['free'].items():
            free_figure(n, by_k, forcing, name(n))
            written.append(name(n))
    return written
