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
plot_bag: bag(s) -> PNG in the paper's layout, and CSV of the same series (no ROS).

Panels, against time t [s] (or tau = Omega t with ``--tau``): q_s (shaft), q_b = tip / l_b
(beam), theta_d (disk) as in the paper's Figs. 3-13, then the motor command and the beam
root shear F_y.  Two or more bags are drawn in one figure (e.g. shear feedback on vs off).

Usage::

    ros2 run shaftbeam_ros plot_bag bags/on bags/off --labels on off -o cmp.png --csv on.csv
"""

import argparse
import os
import sys

import matplotlib
matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from ..bags import bag_data  # noqa: E402

PANELS = (
    ('q_s', 'shaft q_s [-]'),
    ('q_b', 'beam q_b = tip / l_b [-]'),
    ('theta_d', 'disk theta_d [rad]'),
    ('command', 'command'),
    ('shear', 'root shear F_y [N]'),
)


def plot(datas, labels, out, use_tau=False, title=None, t_max=None, dpi=90):
    """
    Draw the panels of one or more loaded bags into a PNG.

    Parameters
    ----------
    datas : list of BagData
        Loaded bags.
    labels : list of str
        Legend entries.
    out : str
        PNG path.
    use_tau : bool
        Plot against tau = Omega t (needs omega_ref in the bag's scenario).
    title : str, optional
        Figure title.
    t_max : float, optional
        Upper limit of the time axis (same unit as the axis).
    dpi : int
        Resolution.

    Returns
    -------
    str
        The path written.

    """
    fig, axes = plt.subplots(len(PANELS), 1, figsize=(7.5, 8.5), sharex=True)
    for data, label in zip(datas, labels):
        s = data.series()
        t0 = s['t'][0] if s['t'].size else 0.0
        scale = 1.0
        if use_tau:
            scale = float(data.derived('omega_ref') or 1.0)
        for ax, (key, ylabel) in zip(axes, PANELS):
            if key == 'command':
                if s['command'].size:
                    ax.step((s['command_t'] - t0) * scale, s['command'], where='post',
                            label=label, lw=1.0)
                unit = 'N m' if data.command_mode == 'torque' else 'rad'
                what = 'torque' if data.command_mode == 'torque' else 'theta_ref'
                ax.set_ylabel(f'{what} [{unit}]')
                continue
            if key in s:
                ax.plot((s['t'] - t0) * scale, s[key], label=label, lw=1.0)
            ax.set_ylabel(ylabel)
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if t_max is not None:
            ax.set_xlim(0.0, t_max)
    axes[-1].set_xlabel('tau = Omega t [-]' if use_tau else 't [s]')
    if len(datas) > 1 or labels[0]:
        axes[0].legend(loc='upper right', fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def main(args=None):
    """Run the plot_bag command line; return the exit code."""
    ap = argparse.ArgumentParser(prog='plot_bag', description=__doc__.split('\n\n')[0])
    ap.add_argument('bags', nargs='+', help='bag directories (two or more are overlaid)')
    ap.add_argument('-o', '--out', help='PNG file (default: <first bag>.png)')
    ap.add_argument('--csv', help='CSV file of the first bag (or a folder for all bags)')
    ap.add_argument('--labels', nargs='+', help='legend entries, one per bag')
    ap.add_argument('--tau', action='store_true', help='time axis tau = Omega t')
    ap.add_argument('--t-max', type=float, help='end of the time axis')
    ap.add_argument('--title', help='figure title')
    ap.add_argument('--dpi', type=int, default=90)
    ns = ap.parse_args(args)
    labels = ns.labels or [os.path.basename(os.path.normpath(b)) for b in ns.bags]
    if len(labels) != len(ns.bags):
        print('plot_bag: error: give one label per bag', file=sys.stderr)
        return 2
    try:
        datas = [bag_data.load(b) for b in ns.bags]
    except (OSError, ValueError, KeyError) as exc:
        print(f'plot_bag: error: cannot read bag: {exc}', file=sys.stderr)
        return 2
    for b, d in zip(ns.bags, datas):
        if not d.t.size:
            print(f'plot_bag: error: no joint_states in {b}', file=sys.stderr)
            return 2
    out = ns.out or os.path.normpath(ns.bags[0]) + '.png'
    plot(datas, labels, out, ns.tau, ns.title, ns.t_max, ns.dpi)
    print(f'wrote {out}')
    if ns.csv:
        if os.path.isdir(ns.csv):
            for b, d in zip(ns.bags, datas):
                name = os.path.basename(os.path.normpath(b))
                path = os.path.join(ns.csv, f'{name}.csv')
                bag_data.to_csv(d, path)
                print(f'wrote {path}')
        else:
            bag_data.to_csv(datas[0], ns.csv)
            print(f'wrote {ns.csv}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
