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
# limitations under the License.

"""
Benchmark of ``bag_player``: how closely it keeps a bag's timing at 20 kHz, and losses.

A bag of ``/contact/wrench`` (WrenchStamped) and ``/head/accel`` (AccelStamped), each at
20 kHz for ``--duration`` s (40,000 messages/s together, the simulator's contact rate), is
played by the ``bag_player`` process into a sink process that subscribes on the events
executor (as ``impact_monitor`` does) with a history deeper than the bag and checks every
stamp arrives once and in order. For each ``--rates`` value: the messages per second the
schedule asks for, what the player reached (its own count over its wall time) and their
ratio, how far behind schedule the latest message went out and how many went out more than
1 ms late, and what the sink missed. The baseline, in the same run: ``--rate 1000``, which
is the player publishing as fast as it can; its throughput over the 20 kHz pair's 40,000
messages/s is the headroom.

Run with ``.venv/bin/python bench/bench_player.py`` (``--duration 5 --rates 1 2``;
``--quick``: 0.5 s of bag at rate 1).
Nothing here is a test: timings depend on the machine.
"""

import argparse
import json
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
TOPICS = ('/' + names.CONTACT_WRENCH, '/' + names.HEAD_ACCEL)
PERIOD_NS = 50_000  # 20 kHz
IDLE_S = 10.0
_SUMMARY = re.compile(r'played (\d+) messages .* in ([\d.]+) s of wall time .*latest '
                      r'([\d.]+) ms behind schedule, (\d+) more than 1 ms behind')


def make_bag(path: Path, duration: float) -> int:
    """Write the bag; return the messages per topic."""
    from geometry_msgs.msg import AccelStamped, WrenchStamped
    from rclpy.serialization import serialize_message
    from safe_linkage.bag import BagWriter, QosProfile
    n = int(duration * 1e9 / PERIOD_NS)
    wrench, accel = WrenchStamped(), AccelStamped()
    with BagWriter(path) as writer:
        for topic, msg_type in zip(TOPICS, ('geometry_msgs/msg/WrenchStamped',
                                            'geometry_msgs/msg/AccelStamped')):
            writer.add_topic(topic, msg_type, offered_qos_profiles=[QosProfile(depth=10000)])
        for i in range(n):
            t = 1_000_000_000 + i * PERIOD_NS
            for topic, msg in zip(TOPICS, (wrench, accel)):
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t, 1_000_000_000)
                writer.write(topic, serialize_message(msg), t)
    return n


def role_sink(args) -> int:
    """
    Subscribe, check stamps arrive once and in order; write the counts at the end.

    On rclpy's C++ events executor, as ``impact_monitor`` runs (the Python executors take
    far fewer messages a second).

    The end: every message taken, or nothing new for ``IDLE_S`` after the first, or SIGINT.
    """
    import rclpy
    from geometry_msgs.msg import AccelStamped, WrenchStamped
    from rclpy.executors import ExternalShutdownException
    from safe_linkage.nodes.runner import events_executor
    from rclpy.qos import QoSProfile
    rclpy.init()
    node = rclpy.create_node('bench_play_sink')
    stats = {t: {'count': 0, 'out_of_order': 0, 'last': -1} for t in TOPICS}

    def receiver(topic):
        entry = stats[topic]

        def take(msg):
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if stamp <= entry['last']:
                entry['out_of_order'] += 1
            entry['last'] = stamp
            entry['count'] += 1
        return take

    qos = QoSProfile(depth=args.depth)
    for topic, cls in zip(TOPICS, (WrenchStamped, AccelStamped)):
        node.create_subscription(cls, topic, receiver(topic), qos)
    executor = events_executor()
    executor.add_node(node)
    total = len(TOPICS) * args.expect
    try:
        seen, idle_since = 0, None
        while True:
            executor.spin_once(timeout_sec=0.5)
            now = sum(s['count'] for s in stats.values())
            if now >= total:
                break
            if now != seen or not now:
                seen, idle_since = now, time.monotonic()
            elif time.monotonic() - idle_since > IDLE_S:
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        Path(args.counts).write_text(json.dumps(stats))
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def run_case(bag: Path, rate: float, per_topic: int, env, workdir: Path) -> dict:
    """Play the bag at ``rate`` into a sink; return the figures."""
    counts = workdir / f'sink_{rate:g}.json'
    log = open(workdir / f'sink_{rate:g}.log', 'w')
    sink = subprocess.Popen([sys.executable, __file__, '--role', 'sink', '--counts',
                             str(counts), '--depth', str(per_topic + 1000), '--expect',
                             str(per_topic)], env=env,
                            cwd=workdir, stdout=log, stderr=subprocess.STDOUT)
    try:
        played = subprocess.run([str(BIN / 'bag_player'), str(bag), '--rate', str(rate),
                                 '--wait-for-subscribers', '1'], env=env, cwd=workdir,
                                capture_output=True, text=True, timeout=3600)
        sink.wait(timeout=3600)  # until it took everything, or nothing came for IDLE_S
    finally:
        if sink.poll() is None:
            os.kill(sink.pid, signal.SIGINT)
            sink.wait(timeout=120)
        log.close()
    match = _SUMMARY.search(played.stderr)
    if played.returncode != 0 or not match:
        raise SystemExit(f'rate {rate}: the player failed:\n{played.stderr}')
    published, wall, late_ms, late_count = match.groups()
    got = json.loads(counts.read_text())
    needed = len(TOPICS) * 1e9 / PERIOD_NS * rate
    reached = int(published) / float(wall)
    return {'rate': rate, 'needed': needed, 'reached': reached, 'ratio': reached / needed,
            'late_ms': float(late_ms), 'late_1ms': int(late_count),
            'published': int(published),
            'lost': {t: per_topic - got[t]['count'] for t in TOPICS},
            'out_of_order': {t: got[t]['out_of_order'] for t in TOPICS}}


def main() -> int:
    """Play the bag at each rate and at full speed; print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=5.0,
                        help='bag time [s] of the two 20 kHz streams (default: %(default)s)')
    parser.add_argument('--rates', type=float, nargs='+', default=[1.0, 2.0],
                        help='--rate values to play at (default: %(default)s)')
    parser.add_argument('--out', default=str(ROOT / 'out' / 'bench_player'),
                        help='folder for the bag and logs (default: %(default)s)')
    parser.add_argument('--role', choices=('sink',), help=argparse.SUPPRESS)
    parser.add_argument('--counts', help=argparse.SUPPRESS)
    parser.add_argument('--depth', type=int, default=100000, help=argparse.SUPPRESS)
    parser.add_argument('--expect', type=int, default=0, help=argparse.SUPPRESS)
    parser.add_argument('--quick', action='store_true',
                        help='0.5 s of bag, played at rate 1 (and the full-speed baseline)')
    args = parser.parse_args()
    if args.role == 'sink':
        return role_sink(args)
    if args.quick:
        args.duration, args.rates = 0.5, [1.0]
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_DOMAIN_ID=os.environ.get('SAFE_LINKAGE_BENCH_DOMAIN', '64'))
    workdir = Path(args.out) / time.strftime('%Y_%m_%d-%H_%M_%S')
    workdir.mkdir(parents=True)
    bag = workdir / 'bag'
    per_topic = make_bag(bag, args.duration)
    print(f'bag: {bag}: {len(TOPICS)} topics x {per_topic} messages at 20 kHz')
    rows = [run_case(bag, r, per_topic, env, workdir) for r in args.rates]
    full = run_case(bag, 1000.0, per_topic, env, workdir)
    print(f'{"rate":>6} {"asked/s":>9} {"reached/s":>10} {"ratio":>6} {"latest":>9} '
          f'{">1 ms":>7} {"lost":>6} {"disorder":>8}')
    for row in rows + [full]:
        print(f'{row["rate"]:6g} {row["needed"]:9.0f} {row["reached"]:10.0f} '
              f'{row["ratio"]:6.3f} {row["late_ms"]:7.2f}ms {row["late_1ms"]:7d} '
              f'{sum(row["lost"].values()):6d} {sum(row["out_of_order"].values()):8d}')
    print(f'headroom: full-speed throughput {full["reached"]:.0f} messages/s = '
          f'{full["reached"] / rows[0]["needed"] * rows[0]["rate"]:.2f} x the 40,000/s of two '
          f'20 kHz streams')
    return 0


if __name__ == '__main__':
    sys.exit(main())
