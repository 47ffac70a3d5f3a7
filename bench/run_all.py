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
Run every benchmark and write results.json and results.md (one command).

``python bench/run_all.py [--quick] [--out bench/results] [--only offline,sweep,...]``

Benchmarks: ``offline`` (4), ``sweep`` (5), ``realtime`` (1), ``latency`` (2),
``lockstep`` (3), and ``profile`` (py-spy samples of sim_node at 1 kHz, full run only).
Each records its baseline in the same run; the machine (CPU model, cores, load average
before and after, versions) is recorded with the results.  --quick is a short smoke run
(seconds per piece), not a measurement.  DDS stays on loopback, domains 81-85.
"""

import argparse
import os
import sys
import time
import traceback

import bench_latency  # noqa: I100  (bench-local modules; common sets sys.path)
import bench_law_in_sim
import bench_lockstep
import bench_offline
import bench_realtime
import bench_sweep
from common import dump_json, fmt, machine_info, md_table, REPO
from shaftbeam_ros.progress import Progress

ALL = ('offline', 'sweep', 'realtime', 'latency', 'lockstep', 'law_in_sim', 'profile')
MAP_PNG = os.path.join(REPO, 'docs', 'figures', 'performance', 'sweep_map.png')


def run(quick=False, out=None, only=ALL):
    """
    Run the selected benchmarks and write the results.

    Parameters
    ----------
    quick : bool
        Smoke run (short, one repetition).
    out : str, optional
        Output directory (default bench/results).
    only : tuple of str
        Benchmarks to run (names in ALL).

    Returns
    -------
    dict
        Everything written to results.json.

    """
    out = out or os.path.join(REPO, 'bench', 'results')
    os.makedirs(out, exist_ok=True)
    logdir = os.path.join(out, 'logs')
    os.makedirs(logdir, exist_ok=True)
    res = {'quick': quick, 'started': time.strftime('%Y-%m-%d %H:%M:%S %z'),
           'machine_before': machine_info(), 'benchmarks': {}}
    plot = os.path.join(out, 'sweep_map.png') if quick else MAP_PNG
    jobs = {
        'offline': lambda: bench_offline.run(quick),
        'sweep': lambda: bench_sweep.run(quick, plot=plot),
        'realtime': lambda: bench_realtime.run(quick, logdir=logdir),
        'latency': lambda: bench_latency.run(quick, logdir=logdir),
        'lockstep': lambda: bench_lockstep.run(quick, logdir=logdir),
        'law_in_sim': lambda: bench_law_in_sim.run(quick),
        'profile': lambda: {**bench_realtime.profile_sim(1000, 10.0, logdir),
                            'publish_costs': bench_realtime.publish_costs(logdir=logdir)},
    }
    todo = [name for name in only if not (quick and name == 'profile')]
    # the [run_all] lines always (logs); the progress line only on a terminal
    with Progress(len(todo), 'run_all', unit='benchmarks') as bar:
        for name in todo:
            t0 = time.monotonic()
            bar.note(f'[run_all] {name} ...')
            try:
                r = jobs[name]()
            except Exception:  # noqa: BLE001 - record the failure, go on with the others
                r = {'error': traceback.format_exc()}
            r['wall_s'] = time.monotonic() - t0
            res['benchmarks'][name] = r
            bar.note(f'[run_all] {name} done in {r["wall_s"]:.1f} s')
            bar.advance()
    res['machine_after'] = machine_info()
    res['finished'] = time.strftime('%Y-%m-%d %H:%M:%S %z')
    dump_json(res, os.path.join(out, 'results.json'))
    with open(os.path.join(out, 'results.md'), 'w') as f:
        f.write(markdown(res))
    return res


# ---------------------------------------------------------------------- Markdown
def _get(d, *path):
    for p in path:
        if not isinstance(d, dict):
            return None
        d = d.get(p)
    return d


def _met(v):
    return 'n/a' if v is None else ('**yes**' if v else '**no**')


def summary_rows(b):
    """Rows (figure, measured, baseline in the same run, target, met) of the main table."""
    rows = []
    rt = b.get('realtime', {})
    for rate in ('1000', '2000'):
        r = _get(rt, 'rates', rate)
        if not r:
            continue
        m, q, t = r['median'], r['ratios'], r['targets']
        khz = f'{int(rate) // 1000} kHz'
        rows.append([f'1. lost physics steps, {khz}', fmt(m['sim']['lost_steps']),
                     f"naive {fmt(m['naive']['lost_steps'])}", '0',
                     _met(t['zero_lost_steps'])])
        rows.append([f'1. period jitter p50 / p99 / p99.9 [us], {khz}',
                     ' / '.join(fmt(m['sim'][k]) for k in (
                         'jitter_p50_us', 'jitter_p99_us', 'jitter_p99.9_us')),
                     'floor ' + ' / '.join(fmt(m['floor'][k]) for k in (
                         'jitter_p50_us', 'jitter_p99_us', 'jitter_p99.9_us'))
                     + '; naive ' + ' / '.join(fmt(m['naive'][k]) for k in (
                         'jitter_p50_us', 'jitter_p99_us', 'jitter_p99.9_us')), '', ''])
        rows.append([f'1. p99 jitter sim / floor, {khz}', fmt(q['sim_p99_over_floor']),
                     f"proto {fmt(q.get('proto_p99_over_floor'))}", '<= 1.5',
                     _met(t['p99_within_1.5x_floor'])])
        rows.append([f'1. lost steps naive vs sim, {khz} (the jitter ratio is retired: '
                     'the naive node skips periods instead of being late)',
                     f"naive {fmt(m['naive']['lost_steps'])}, sim {fmt(m['sim']['lost_steps'])}",
                     f"p99 jitter naive / sim {fmt(q['naive_p99_over_sim'])} (report)",
                     'naive > sim', _met(t['naive_loses_more'])])
        if m.get('sim_rt', {}).get('jitter_p99_us') is not None:
            tr = r['targets_rt']
            rows.append([f'1. with rt_priority (SCHED_FIFO), {khz}: lost steps; p99 sim / '
                         'floor; naive / sim',
                         f"{fmt(m['sim_rt']['lost_steps'])}; "
                         f"{fmt(q['sim_rt_p99_over_floor_rt'])}; "
                         f"{fmt(q['naive_p99_over_sim_rt'])}",
                         f"floor_rt p99 {fmt(m['floor_rt']['jitter_p99_us'])} us, sim_rt p99 "
                         f"{fmt(m['sim_rt']['jitter_p99_us'])} us",
                         '0; <= 1.5; naive loses more',
                         '; '.join(_met(tr[k]) for k in ('zero_lost_steps',
                                                         'p99_within_1.5x_floor',
                                                         'naive_loses_more'))])
        rows.append([f'1. CPU [% of a core], {khz}', fmt(m['sim']['cpu_pct']),
                     f"floor {fmt(m['floor']['cpu_pct'])}, naive {fmt(m['naive']['cpu_pct'])}"
                     f", proto {fmt(m['proto']['cpu_pct'])}",
                     '<= 20 (1 kHz)' if rate == '1000' else '(report)',
                     _met(t['cpu_le_20pct']) if rate == '1000' else ''])
    lat = b.get('latency', {})
    for label, rtt, r in (('2. command-to-state latency p50 / p99 [us], 1 kHz',
                           'DDS round trip', lat),
                          ('2. the same with a raw (CDR bytes) probe, p50 / p99 [us]',
                           'raw round trip', lat.get('raw', {}) if lat.get('median') else {})):
        if r.get('median'):
            m = r['median']
            rows.append([label, f"{fmt(m['p50']['latency'])} / {fmt(m['p99']['latency'])}",
                         f"{rtt} {fmt(m['p50']['rtt'])} / {fmt(m['p99']['rtt'])}",
                         f"p99 <= T + RTT p99 = {fmt(r.get('bound_p99_us'))}",
                         _met(r.get('target_met'))])
    ls = b.get('lockstep', {})
    if ls.get('median'):
        m = ls['median']
        w = m.get('best_wire', 'msg')
        rows.append([f'3. lockstep control periods per second ({w} controller)',
                     fmt(m['periods_per_s']),
                     f"bare round-trip loop ({w}) {fmt(m['round_trips_per_s'])}/s"
                     + ''.join(f"; {o} controller {fmt(m[o]['periods_per_s'])}, bare "
                               f"{fmt(m[o]['round_trips_per_s'])}/s"
                               for o in ls.get('wires', ()) if o != w and o in m),
                     '>= 0.9 x bare (same run)', _met(ls.get('target_met'))])
    off = b.get('offline', {})
    if off.get('totals'):
        tot = off['totals']
        rows.append(['4. offline 15 cases: wall time [s], batched exact ZOH',
                     fmt(tot['t_batch_s']), f"RK45 {fmt(tot['t_rk45_s'])}", '', ''])
        rows.append(['4. speed-up over RK45 (batched / per-case ZOH / public API)',
                     ' / '.join(fmt(off[k]) for k in ('speedup_total_batch',
                                                      'speedup_total_zoh',
                                                      'speedup_total_api')),
                     '', '>= 100', _met(_get(off, 'target', 'met_batch'))])
        rows.append(['4. max error vs DOP853 (ZOH / RK45)',
                     f"{fmt(off['err_max_batch'])} / {fmt(off['err_max_rk45'])}",
                     f"min ratio {fmt(off['err_ratio_min_batch'])}", 'ratio >= 1000',
                     _met(off['err_ratio_min_batch'] >= 1000)])
    sw = b.get('sweep', {})
    if sw.get('cases_per_s_1'):
        rows.append([f"5. sweep cases per second ({sw['cases']} cases, tau 0..{sw['tau_end']:g})",
                     f"{fmt(sw['cases_per_s_1'])} (1 proc), {fmt(sw['cases_per_s_2'])} (2)",
                     f"per-case API {fmt(sw['baseline_cases_per_s'])}/s", '(report)', ''])
        rows.append(['5. cost exponent in cases / in horizon', f"{fmt(sw['exponent_cases'])}"
                     f" / {fmt(sw['exponent_horizon'])}", '', '(report)', ''])
    li = b.get('law_in_sim', {})
    med = li.get('median_per_s_wall')
    if med:
        rows.append(['6. closed loop offline, periods/s (shear law)',
                     fmt(med['offline (lti)']),
                     f"Simulator path {fmt(med['offline (simulator)'])}", '>= 100,000',
                     _met(li['targets_met']['offline (lti)'])])
        rows.append(['6. lockstep with the law inside sim_node, periods/s',
                     f"{fmt(med['sim_node lockstep, law inside'])} (no subscriber), "
                     f"{fmt(med['sim_node lockstep, law inside, 1 subscriber'])} (1)",
                     f"offline {fmt(med['offline (simulator)'])}", '>= 20,000',
                     _met(li['targets_met']['sim_node lockstep, law inside'])])
    return rows


def markdown(res):
    """Render results.md: machine, the main table, then one section per benchmark."""
    b = res['benchmarks']
    mb, ma = res['machine_before'], res['machine_after']
    s = ['# shaftbeam_ros benchmark results\n',
         f"{'QUICK SMOKE RUN (not a measurement). ' if res['quick'] else ''}"
         f"Run {res['started']} .. {res['finished']} with `python bench/run_all.py"
         f"{' --quick' if res['quick'] else ''}`.\n",
         f"Code: git {mb.get('git_commit')}. Machine: {mb['cpu_model']}, {mb['cpus']} CPUs "
         f"({mb['affinity']} usable), kernel "
         f"{mb['kernel']}, Python {mb['python']}, numpy {mb['numpy']}, scipy {mb['scipy']}, "
         f"rclpy {mb.get('rclpy')} ({mb.get('rmw')}). Load average (1/5/15 min) before "
         f"{' / '.join(f'{x:.2f}' for x in mb['loadavg'])}, after "
         f"{' / '.join(f'{x:.2f}' for x in ma['loadavg'])} (the machine is shared).\n",
         '## Results against the targets\n',
         'Medians over the repetitions; every baseline was measured in the same run, '
         'interleaved with the figure it is compared with.\n',
         md_table(['figure', 'measured', 'baseline (same run)', 'target', 'met'],
                  summary_rows(b))]
    for name, r in b.items():
        s.append(f'\n## {name}\n')
        if r.get('error'):
            s.append('```\n' + str(r['error'])[-3000:] + '\n```\n')
            continue
        s.append(SECTIONS.get(name, _generic)(r))
    return '\n'.join(s)


def _generic(r):
    return f"wall {fmt(r.get('wall_s'))} s\n"


def _sec_realtime(r):
    out = [f"{r['repeats']} repetitions of {fmt(r['duration_s'])} s per loop and rate; "
           'jitter = |wake-to-wake period - T| [us]; CPU of the loop process [% of one '
           "core]. 'proto' is the single-thread loop prototype (bench_realtime.py "
           "--role proto); '_rt' rows run the loop thread SCHED_FIFO (sim_node's rt_priority "
           'parameter, floor_loop.py --rt-priority).\n']
    for rate, d in r['rates'].items():
        rows = []
        for k in bench_realtime.LOOPS:
            m = d['median'].get(k)
            if m and m.get('jitter_p99_us') is not None:
                rows.append([k] + [m[f] for f in bench_realtime.FIGURES])
        out.append(f'\n### {rate} Hz (medians)\n')
        out.append(md_table(['loop', 'p50', 'p99', 'p99.9', 'max', 'overruns', 'lost steps',
                             'CPU %'], rows))
        th = d['runs'][0].get('sim_threads_cpu_pct') or {}
        if th:
            out.append('\nsim_node CPU by thread (first repetition, % of a core): '
                       + ', '.join(f'{k} {v:.1f}' for k, v in th.items() if v > 0.05) + '\n')
        c = d['runs'][0].get('sim_controller') or {}
        if c.get('inter_arrival'):
            ia = c['inter_arrival']['jitter_us']
            out.append(f"\nAt the controller (first repetition): {c['received']} joint_states"
                       f" of {fmt(c['expected'])} expected, {c.get('stamp_gaps_missing')} "
                       'missing by stamp, inter-arrival jitter p50 / p99 '
                       f"{fmt(ia.get('p50'))} / {fmt(ia.get('p99'))} us; node diagnostics "
                       'loop_period_p99 median '
                       f"{fmt(_get(c, 'diagnostics', 'loop_period_p99_us_median'))} us.\n")
    return '\n'.join(out)


def _sec_latency(r):
    raw = r.get('raw', {}).get('median', {})
    rows = [[q, r['median'][q]['latency'], r['median'][q]['rtt'],
             raw.get(q, {}).get('latency'), raw.get(q, {}).get('rtt')]
            for q in ('p50', 'p90', 'p99', 'p99.9', 'max')]
    sp = [x['latency'].get('sim_periods_to_reflect', {}) for x in r['runs']]
    return (f"{r['repeats']} x {r['probes_per_run']} probes at {r['rate_hz']} Hz, "
            f"{r['timeouts']} timeouts. Sim periods from the newest state seen at send to "
            'the state that reflects the command: p50 '
            f"{fmt(sp[0].get('p50'))}, p99 {fmt(sp[0].get('p99'))} (first repetition). "
            "'raw': the probe and the echo use CDR bytes and raw subscriptions "
            '(`--wire raw`), interleaved with the message-object runs.\n\n'
            + md_table(['quantile', 'latency [us]', 'DDS round trip [us]',
                        'latency, raw probe [us]', 'round trip, raw [us]'], rows))


def _sec_lockstep(r):
    rows = []
    for i, x in enumerate(r['runs']):
        for w in r.get('wires', ('msg',)):
            s = '' if w == 'msg' else '_' + w
            ls, rt = x.get('lockstep' + s, {}), x.get('round_trip_loop' + s, {})
            rows.append([i, w, ls.get('periods_per_s'), ls.get('physics_steps_per_s'),
                         rt.get('round_trips_per_s'), ls.get('sim_cpu_pct'),
                         ls.get('controller_cpu_pct'), rt.get('target_cpu_pct'),
                         rt.get('probe_cpu_pct')])
    return (f"{r['repeats']} x {fmt(r['duration_s'])} s per configuration, interleaved "
            '(lockstep msg, lockstep raw, bare msg, bare raw); msg: the controller and the '
            'bare loop use rclpy message objects; raw: CDR bytes and raw subscriptions '
            f"(`--wire raw`). Target checked on the {r.get('target_wire', 'msg')} wire.\n\n"
            + md_table(['run', 'wire', 'lockstep periods/s', 'physics steps/s',
                        'bare round trips/s', 'sim CPU %', 'controller CPU %',
                        'bare echo CPU %', 'bare probe CPU %'], rows))


def _sec_offline(r):
    rows = [[c['case'], c['K'], c['mu_b'], c['mu_s'], c['t_batch_per_case_s'] * 1e3,
             c['t_zoh_s'] * 1e3, c['t_api_s'] * 1e3, c['t_rk45_s'] * 1e3, c['rk45_nfev'],
             c['err_batch'], c['err_rk45']] for c in r['cases']]
    return (f"tau 0..{r['tau_end']:g}, {r['n_samples']} samples per case; times are medians "
            f"of {r['repeat_zoh']} (ZOH) and {r['repeat_rk45']} (RK45) runs, BLAS on one "
            'thread for all.\n\n'
            + md_table(['case', 'K', 'mu_b', 'mu_s', 'batch ms/case', 'ZOH ms', 'API ms',
                        'RK45 ms', 'RK45 nfev', 'err ZOH', 'err RK45'], rows))


def _sec_sweep(r):
    sc = [[x['cases'], x['time_s'], x['cases_per_s']] for x in r['scaling_cases']]
    sh = [[x['tau_end'], x['time_s'], x['us_per_case_per_1k_samples']]
          for x in r['scaling_horizon']]
    st = r['stages_s']
    res = r['resolution']
    pc = [[x['mu_b'], x['mu_s'], x['ratio_K1_over_K0.1'], x['ratio_K5_over_K0.1']]
          for x in r['paper_cases']]
    return (f"{r['cases']} cases in {fmt(r['workers1_s']['median'])} s (1 process), "
            f"{fmt(r['workers2_s']['median'])} s (2); per-case API baseline "
            f"{fmt(r['baseline_cases_per_s'])} cases/s on {r['baseline_cases']} cases "
            f"(peaks agree to {fmt(r['max_rel_diff_vs_baseline'])}). Stages: model build "
            f"{fmt(st['build_systems'])} s, expm {fmt(st['expm'])} s, sampling + peaks "
            f"{fmt(st['sample_and_reduce'])} s. Peak resolution at dtau 0.01 vs 0.001 on "
            f"{res['cases']} cases (the fastest included): twist {fmt(res['max_rel_diff_twist'])}"
            f", tip {fmt(res['max_rel_diff_tip'])} relative; fastest mode sampled "
            f"{fmt(res['min_samples_per_period_at_0.01'])} times per period.\n\n"
            + md_table(['cases', 'time [s]', 'cases/s'], sc) + '\n'
            + md_table(['tau_end', 'time [s] (1000 cases)', 'us per case per 1000 samples'],
                       sh) + '\n'
            + "Peak twist ratios of the paper's cases (section 3 claims 10x and 40x):\n\n"
            + md_table(['mu_b', 'mu_s', 'K=1 / K=0.1', 'K=5 / K=0.1'], pc)
            + _sec_sweep_dask(r.get('dask')))


def _sec_sweep_dask(d):
    if not d or 'serial' not in d:
        return ''
    names = {'serial': 'serial (this process)', 'multiprocessing_2': 'forked pool, 2 (old)',
             'dask_1': 'dask LocalCluster, 1 worker', 'dask_2': 'dask LocalCluster, 2 workers'}
    rows = [[names[k], d[k]['median_s'], d[k]['min_s'], d[k]['cases_per_s'],
             d['bit_identical_to_serial'][k]] for k in names]
    scan = [[c['chunk'], c['tasks'], c['time_s'], c['cases_per_s']]
            for c in d['chunk_scan_2_workers']]
    cli = d.get('cli_2_workers', {})
    end = (f"\n`{cli['command']}`: {fmt(cli['wall_s'])} s wall (cluster start "
           f"{fmt(cli['scheduler']['cluster_start_s'])} s, compute "
           f"{fmt(cli['timing']['compute_s'])} s)\n") if 'wall_s' in cli else ''
    table = md_table(['way', 'median [s]', 'best [s]', 'cases/s', 'bits = serial'], rows)
    return (f"\n\nSame jobs, {d['cases']} cases, tau 0..{d['tau_end']:g}, {d['repeat']} "
            'interleaved runs each (cluster start apart: 1 worker '
            f"{fmt(d['cluster_start_s']['1'])} s, 2 workers {fmt(d['cluster_start_s']['2'])} s)"
            ':\n\n' + table
            + '\nChunk size on 2 dask workers:\n\n'
            + md_table(['cases per task', 'tasks', 'time [s]', 'cases/s'], scan) + end)


def _sec_profile(r):
    s = [f"py-spy, {r.get('samples')} samples of sim_node at 1 kHz with the controller "
         '(Python frames; idle excluded). Threads: '
         + ', '.join(f'{k} {v}%' for k, v in r.get('threads', {}).items()) + '\n']
    s.append(md_table(['function (self)', '% samples'], list(r.get('self', {}).items())))
    s.append('\n' + md_table(['function (inclusive)', '% samples'],
                             list(r.get('inclusive', {}).items())))
    pc = r.get('publish_costs', {})
    if pc.get('us_cpu_per_call'):
        s.append('\nCPU per call of the pieces of a period (bench_realtime.py --role micro, '
                 f"{pc['calls']} calls each between 0.5 ms sleeps; process CPU during the "
                 f"call less that of an empty call, {pc['empty_call_cpu_us']:.1f} us):\n")
        s.append(md_table(['operation', 'us CPU per call'],
                          list(pc['us_cpu_per_call'].items())))
    return '\n'.join(s)


def _sec_law_in_sim(r):
    return bench_law_in_sim.markdown(r).split('\n', 2)[2]


SECTIONS = {'realtime': _sec_realtime, 'latency': _sec_latency, 'lockstep': _sec_lockstep,
            'offline': _sec_offline, 'sweep': _sec_sweep, 'profile': _sec_profile,
            'law_in_sim': _sec_law_in_sim}


def main(argv=None):
    """Parse the arguments and run."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--quick', action='store_true', help='short smoke run')
    ap.add_argument('--out', default=None, help='output directory (default bench/results)')
    ap.add_argument('--only', default=','.join(ALL),
                    help=f'comma-separated subset of {",".join(ALL)}')
    a = ap.parse_args(argv)
    only = tuple(x for x in a.only.split(',') if x)
    bad = [x for x in only if x not in ALL]
    if bad:
        ap.error(f'unknown benchmark(s) {bad}; choose from {ALL}')
    res = run(a.quick, a.out, only)
    print(os.path.join(a.out or os.path.join(REPO, 'bench', 'results'), 'results.md'))
    return 0 if not any(r.get('error') for r in res['benchmarks'].values()) else 1


if __name__ == '__main__':
    sys.exit(main())
