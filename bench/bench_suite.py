#!/usr/bin/env python3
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

"""
Benchmark of the node suite: the simulator's real-time factor with everything attached.

``arm_sim`` (``real_time_factor`` 0: as fast as it can), ``preload_controller`` and
``impact_monitor`` run as their own processes, as ``ros2 run`` starts them; this process
subscribes to every topic the suite publishes and counts (raw, as a recorder does; it
decodes ``/clock`` and ``contact/wrench``). Over ``--cycles`` motion cycles
(rest, approach, impact, stop, return: 4.1 s of simulated time each) it measures simulated
seconds per wall second from ``/clock`` (the goal: at least 2), and the contact sample rate
the subscriber saw (``contact/wrench`` samples per simulated second inside the contact
stretches; the node's ``contact_rate`` is 20 kHz). Baseline in the same run: the core's
``LiveSimulator`` alone (no ROS) over the same simulated time, so the printed ratio is the
share of the simulator's speed left once it publishes to a live graph.

Then the main job's figure: ``safe-linkage run --bag`` (the suite in one process, the
recorder in its own) over ``--run-duration`` seconds of simulated time and over 0.5 s, each
timed from start to exit; the steady speed is the difference of the simulated times over the
difference of the wall times, so start-up and shut-down cancel out (the goal: at least 3).

Run with ``.venv/bin/python bench/bench_suite.py`` (``--cycles 2``; ``--quick``: one cycle
and a timed run of 1 s). Nothing here is a test: timings depend on the machine.
"""

import argparse
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from safe_linkage import names

BIN = Path(sys.executable).parent
CYCLE_S = 4.1


def core_rate(sim_seconds: float, kernel: str = 'auto') -> float:
    """Return simulated seconds per wall second of LiveSimulator alone (as arm_sim runs it)."""
    from safe_linkage.core.live import LiveSimulator, SamplingSettings
    from safe_linkage.core.motion import MotionSettings
    from safe_linkage.core.scenario import load_scenario
    sim = LiveSimulator(load_scenario('reference_arm'), MotionSettings(tip_speed=2.0),
                        SamplingSettings(), kernel=kernel)
    start = time.perf_counter()
    while sim.t < sim_seconds:
        sim.advance(sim.t + 0.02)
    return sim.t / (time.perf_counter() - start)


def timed_run(duration: float, bag: Path) -> float:
    """Return the wall seconds ``safe-linkage run --bag`` takes for ``duration`` [s]."""
    start = time.perf_counter()
    done = subprocess.run([str(BIN / 'safe-linkage'), 'run', '--payload', '1.0', '--duration',
                           str(duration), '--bag', str(bag)], capture_output=True, text=True,
                          timeout=1800)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f'error: safe-linkage run failed:\n{done.stdout}{done.stderr}')
    return wall


def run_rate(duration: float) -> None:
    """Print the steady real-time factor of ``safe-linkage run --bag``."""
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        short = timed_run(0.5, Path(tmp) / 'short')
        long = timed_run(duration, Path(tmp) / 'long')
    rate = (duration - 0.5) / (long - short)
    print(f'safe-linkage run --bag: {duration:g} s simulated in {long:.2f} s wall, 0.5 s in '
          f'{short:.2f} s; steady real-time factor {rate:.2f} (goal: at least 3)'
          + ('; runs this short are no figure, start-up dominates' if duration < 5 else ''))


def main() -> None:
    """Run the benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--cycles', type=int, default=2, help='motion cycles to time')
    parser.add_argument('--decode', action='store_true',
                        help='decode every message in Python instead of counting raw bytes')
    parser.add_argument('--run-duration', type=float, default=13.0, metavar='S',
                        help='simulated time of the timed safe-linkage run [s] (0: skip)')
    parser.add_argument('--quick', action='store_true',
                        help='one motion cycle, and the timed run over 1 s of simulated time')
    args = parser.parse_args()
    if args.quick:
        args.cycles, args.run_duration = 1, 1.0
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ.setdefault('ROS_DOMAIN_ID', str(150 + os.getpid() % 50))

    import rclpy
    from rclpy.qos import QoSProfile
    from rclpy.experimental import EventsExecutor
    from rosgraph_msgs.msg import Clock
    from safe_linkage.nodes.convert import seconds

    rclpy.init()
    node = rclpy.create_node('bench_suite_listener')
    counts = {}
    clock = []
    contact = []

    def counter(name):
        def on_message(_msg):
            counts[name] = counts.get(name, 0) + 1
        return on_message

    procs = []
    logs = Path(os.environ.get('TMPDIR', '/tmp'))
    for exe, params in (('impact_monitor', ['use_sim_time:=true']),
                        ('preload_controller', ['use_sim_time:=true']),
                        ('arm_sim', ['real_time_factor:=0.0', 'motion.rest_time:=1.0',
                                     'auto_cycle:=false'])):
        cmd = [str(BIN / exe), '--ros-args'] + sum((['-p', p] for p in params), [])
        log = open(logs / f'bench_suite_{exe}.log', 'w')
        procs.append(subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT))
    executor = EventsExecutor()
    executor.add_node(node)
    try:
        # Subscribe to every topic the suite publishes, each with its publisher's QoS.
        deadline = time.monotonic() + 60.0
        wanted = set()
        while time.monotonic() < deadline and len(wanted) < 10:
            executor.spin_once(timeout_sec=0.2)
            for name, types in node.get_topic_names_and_types():
                if name in wanted or name in (names.PARAMETER_EVENTS, names.ROSOUT):
                    continue
                infos = node.get_publishers_info_by_topic(name)
                if not infos:
                    continue
                module, _, cls = types[0].replace('/msg/', '/').partition('/')
                msg_type = getattr(__import__(f'{module}.msg', fromlist=[cls]), cls)
                offered = infos[0].qos_profile
                qos = QoSProfile(depth=10000, reliability=offered.reliability,
                                 durability=offered.durability)
                if name == names.CLOCK:
                    node.create_subscription(Clock, name, lambda m: clock.append(
                        (time.perf_counter(), seconds(m.clock))), qos)
                elif name.endswith(names.CONTACT_WRENCH):
                    node.create_subscription(msg_type, name, lambda m: contact.append(
                        (seconds(m.header.stamp), m.wrench.force.y)), qos)
                else:
                    # Raw (the serialized bytes, as a recorder takes them): it counts every
                    # message without spending this process's share of the CPU decoding.
                    node.create_subscription(msg_type, name, counter(name), qos,
                                             raw=not args.decode)
                wanted.add(name)
        time.sleep(1.0)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.05)
        from std_srvs.srv import Trigger
        client = node.create_client(
            Trigger, '/' + names.private(names.ARM_SIM, names.START_IMPACT))
        client.wait_for_service(timeout_sec=30.0)
        # auto_cycle on from the first cycle: every cycle is timed from its start.
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        setter = node.create_client(SetParameters, '/arm_sim/set_parameters')
        setter.wait_for_service(timeout_sec=30.0)
        future = setter.call_async(SetParameters.Request(parameters=[
            Parameter('auto_cycle', value=True).to_parameter_msg()]))
        while not future.done():
            executor.spin_once(timeout_sec=0.05)
        future = client.call_async(Trigger.Request())
        while not future.done():
            executor.spin_once(timeout_sec=0.05)
        t_sim0 = clock[-1][1] if clock else 0.0
        wall0 = time.perf_counter()
        end = t_sim0 + args.cycles * CYCLE_S
        while not clock or clock[-1][1] < end:
            executor.spin_once(timeout_sec=0.05)
        wall = time.perf_counter() - wall0
        sim_s = clock[-1][1] - t_sim0
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    rtf = sim_s / wall
    in_contact = [t for t, f in contact if f > 0.0]
    phases = []
    for t in in_contact:
        if not phases or t - phases[-1][1] > 0.01:
            phases.append([t, t])
        else:
            phases[-1][1] = t
    samples = sum(1 for t, f in contact if any(a <= t <= b for a, b in phases))
    span = sum(b - a for a, b in phases)
    core = core_rate(sim_s)
    interpreted = core_rate(sim_s, kernel='numpy')
    print(f'simulated {sim_s:.2f} s ({args.cycles} cycles with impact) in {wall:.2f} s wall')
    how = 'decoding' if args.decode else 'raw'
    print(f'real-time factor with controller, monitor and a subscriber on every topic '
          f'({how}): {rtf:.2f} (goal: at least 2)')
    print(f'core LiveSimulator alone, same simulated time: {core:.2f} x real time (as '
          f'arm_sim runs it; interpreted {interpreted:.2f}); suite / core = {rtf / core:.2f}')
    if span > 0:
        print(f'contact: {len(phases)} stretches, {span * 1e3:.1f} ms, {samples} force '
              f'samples seen: {samples / span:.0f} samples/s (contact_rate 20000)')
    print('messages seen per topic: ' + ', '.join(
        f'{k} {v}' for k, v in sorted(counts.items())) + f', /clock {len(clock)}, '
        f'contact/wrench {len(contact)}')
    if args.run_duration > 0:
        run_rate(args.run_duration)


if __name__ == '__main__':
    main()
