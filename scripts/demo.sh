#!/usr/bin/env bash
# The main job on a fresh machine: set everything up, colcon-build the package, then run the
# rig (sim_node on the default preset, the paper's K = 1, mu_b = mu_s = 0.1 case) with
# step_commander making the paper's pi/2 step, and print what the rig's sensors read.
#
#   bash scripts/demo.sh              # 20 s of readings, then it stops everything and ends
#   DURATION=0 bash scripts/demo.sh   # until Ctrl-C
#   bash scripts/demo.sh -p preset:=bench_rig    # extra sim_node parameters
#   LIVE_VIEW=1 bash scripts/demo.sh  # also live_view: the rig in Foxglove on ws://127.0.0.1:8765
#                                     # (the URL is printed; LIVE_VIEW_PORT=0 picks a free port)
#
# DURATION [s] counts from the first joint_states reading (the nodes need a few seconds to
# start); if none arrives within START_TIMEOUT s (default 60) the demo fails.  At the end the
# monitor says how many joint_states it received.  Exit code: 0 when readings arrived and
# every program ran until told to stop; non-zero when a program failed (e.g. sim_node exits
# 2 on a bad preset), no reading arrived, or a signal stopped the demo (130 SIGINT / Ctrl-C,
# 143 SIGTERM, 129 SIGHUP).
# SHAFTBEAM_SETUP=0 skips scripts/setup.sh and uses SHAFTBEAM_VENV as it is (the tests do).
#
# DDS stays on loopback unless you set ROS_AUTOMATIC_DISCOVERY_RANGE yourself; the domain is
# ROS_DOMAIN_ID if set, else one chosen for this run (printed, so RViz / ros2 CLI can join).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-$((1 + $$ % 100))}
duration=${DURATION:-20}
start_timeout=${START_TIMEOUT:-60}
live_view=${LIVE_VIEW:-0}
live_port=${LIVE_VIEW_PORT:-8765}
for v in "DURATION=$duration" "START_TIMEOUT=$start_timeout"; do
  if ! [[ ${v#*=} =~ ^[0-9]+([.][0-9]*)?$ ]]; then
    echo "demo: ${v%%=*} must be a number of seconds >= 0, got '${v#*=}'" >&2
    exit 2
  fi
done
if [[ $live_view != 0 && $live_view != 1 ]]; then
  echo "demo: LIVE_VIEW must be 0 or 1, got '$live_view'" >&2
  exit 2
fi
if ! [[ $live_port =~ ^[0-9]{1,5}$ ]] || ((10#$live_port > 65535)); then
  echo "demo: LIVE_VIEW_PORT must be a TCP port in [0, 65535], got '$live_port'" >&2
  exit 2
fi
if [[ ${SHAFTBEAM_SETUP:-1} != 0 ]]; then
  bash "$here/scripts/setup.sh"
fi
venv=${SHAFTBEAM_VENV:-$here/.venv}
ws=${SHAFTBEAM_WS:-$here/build_ws}
mkdir -p "$ws"
if ! "$venv/bin/colcon" --log-base "$ws/log" build --base-paths "$here" \
    --build-base "$ws/build" --install-base "$ws/install" \
    --packages-select shaftbeam_ros >"$ws/colcon_build.out" 2>&1; then
  cat "$ws/colcon_build.out" >&2
  echo "demo: colcon build failed (log above, and under $ws/log)" >&2
  exit 1
fi
set +u
# shellcheck disable=SC1091
source "$ws/install/local_setup.bash"
set -u
# What `ros2 run shaftbeam_ros <exe>` runs (ament index -> <prefix>/lib/shaftbeam_ros/<exe>),
# started directly so that every PID below is the program itself, not a wrapper.
lib="$ws/install/shaftbeam_ros/lib/shaftbeam_ros"
echo "ROS_DOMAIN_ID=$ROS_DOMAIN_ID ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"

pids=()
declare -A names=()
monitor=
cleanup() {
  # SIGINT every program still running (unless they all got the terminal's SIGINT already:
  # cleanup sent), wait up to 10 s, then SIGTERM (3 s), then SIGKILL.  A second SIGINT
  # could cut a node's own shutdown short, so each program gets at most one.
  local p left tries sig first=${1:-INT}
  trap '' INT TERM HUP          # a second Ctrl-C must not cut the cleanup short
  for sig in "$first" TERM KILL; do
    left=()
    for p in "${pids[@]}"; do
      if kill -0 "$p" 2>/dev/null; then left+=("$p"); fi
    done
    ((${#left[@]})) || break
    case $sig in
      INT) kill -INT "${left[@]}" 2>/dev/null || true ;;
      sent) ;;
      *) echo "demo: ${names[${left[0]}]}${left[1]:+ and others} still running, SIG$sig" >&2
         kill "-$sig" "${left[@]}" 2>/dev/null || true ;;
    esac
    case $sig in INT | sent) tries=100 ;; TERM) tries=30 ;; *) tries=10 ;; esac
    while ((tries--)); do
      for p in "${left[@]}"; do
        if kill -0 "$p" 2>/dev/null; then break; fi
        p=
      done
      [[ -n $p ]] || break
      sleep 0.1
    done
  done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  pids=()
}
on_signal() {
  # Ctrl-C reaches the whole process group: then the monitor (quick to stop) is gone within
  # a second and the nodes are stopping already; if it is still there, only this script got
  # the signal and it is passed on.
  local tries=10
  trap '' INT TERM HUP
  echo "demo: stopped by SIG$1" >&2
  if [[ $1 == INT && -n ${monitor:-} ]]; then
    while ((tries--)) && kill -0 "$monitor" 2>/dev/null; do sleep 0.1; done
  fi
  if [[ $1 == INT && -n ${monitor:-} ]] && ! kill -0 "$monitor" 2>/dev/null; then
    cleanup sent
  else
    cleanup INT
  fi
  exit "$2"
}
trap cleanup EXIT
trap 'on_signal INT 130' INT
trap 'on_signal TERM 143' TERM
trap 'on_signal HUP 129' HUP

start() {  # start NAME CMD...: in the background, SIGINT restored (bash ignores it there)
  local name=$1
  shift
  ( trap - INT QUIT; exec "$@" ) &
  pids+=($!)
  names[$!]=$name
}
start sim_node "$lib/sim_node" --ros-args "$@"
start step_commander "$lib/step_commander" --ros-args \
  -p step_value:=1.5707963267948966 -p step_time:=1.0
if [[ $live_view == 1 ]]; then
  # 127.0.0.1 only; it prints the ws:// URL to open in Foxglove (docs/live_view.md)
  start live_view "$lib/live_view" --port "$((10#$live_port))"
fi
( trap - INT QUIT; exec "$venv/bin/python" - "$duration" "$start_timeout" <<'PY'
"""Print the rig's readings twice a second (theta_m, theta_d, twist, tip, root shear)."""
import signal
import sys
import threading
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState

duration, start_timeout = float(sys.argv[1]), float(sys.argv[2])
rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
stop = threading.Event()
for sig in (signal.SIGINT, signal.SIGTERM):
    signal.signal(sig, lambda *_: stop.set())
node = rclpy.create_node('demo_monitor')
got = {'n': 0, 'msg': None, 'first': None}


def say(line):
    # one write for the line and its newline: sim_node, live_view and this process share
    # the terminal, and two writes (print's text, then its end) can interleave
    sys.stdout.write(line + '\n')
    sys.stdout.flush()


def on_state(msg):
    got['n'] += 1
    got['msg'] = msg
    if got['first'] is None:
        got['first'] = time.monotonic()


node.create_subscription(JointState, 'joint_states', on_state, 10)
start = time.monotonic()
last_print = 0.0
why = 'stopped'
try:
    say('   sim t [s]  theta_m [rad]  theta_d [rad]  twist [rad]   tip [mm]  shear [N]')
    while not stop.is_set() and rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.1)
        now = time.monotonic()
        if got['first'] is None:
            if now - start > start_timeout:
                why = f'no joint_states within START_TIMEOUT={start_timeout:g} s'
                break
            continue
        if duration > 0 and now - got['first'] >= duration:
            why = f'DURATION={duration:g} s reached'
            break
        m = got['msg']
        if now - last_print >= 0.5:
            last_print = now
            t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
            p, e = m.position, m.effort
            say(f'{t:12.3f} {p[0]:14.5f} {p[1]:14.5f} {p[2]:12.2e} {1e3 * p[3]:10.4f}'
                f' {e[3]:10.4f}')
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    span = 0.0 if got['first'] is None else time.monotonic() - got['first']
    say(f'demo_monitor: {got["n"]} joint_states received in {span:.1f} s ({why})')
    node.destroy_node()
    rclpy.try_shutdown()
sys.exit(0 if got['n'] > 0 else 1)
PY
) &
pids+=($!)
names[$!]=demo_monitor
monitor=$!

# Until the first program ends: the monitor (DURATION reached / no readings) or, too early,
# a node that failed.  A signal interrupts this wait and runs on_signal.
rc=0
done_pid=
wait -n -p done_pid "${pids[@]}" || rc=$?
if [[ $done_pid != "$monitor" ]]; then
  echo "demo: ${names[$done_pid]} exited with code $rc before the demo ended" >&2
  ((rc)) || rc=1
elif ((rc)); then
  echo "demo: the monitor failed (code $rc)" >&2
fi
cleanup
exit "$rc"
