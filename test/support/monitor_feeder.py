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
A sensor feeder of its own for the monitor tests: known pulses on the monitor's topics.

Run as a process (``python monitor_feeder.py PLAN.json``), it publishes ``/clock``, the
contact force and the head acceleration of each run of the plan, in the arrival order the
run asks for (in step, one stream delayed, randomly interleaved), with what the run leaves
out (a stream, a gap, a stop, NaN samples). Before the first run it sends the first sample
of each stream alone and waits until the monitor has acknowledged it (a reader acknowledges
only a writer it has matched; one that has not yet matched it, discovery being asymmetric,
would drop what comes); between runs it waits until the monitor has acknowledged every
sample (reliable QoS), so nothing is lost from the writers' history.
:func:`samples` gives the tests the same samples, to compute their expectations
independently.
"""

import json
import math
import sys
import time

import numpy as np

GRAVITY = 9.80665  # m/s² per g (standard gravity)

DEFAULTS = {
    't0': 1.0,            # s, stamp of the first sample
    'rate': 10000.0,      # Hz, force samples
    'accel_rate': None,   # Hz, acceleration samples (default: rate)
    'pre': 0.02,          # s of zero force before the pulse
    'post': 0.06,         # s after it
    'duration': 0.010,    # s, the half-sine
    'peak_force': 1000.0,  # N
    'peak_g': 60.0,       # g
    'hold': 0.0,          # s: > 0 holds a constant contact (hold_force N, hold_g) instead
    'hold_force': 100.0,
    'hold_g': 1.0,
    'noise_g': 0.0,       # g, standard deviation of added noise (seeded)
    'ring_g': 0.0,        # g, amplitude of a 3 kHz ringing during the pulse
    'order': 'step',      # step, accel_late, force_late, random
    'delay': 0.0,         # s, for accel_late / force_late
    'seed': 0,
    'accel': True,        # False: no acceleration in this run
    'accel_stop': None,   # s after t0 from which no acceleration is published
    'accel_gap': None,    # [a, b] s after t0 without acceleration
    'accel_nan': [],      # sample indices (of the acceleration) published as NaN
    'realtime': False,    # pace the publishing to the stamps (wall = sim time)
}


def run_settings(run):
    """Return a run's settings with the defaults filled in."""
    out = dict(DEFAULTS)
    out.update(run)
    if out['accel_rate'] is None:
        out['accel_rate'] = out['rate']
    return out


def samples(run):
    """
    Return the run's samples: ``(tf, force [N], ta, accel [g])`` with the omissions applied.

    The acceleration keeps NaN where the run asks for it (the feeder publishes it so).
    """
    r = run_settings(run)
    length = r['pre'] + (r['hold'] or r['duration']) + r['post']
    start = r['t0'] + r['pre']

    def shape(t):
        u = (t - start) / r['duration']
        return np.where((u >= 0) & (u <= 1), np.sin(np.pi * np.clip(u, 0, 1)), 0.0)

    tf = r['t0'] + np.arange(int(round(length * r['rate'])) + 1) / r['rate']
    ta = r['t0'] + np.arange(int(round(length * r['accel_rate'])) + 1) / r['accel_rate']
    if r['hold']:
        on_f = (tf >= start) & (tf <= start + r['hold'])
        on_a = (ta >= start) & (ta <= start + r['hold'])
        force = np.where(on_f, r['hold_force'], 0.0)
        accel = np.where(on_a, r['hold_g'], 0.0)
    else:
        force = r['peak_force'] * shape(tf)
        accel = r['peak_g'] * shape(ta)
        inside = shape(ta) > 0
        accel = accel + r['ring_g'] * np.sin(2 * np.pi * 3000.0 * (ta - start)) * inside
    if r['noise_g']:
        accel = accel + r['noise_g'] * np.random.default_rng(r['seed']).standard_normal(
            len(ta))
    keep = np.ones(len(ta), dtype=bool)
    if not r['accel']:
        keep[:] = False
    if r['accel_stop'] is not None:
        keep &= ta < r['t0'] + r['accel_stop']
    if r['accel_gap'] is not None:
        a, b = r['accel_gap']
        keep &= ~((ta >= r['t0'] + a) & (ta < r['t0'] + b))
    accel = accel.copy()
    accel[list(r['accel_nan'])] = np.nan
    return tf, force, ta[keep], accel[keep]


def publication_order(run, tf, ta):
    """Return ``[(0 or 1, index)]``: force (0) and acceleration (1) samples in sending order."""
    r = run_settings(run)
    if r['order'] == 'random':
        rng = np.random.default_rng(r['seed'])
        labels = rng.permutation(np.r_[np.zeros(len(tf), int), np.ones(len(ta), int)])
        counters = [0, 0]
        out = []
        for kind in labels:
            out.append((int(kind), counters[kind]))
            counters[kind] += 1
        return out
    kf = tf + (r['delay'] if r['order'] == 'force_late' else 0.0)
    ka = ta + (r['delay'] if r['order'] == 'accel_late' else 0.0)
    order = np.argsort(np.concatenate((kf, ka)), kind='stable')
    n = len(tf)
    return [(0, int(i)) if i < n else (1, int(i - n)) for i in order]


def main(argv=None):
    """Publish the plan's runs; then stay until SIGINT or SIGTERM."""
    import rclpy
    from rclpy.duration import Duration
    from rclpy.executors import ExternalShutdownException
    from rosgraph_msgs.msg import Clock
    from safe_linkage import names
    from safe_linkage.nodes import convert, topics

    argv = sys.argv[1:] if argv is None else argv
    with open(argv[0], encoding='utf-8') as stream:
        plan = json.load(stream)
    accel_cls, accel_path = convert.ACCEL_MESSAGES[plan.get('accel_type', 'AccelStamped')]
    force_cls, force_path = convert.FORCE_MESSAGES[plan.get('force_type', 'WrenchStamped')]
    scale = 1.0 if plan.get('units', 'mps2') == 'g' else GRAVITY
    runs = plan['runs']
    rclpy.init()
    node = rclpy.create_node('monitor_feeder')
    try:
        pub_f = node.create_publisher(force_cls, names.CONTACT_WRENCH, topics.MEASUREMENT_QOS)
        pub_a = (node.create_publisher(accel_cls, names.HEAD_ACCEL, topics.MEASUREMENT_QOS)
                 if any(run_settings(r)['accel'] for r in runs) else None)
        pub_c = node.create_publisher(Clock, names.CLOCK, topics.CLOCK_QOS)
        deadline = time.monotonic() + 60.0
        while (pub_f.get_subscription_count() < 1
               or (pub_a is not None and pub_a.get_subscription_count() < 1)):
            if time.monotonic() > deadline:
                raise SystemExit('monitor_feeder: no subscriber came')
            time.sleep(0.05)

        def fill(cls, path, t, value):
            msg = cls()
            msg.header.stamp = convert.stamp(t)
            v = msg
            for name in path:
                v = getattr(v, name)
            v.y = float(value)
            return msg

        # The handshake: the first run's first sample of each stream, then its
        # acknowledgement (bounded: none within 60 s is a failure of the feeder).
        tf, force, ta, accel = samples(runs[0])
        sent = {(0, 0)}
        pub_f.publish(fill(force_cls, force_path, tf[0], force[0]))
        if pub_a is not None:
            if not len(ta):
                raise SystemExit('monitor_feeder: the first run must have acceleration '
                                 'samples when a later one does (the handshake uses them)')
            pub_a.publish(fill(accel_cls, accel_path, ta[0], accel[0] * scale))
            sent.add((1, 0))
        for pub in (pub_f, pub_a):
            if pub is not None and not pub.wait_for_all_acked(Duration(seconds=60.0)):
                raise SystemExit(f'monitor_feeder: {pub.topic_name} not acknowledged in 60 s')

        for n, run in enumerate(runs):
            r = run_settings(run)
            tf, force, ta, accel = samples(run)
            next_clock = -math.inf
            wall0, stamp0 = time.monotonic(), r['t0']
            for kind, i in publication_order(run, tf, ta):
                if n == 0 and (kind, i) in sent:
                    continue
                t = tf[i] if kind == 0 else ta[i]
                if kind == 0:
                    pub_f.publish(fill(force_cls, force_path, t, force[i]))
                else:
                    pub_a.publish(fill(accel_cls, accel_path, t, accel[i] * scale))
                if t >= next_clock:
                    pub_c.publish(Clock(clock=convert.stamp(t)))
                    next_clock = t + 0.001
                    if r['realtime']:
                        ahead = (t - stamp0) - (time.monotonic() - wall0)
                        if ahead > 0:
                            time.sleep(ahead)
            for pub in (pub_f, pub_a):
                if pub is not None:
                    pub.wait_for_all_acked(Duration(seconds=30.0))
            print(f'monitor_feeder: run at {r["t0"]} s sent', flush=True)
        print('monitor_feeder: done', flush=True)
        while rclpy.ok():
            time.sleep(0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
