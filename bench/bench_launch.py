# Copyright 2026 The safe_linkage Authors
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
Benchmark of the launched suite: real time kept, CPU per process, nothing lost.

The suite as ``launch/suite.launch.py record:=true`` starts it: ``arm_sim``,
``preload_controller``, ``impact_monitor`` and ``bag_recorder``, one process each, with the
launch file's parameters (the installed reference arm, payload 0.5 kg, cycles
``locked,free``, the last three on simulated time). They run as their console scripts from
this environment, so no ``ros2`` command is needed. This process only listens to
``/clock`` (100 messages a second).

For each ``--real-time-factor`` (default: 1, then 0) it runs ``--duration`` seconds of wall
clock (default 120) and prints: simulated seconds per wall second for every motion cycle
(4.1 s of simulated time each) and for the whole run, with the trend (least-squares slope
of the per-cycle figures, per cycle); the CPU each process used [% of one core]; and per
topic the messages arm_sim published, the contact samples among them, what the monitor
took and what the bag holds (read from the bag itself). At 1 the target is at least 0.98
over the run and 0.95 in every cycle; at 0 (as fast as it can) the ratio is the speed.

Run with ``.venv/bin/python bench/bench_launch.py`` (``--duration 120``; ``--quick``: one
case at real-time factor 0 for 4 s, to check it runs); to keep the margin
the issue asks for, run it again beside ``stress-ng --cpu 1``. Nothing here is a test:
timings depend on the machine. Output under ``out/bench_launch/`` (ignored by git).
"""

import argparse
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

from safe_linkage import names

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
NODES = ('bag_recorder', 'impact_monitor', 'preload_controller', 'arm_sim')


def node_args(name, bag, rtf, payload=0.5):
    """Return the ``--ros-args`` the launch file gives ``name``."""
    params = ROOT / 'config' / 'reference_arm.yaml'
    sim_time = ['-p', 'use_sim_time:=true']
    if name == 'arm_sim':
        return ['--params-file', str(params), '-p', f'arm.payload:={payload}',
                '-p', f'real_time_factor:={float(rtf)}', '-p', 'cycle_sequence:=locked,free',
                '-p', 'start_after_subscribers:=impact_monitor,bag_recorder']
    if name == 'preload_controller':
        return ['--params-file', str(params), *sim_time, '-p', f'arm.payload:={payload}',
                '-p', f'payload_mass:={payload}']
    if name == 'impact_monitor':
        return sim_time
    return [*sim_time, '-p', f'bag_path:={bag}']


def cpu_seconds(pid):
    """Return user + system CPU seconds of a process so far."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def counts_in(text, node):
    """Return ``{topic: count}`` from a node's 'published' / 'took' line at shutdown."""
    match = re.search(rf'{node}: (?:published|took) (.*)', text)
    if not match:
        return {}
    return {k: int(v) for k, v in re.findall(r'(\S+) (\d+)(?:,|$)', match.group(1))}


def bag_counts(bag):
    """Return ``({topic: count}, contact samples)`` read from a finalised bag."""
    from safe_linkage.bag import open_bag
    reader = open_bag(bag)
    counts = {name: info.message_count for name, info in reader.topics.items()}
    contact = 0
    for message in reader.messages(['/' + names.CONTACT_WRENCH]):
        if reader.decode(message).wrench.force.y > 0.0:
            contact += 1
    return counts, contact


def cycle_ratios(clock, cycle_s):
    """Return simulated per wall seconds of each whole cycle from ``(wall, sim)`` samples."""
    crossings = {}
    for wall, sim in clock:
        crossings.setdefault(int(sim // cycle_s), wall)   # first sample of each cycle
    ks = sorted(crossings)[1:]   # the first one seen may have begun before the window
    return [cycle_s / (crossings[k + 1] - crossings[k]) for k in ks if k + 1 in crossings]


def run_case(rtf, duration, out):
    """Run the suite once; print and return its figures."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from rosgraph_msgs.msg import Clock
    from safe_linkage.core.motion import MotionSettings
    from safe_linkage.nodes import topics
    from safe_linkage.nodes.convert import seconds

    m = MotionSettings()
    cycle_s = (m.rest_time + m.accel_time + m.cruise_time + m.release_time + m.stop_time
               + m.return_time)
    bag = out / f'bag_rtf{rtf:g}'
    if bag.exists():
        raise SystemExit(f'error: {bag} exists; remove it or pick another --out')
    env = dict(os.environ)
    logs = {}
    procs = {}
    for name in NODES:
        logs[name] = open(out / f'{name}_rtf{rtf:g}.log', 'w')
        procs[name] = subprocess.Popen(
            [str(BIN / name), '--ros-args', *node_args(name, bag, rtf)], env=env,
            stdout=logs[name], stderr=subprocess.STDOUT, cwd=out)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('bench_launch_clock', context=context)
    clock = []
    node.create_subscription(Clock, names.CLOCK, lambda msg: clock.append(
        (time.monotonic(), seconds(msg.clock))), topics.CLOCK_QOS)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    deadline = time.monotonic() + 120.0
    while not clock and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    wall0 = time.monotonic()
    cpu0 = {name: cpu_seconds(p.pid) for name, p in procs.items()}
    while time.monotonic() < wall0 + duration:
        executor.spin_once(timeout_sec=0.1)
    wall = time.monotonic() - wall0
    cpu = {name: cpu_seconds(p.pid) - cpu0[name] for name, p in procs.items()}
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    # arm_sim first (it says what it published), then the monitor and the recorder once they
    # have had the time to take what is queued.
    for name in ('arm_sim', 'preload_controller', 'impact_monitor', 'bag_recorder'):
        procs[name].send_signal(signal.SIGINT)
        try:
            procs[name].wait(timeout=60)
        except subprocess.TimeoutExpired:
            procs[name].kill()
            procs[name].wait()
        logs[name].close()
        if name == 'arm_sim':
            time.sleep(3.0)   # the readers drain their queues (not a measurement)
    text = {name: (out / f'{name}_rtf{rtf:g}.log').read_text() for name in NODES}
    published = counts_in(text['arm_sim'], 'arm_sim')
    took = counts_in(text['impact_monitor'], 'impact_monitor')
    recorded, contact_recorded = bag_counts(bag)
    in_run = [(w, s) for w, s in clock if w >= wall0]
    sim_span = in_run[-1][1] - in_run[0][1] if len(in_run) > 1 else 0.0
    ratios = cycle_ratios(in_run, cycle_s)
    trend = 0.0
    if len(ratios) > 2:
        import numpy as np
        trend = float(np.polyfit(np.arange(len(ratios)), ratios, 1)[0])
    print(f'\n== real_time_factor {rtf:g}: {wall:.1f} s of wall clock, {sim_span:.1f} s '
          f'simulated')
    print(f'simulated / wall, whole run: {sim_span / wall:.3f}')
    print('per cycle: ' + ', '.join(f'{r:.3f}' for r in ratios)
          + (f'  (min {min(ratios):.3f}, trend {trend:+.4f} per cycle)' if ratios else ''))
    shares = ', '.join(f'{n} {100 * c / wall:.0f}' for n, c in cpu.items())
    print(f'CPU [% of one core]: {shares}')
    print(f'{"topic":34} {"published":>10} {"monitor took":>13} {"in the bag":>11}')
    for topic in sorted(published):
        if topic == 'contact_samples':
            continue
        print(f'{topic:34} {published[topic]:10d} {took.get(topic, "-")!s:>13} '
              f'{recorded.get(topic, 0):11d}')
    contact = published.get('contact_samples')
    print(f'contact samples (force > 0): published {contact}, in the bag {contact_recorded}')
    for name, p in procs.items():
        if p.returncode != 0:
            print(f'note: {name} exited with status {p.returncode} (log: '
                  f'{out / f"{name}_rtf{rtf:g}.log"})')
    return sim_span / wall


def main() -> None:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=120.0, metavar='S',
                        help='wall-clock seconds per case (default %(default)s)')
    parser.add_argument('--real-time-factor', type=float, nargs='+', default=[1.0, 0.0],
                        metavar='X', help='cases to run (default: 1 0)')
    parser.add_argument('--out', type=Path, default=ROOT / 'out' / 'bench_launch',
                        help='folder for logs and bags (default: out/bench_launch)')
    parser.add_argument('--quick', action='store_true',
                        help="one case, real_time_factor 0, for 4 s (the nodes' start-up "
                             'and shut-down come on top)')
    args = parser.parse_args()
    if args.quick:
        args.duration, args.real_time_factor = 4.0, [0.0]
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))
    out = args.out / time.strftime('%Y%m%d_%H%M%S')
    out.mkdir(parents=True)
    print(f'launched-suite benchmark: {args.duration:g} s per case, logs and bags in {out}')
    for rtf in args.real_time_factor:
        run_case(rtf, args.duration, out)


if __name__ == '__main__':
    main()
