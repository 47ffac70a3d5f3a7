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
The floor of benchmark 1: a bare sleep-until-deadline loop with no ROS.

It is sim_node's real-time loop without ROS: the same timer slack (prctl 1 us), the same
absolute deadlines t0 + (k + 1) T on time.monotonic_ns (no drift), the same sleep
(``time.sleep(min(deadline - now, 50 ms))``), the same bounded catch-up
(``max_catchup_steps`` physics steps, beyond which the missing steps are lost and the
loop re-synchronises) and the same physics per period (``Simulator.advance_period`` and
the output list a publish would send), but no message is built or published.  What is left
is the scheduler and Python: the best a Python loop can do on this machine.

Run: ``python bench/floor_loop.py --rate 1000 --duration 30`` (prints JSON).
"""

import argparse
import ctypes
import os
import time

from common import CpuMeter, emit, period_stats, summary  # noqa: I100  (sets sys.path)
from shaftbeam_ros.physics.params import paper_params
from shaftbeam_ros.sim.config import SimConfig
from shaftbeam_ros.sim.simulator import Simulator

_PR_SET_TIMERSLACK = 29


def tight_timer_slack():
    """Ask Linux for 1 us timer slack on this thread, as sim_node does."""
    try:
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_TIMERSLACK, 1000, 0, 0, 0)
    except (OSError, AttributeError):
        pass


def run(rate_hz=1000.0, duration_s=30.0, work=True, max_catchup_steps=100, rt_priority=0):
    """
    Run the loop for duration_s and return its statistics.

    Parameters
    ----------
    rate_hz : float
        Loop (= physics) rate [Hz].
    duration_s : float
        Run time [s].
    work : bool
        Do the physics step of each period (False: an empty loop).
    max_catchup_steps : int
        Catch-up bound, as sim_node's parameter of that name.
    rt_priority : int
        SCHED_FIFO priority of the loop (0: normal scheduling), as sim_node's parameter.

    Returns
    -------
    dict
        Jitter (|period - T|) and wake latency (now - deadline) summaries [us], overruns,
        lost steps, CPU share of one core [%].

    """
    tight_timer_slack()
    granted = False
    if rt_priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(rt_priority)))
            granted = True
        except (OSError, AttributeError):
            pass
    sim = Simulator(SimConfig(params=paper_params(1.0, 0.1, 0.1), physics_rate_hz=int(
        rate_hz)))
    mono = time.monotonic_ns
    period = 1e9 / rate_hz
    periods, late = [], []
    lost = overruns = catchup = 0
    cpu = CpuMeter().start()
    start = mono()
    end = start + int(duration_s * 1e9)
    t0, j, last = start, 0, None
    while True:
        now = mono()
        if now >= end:
            break
        due = int((now - t0) // period) - j
        if due <= 0:
            deadline = t0 + round((j + 1) * period)
            time.sleep(min(deadline - now, 50_000_000) / 1e9)
            continue
        if last is not None:
            periods.append(now - last)
        late.append(now - t0 - round((j + 1) * period))
        last = now
        run_n = min(due, 1 + max_catchup_steps)
        if work:
            for _ in range(run_n):
                sim.advance_period().tolist()
        catchup += run_n - 1
        j += run_n
        if due > run_n:
            overruns += 1
            lost += due - run_n
            t0, j = mono(), 0
    cpu_pct = cpu.stop()
    ticks = len(late) + catchup
    return {'rate_hz': rate_hz, 'duration_s': duration_s, 'work': work,
            'rt_priority': rt_priority if granted else 0, 'wakes': len(late),
            'periods_done': ticks, 'expected_periods': int(duration_s * rate_hz),
            **period_stats(periods, 1.0 / rate_hz),
            'wake_latency_us': summary(late, 1e-3), 'catchup_periods': catchup,
            'overruns': overruns, 'lost_steps': lost, 'cpu_pct': cpu_pct}


def main(argv=None):
    """Parse the arguments, run and print the result as one JSON line."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--rate', type=float, default=1000.0, help='loop rate [Hz]')
    ap.add_argument('--duration', type=float, default=30.0, help='run time [s]')
    ap.add_argument('--no-work', action='store_true', help='skip the physics step')
    ap.add_argument('--rt-priority', type=int, default=0, help='SCHED_FIFO priority (0 = off)')
    a = ap.parse_args(argv)
    emit(run(a.rate, a.duration, not a.no_work, rt_priority=a.rt_priority))


if __name__ == '__main__':
    main()
