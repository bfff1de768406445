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
Benchmark of the bag recorder: sustained throughput, lost messages and CPU share.

A publisher process sends the suite's message types (JointState, WrenchStamped in bursts,
AccelStamped, Float64) at ``--rate`` messages/s in total for ``--duration`` s; the
``bag_recorder`` runs in a process of its own. Baseline, in the same run and the same way:
a process that makes the same raw subscriptions and only counts (no bag). Printed: messages
published and recorded per topic (lost = published - recorded), the throughput reached, the
CPU share of the recorder and of the baseline [% of one core] and their ratio, the time
``safe-linkage analyze`` takes on the bag (its own process), and the bag path.

Run with ``.venv/bin/python bench/bench_recorder.py`` (``--duration 30 --rate 5500``;
``--quick``: 2 s at 2000 messages/s).
Nothing here is a test: timings depend on the machine.
"""

import argparse
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from safe_linkage import names

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
# (topic, share of the total rate, burst size): the contact wrench comes in bursts, as the
# simulator sends its 20 kHz contact samples.
STREAMS = [
    (names.JOINT_STATES, 0.2, 1),
    (names.CONTACT_WRENCH, 0.4, 200),
    (names.HEAD_ACCEL, 0.2, 1),
    (names.LINKAGE_THRESHOLD, 0.05, 1),
    (names.MOTOR_POSITION, 0.05, 1),
    (names.MOTOR_SETPOINT, 0.05, 1),
    (names.private(names.PRELOAD_CONTROLLER, names.PREDICTED_HIC36), 0.05, 1),
]


def _types():
    from geometry_msgs.msg import AccelStamped, WrenchStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    return {names.JOINT_STATES: JointState, names.CONTACT_WRENCH: WrenchStamped,
            names.HEAD_ACCEL: AccelStamped}, Float64


def _qos():
    from rclpy.qos import QoSProfile
    return QoSProfile(depth=10000)


def _cpu_seconds(pid):
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def role_publish(args):
    """Publish STREAMS at the total rate; print the counts as JSON."""
    import rclpy
    rclpy.init()
    node = rclpy.create_node('bench_publisher')
    special, float64 = _types()
    pubs, msgs = {}, {}
    for topic, _, _ in STREAMS:
        cls = special.get(topic, float64)
        pubs[topic] = node.create_publisher(cls, topic, _qos())
        msgs[topic] = cls()
    deadline = time.monotonic() + 60
    while any(p.get_subscription_count() < 1 for p in pubs.values()):
        if time.monotonic() > deadline:
            print(json.dumps({'error': 'no subscriber matched'}), flush=True)
            return 1
        time.sleep(0.05)
    time.sleep(1.0)  # let the subscriber finish matching every endpoint
    counts = {topic: 0 for topic, _, _ in STREAMS}
    start = time.monotonic()
    while True:
        elapsed = time.monotonic() - start
        if elapsed >= args.duration:
            break
        for topic, share, burst in STREAMS:
            due = int(args.rate * share * elapsed)
            if due - counts[topic] >= burst or (burst == 1 and due > counts[topic]):
                msg = msgs[topic]
                for _ in range(due - counts[topic]):
                    if topic == names.CONTACT_WRENCH:
                        msg.wrench.force.x = float(counts[topic])
                    elif topic in (names.JOINT_STATES, names.HEAD_ACCEL):
                        msg.header.stamp.nanosec = counts[topic] % 1_000_000_000
                    else:
                        msg.data = float(counts[topic])
                    pubs[topic].publish(msg)
                    counts[topic] += 1
        time.sleep(0.0005)
    elapsed = time.monotonic() - start
    time.sleep(2.0)  # reliable delivery of the tail
    print(json.dumps({'counts': {'/' + k: v for k, v in counts.items()}, 'elapsed_s': elapsed}),
          flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


def role_sink(args):
    """Subscribe raw to STREAMS and count, until SIGINT; print the counts as JSON."""
    import rclpy
    from rclpy.executors import ExternalShutdownException
    rclpy.init()
    node = rclpy.create_node('bench_sink')
    special, float64 = _types()
    counts = {}
    for topic, _, _ in STREAMS:
        name = '/' + topic
        counts[name] = 0

        def count(data, name=name):
            counts[name] += 1

        node.create_subscription(special.get(topic, float64), topic, count, _qos(), raw=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        Path(args.counts).write_text(json.dumps(counts))
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def run_case(label, receiver_cmd, args, env, workdir):
    """Start the receiver, then the publisher; return (published, elapsed, cpu share)."""
    log = open(workdir / f'{label}.log', 'w')
    receiver = subprocess.Popen(receiver_cmd, env=env, cwd=workdir, stdout=log,
                                stderr=subprocess.STDOUT)
    try:
        publisher = subprocess.run(
            [sys.executable, __file__, '--role', 'publish', '--duration', str(args.duration),
             '--rate', str(args.rate)], env=env, capture_output=True, text=True,
            timeout=args.duration + 180)
        out = json.loads(publisher.stdout.strip().splitlines()[-1])
        if 'error' in out:
            raise SystemExit(f'{label}: {out["error"]}')
        cpu = _cpu_seconds(receiver.pid)
    finally:
        if receiver.poll() is None:
            os.kill(receiver.pid, signal.SIGINT)
        receiver.wait(timeout=120)
        log.close()
    return out['counts'], out['elapsed_s'], cpu


def main():
    """Run the recorder case and the baseline; print the comparison."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--duration', type=float, default=30.0, help='seconds of publishing')
    parser.add_argument('--rate', type=float, default=5500.0, help='messages/s in total')
    parser.add_argument('--out', default=str(ROOT / 'out' / 'bench_recorder'),
                        help='folder for the bag and logs (default: %(default)s)')
    parser.add_argument('--role', choices=('publish', 'sink'), help=argparse.SUPPRESS)
    parser.add_argument('--counts', help=argparse.SUPPRESS)
    parser.add_argument('--quick', action='store_true',
                        help='2 s of publishing at 2000 messages/s')
    args = parser.parse_args()
    if args.quick:
        args.duration, args.rate = 2.0, 2000.0
    if args.role == 'publish':
        return role_publish(args)
    if args.role == 'sink':
        return role_sink(args)

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_DOMAIN_ID=os.environ.get('SAFE_LINKAGE_BENCH_DOMAIN', '63'))
    workdir = Path(args.out)
    workdir.mkdir(parents=True, exist_ok=True)
    bag = workdir / time.strftime('bench_%Y_%m_%d-%H_%M_%S')
    topics = '[' + ', '.join(t for t, _, _ in STREAMS) + ']'
    # The receivers' CPU is read just after the publisher ends (before the recorder closes
    # its bag), over the whole life of the process, start-up included.
    rec_counts, rec_elapsed, rec_cpu = run_case(
        'recorder', [str(BIN / 'bag_recorder'), '--ros-args', '-p', f'bag_path:={bag}',
                     '-p', f'topics:={topics}'], args, env, workdir)
    sink_file = workdir / 'sink_counts.json'
    base_counts, base_elapsed, base_cpu = run_case(
        'baseline', [sys.executable, __file__, '--role', 'sink', '--counts', str(sink_file)],
        args, env, workdir)
    sink = json.loads(sink_file.read_text())

    sys.path.insert(0, str(ROOT))
    from safe_linkage.bag import open_bag
    reader = open_bag(bag)
    recorded = {name: info.message_count for name, info in reader.topics.items()}

    print(f'recorder benchmark: {args.rate:g} msg/s requested for {args.duration:g} s '
          f'over {len(STREAMS)} topics')
    print(f'{"topic":40s} {"published":>10s} {"recorded":>10s} {"lost":>6s} '
          f'{"baseline rx":>12s}')
    for name, n in rec_counts.items():
        print(f'{name:40s} {n:10d} {recorded.get(name, 0):10d} '
              f'{n - recorded.get(name, 0):6d} {sink.get(name, 0):12d}'
              f' (of {base_counts[name]})')
    total_pub = sum(rec_counts.values())
    total_rec = sum(recorded.get(k, 0) for k in rec_counts)
    print(f'total: published {total_pub}, recorded {total_rec}, lost {total_pub - total_rec}; '
          f'baseline received {sum(sink.values())} of {sum(base_counts.values())}')
    print(f'throughput reached: {total_rec / rec_elapsed:.0f} msg/s recorded '
          f'(published {total_pub / rec_elapsed:.0f} msg/s)')
    rec_share = 100 * rec_cpu / rec_elapsed
    base_share = 100 * base_cpu / base_elapsed
    print(f'CPU share [% of one core, start-up included]: recorder {rec_share:.1f} %, '
          f'baseline (raw subscriptions, no bag) {base_share:.1f} %, ratio '
          f'{rec_share / base_share:.2f}')
    print(f'bag size: {reader.size_bytes / 2**20:.1f} MiB; warnings: {list(reader.warnings)}')
    # How long the offline analysis takes on that bag, as a user runs it (its own process,
    # start-up included; goal: under 10 s).
    start = time.perf_counter()
    done = subprocess.run([str(BIN / 'safe-linkage'), 'analyze', str(bag), '--json'],
                          capture_output=True, text=True)
    took = time.perf_counter() - start
    if done.returncode == 0:
        impacts = len(json.loads(done.stdout)['bags'][0]['impacts'])
        print(f'safe-linkage analyze on this bag ({total_rec} messages): {took:.2f} s, '
              f'{impacts} impacts found (goal: under 10 s)')
    else:
        print(f'safe-linkage analyze failed ({done.returncode}) after {took:.2f} s: '
              f'{done.stdout.strip()} {done.stderr.strip()}')
    print(f'bag: {bag}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
