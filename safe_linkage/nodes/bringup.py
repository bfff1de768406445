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
``bringup`` / ``safe-linkage run``: the whole suite in one process, for users without launch.

``arm_sim``, ``preload_controller``, ``impact_monitor`` and (with ``--bag``) ``bag_recorder``
run on one multi-threaded executor, the last three on simulated time. The run ends by itself
after ``--duration`` seconds of simulated time (or on Ctrl-C / SIGTERM, the bag finalised
either way) and prints each impact's report.
"""

import argparse
import json
import os
import signal
import sys
import threading
import time
from typing import List, Optional

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor, \
    SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.utilities import remove_ros_args
from safe_linkage.core.errors import SafeLinkageError
from safe_linkage.nodes import topics
from safe_linkage.nodes.foxglove_live import add_foxglove_argument, foxglove_view
from safe_linkage.nodes.signals import interrupted, sigint_as_shutdown

__all__ = ['build_parser', 'run', 'main']


def build_parser(prog: str = 'safe-linkage run') -> argparse.ArgumentParser:
    """Return the argument parser of ``safe-linkage run`` / ``ros2 run safe_linkage bringup``."""
    parser = argparse.ArgumentParser(
        prog=prog, description='Run the simulated arm, the preload controller, the impact '
                               'monitor and (with --bag) the recorder in one process.')
    parser.add_argument('--scenario', default='reference_arm', metavar='NAME|FILE',
                        help='scenario name or YAML / ROS parameter file (default: '
                             '%(default)s)')
    parser.add_argument('--duration', type=float, default=6.5, metavar='S',
                        help='simulated time to run [s] (default: %(default)s: two impacts)')
    parser.add_argument('--real-time-factor', type=float, default=0.0, metavar='X',
                        help='simulated seconds per wall second; 0 = as fast as possible '
                             '(default: %(default)s)')
    parser.add_argument('--payload', type=float, metavar='KG',
                        help='payload at the tip [kg] (arm.payload and payload_mass of the '
                             'controller)')
    parser.add_argument('--cycles', default='locked,free', metavar='LIST',
                        help="linkage state per cycle, e.g. 'locked,free' (default: "
                             "%(default)s); '' leaves it to the scenario")
    parser.add_argument('--no-controller', action='store_true',
                        help='run without the preload controller (arm_sim holds its preload)')
    parser.add_argument('--bag', metavar='DIR', help='record every topic to this rosbag2 '
                                                     'MCAP bag folder (must not exist)')
    parser.add_argument('--report', metavar='FILE.json',
                        help='write the impact reports to a JSON file')
    add_foxglove_argument(parser)
    return parser


def run(argv: Optional[List[str]] = None, prog: str = 'safe-linkage run') -> int:
    """
    Run the suite; return the exit status.

    Parameters
    ----------
    argv
        Command-line arguments (ROS arguments after ``--ros-args`` are passed to rclpy).
    prog
        Program name for the help text.

    Returns
    -------
    int
        0 on success, 2 on a user's mistake.

    """
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(prog).parse_args(remove_ros_args(['x'] + argv)[1:])
    if args.bag and os.path.exists(args.bag):
        print(f'error: bag folder {args.bag!r} exists already; a bag is never overwritten')
        return 2
    if args.duration <= 0 or args.duration > 1e6:
        print(f'error: --duration = {args.duration!r} s is invalid; valid range: (0, 1e6] s')
        return 2
    if not 0 <= args.real_time_factor <= 100:
        print(f'error: --real-time-factor = {args.real_time_factor!r} is invalid; valid range:'
              ' [0, 100]')
        return 2
    try:
        live = foxglove_view(args)
    except SafeLinkageError as exc:
        print(f'error: {exc}')
        return 2
    from safe_linkage.nodes.arm_sim import ArmSim
    from safe_linkage.nodes.impact_monitor import ImpactMonitor
    from safe_linkage.nodes.preload_controller import PreloadController

    # rclpy's handler (installed by init) shuts the context down on SIGINT, then calls this
    # one: no KeyboardInterrupt lands inside a callback, which the events executor would
    # log as FATAL; spin_once then raises ExternalShutdownException as for SIGTERM.
    previous_sigint = signal.getsignal(signal.SIGINT)
    sigint_as_shutdown()
    rclpy.init(args=['bringup'] + argv)
    if interrupted():  # Ctrl-C before rclpy's handler was there
        rclpy.try_shutdown()
    nodes = []
    recorder = None
    recorder_executor = None
    monitor = None
    status = 0
    try:
        if live is not None:
            live.start()
        common = [Parameter('scenario', value=args.scenario)]
        sim_params = common + [Parameter('real_time_factor', value=args.real_time_factor),
                               Parameter('cycle_sequence', value=args.cycles)]
        ctl_params = common + [Parameter('use_sim_time', value=True)]
        if args.payload is not None:
            sim_params.append(Parameter('arm.payload', value=float(args.payload)))
            ctl_params.append(Parameter('payload_mass', value=float(args.payload)))
            ctl_params.append(Parameter('arm.payload', value=float(args.payload)))
        if args.bag:
            from safe_linkage.nodes.bag_recorder import BagRecorder
            recorder = BagRecorder(parameter_overrides=[
                Parameter('bag_path', value=args.bag), Parameter('use_sim_time', value=True)])
            nodes.append(recorder)
        monitor = ImpactMonitor(parameter_overrides=[Parameter('use_sim_time', value=True)])
        nodes.append(monitor)
        if not args.no_controller:
            nodes.append(PreloadController(parameter_overrides=ctl_params))
        executor = _executor()
        for node in nodes:
            if node is not recorder:
                executor.add_node(node)
        if recorder is not None:
            # The recorder's raw subscriptions run on a Python executor of their own, in a
            # thread (the events executor does not take them).
            recorder_executor = SingleThreadedExecutor()
            recorder_executor.add_node(recorder)
            recorder_thread = threading.Thread(target=_spin_until_shutdown,
                                               args=(recorder_executor,), daemon=True)
            recorder_thread.start()
            # Let the recorder see the publishers before the first sample is published.
            time.sleep(0.5)
        sim = ArmSim(parameter_overrides=sim_params)
        nodes.append(sim)
        executor.add_node(sim)
        if recorder is not None:
            # Hold the simulation until the recorder has subscribed to every topic the
            # simulator publishes, so the bag starts with the first sample.
            sim.timer.cancel()
            deadline = time.monotonic() + 10.0
            while time.monotonic() < deadline and not all(
                    p.get_subscription_count() > 0 for p in sim.publishers
                    if p.topic_name != '/rosout'):
                executor.spin_once(timeout_sec=0.05)
            sim.timer.reset()
        while rclpy.ok() and sim.sim.t < args.duration:
            executor.spin_once(timeout_sec=0.1)
        sim.timer.cancel()
        # Let the monitor (and the recorder) take what is still queued: every contact-force
        # sample published, then a little more for the recorder.
        deadline = time.monotonic() + 60.0
        while rclpy.ok() and time.monotonic() < deadline and _seen(monitor) < sim.published:
            executor.spin_once(timeout_sec=0.05)
        deadline = time.monotonic() + 30.0
        wrench = sim.resolve_topic_name(topics.CONTACT_WRENCH)
        while (rclpy.ok() and recorder is not None and time.monotonic() < deadline
               and recorder.recorded(wrench) < sim.published):
            executor.spin_once(timeout_sec=0.05)
        deadline = time.monotonic() + 0.5
        while rclpy.ok() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        for event in monitor.close():
            pass
    except (KeyboardInterrupt, ExternalShutdownException):
        status = 130
    except RuntimeError:
        # SIGINT and SIGTERM shut the context down at once; an rclpy call in flight then
        # fails before KeyboardInterrupt or ExternalShutdownException: that is the shutdown.
        if rclpy.ok():
            raise
    except SafeLinkageError as exc:
        print(f'error: {exc}')
        status = 2
    finally:
        if recorder is not None:
            if recorder_executor is not None:
                recorder_executor.shutdown(timeout_sec=5.0)
            recorder.close()
        reports = list(monitor.recent_reports) if monitor is not None else []
        if live is not None:
            live.close()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
        signal.signal(signal.SIGINT, previous_sigint)
    _print_reports(reports)
    if args.report:
        with open(args.report, 'w', encoding='utf-8') as stream:
            json.dump({'scenario': args.scenario, 'duration_s': args.duration,
                       'payload_kg': args.payload, 'bag': args.bag,
                       'impacts': [dict(r['values'], level=r['level']) for r in reports]},
                      stream, indent=2, default=_jsonable)
            stream.write('\n')
    if args.bag:
        print(f'bag: {args.bag}')
    if args.report:
        print(f'report: {args.report}')
    return status


def _spin_until_shutdown(executor) -> None:
    """Spin ``executor``; the shutdown that SIGINT or SIGTERM starts ends it quietly."""
    try:
        executor.spin()
    except ExternalShutdownException:
        pass
    except RuntimeError:
        if rclpy.ok():
            raise


def _seen(monitor) -> int:
    counts = monitor.detector.force_counts
    return counts.accepted + counts.duplicated + counts.out_of_order + counts.not_finite


def _jsonable(value):
    return str(value)


def _executor():
    """
    Return rclpy's C++ events executor where it exists, else a multi-threaded one.

    At the simulator's message rates it has many times the throughput of the Python ones.
    """
    try:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    except ImportError:
        return MultiThreadedExecutor(num_threads=4)


def _spin_for(executor, seconds: float) -> None:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)


def _print_reports(reports: list) -> None:
    if not reports:
        print('no impact was detected')
        return
    print(f'{len(reports)} impact(s):')
    for r in reports:
        print('  ' + r['line'])


def main(args=None) -> None:
    """Entry point of ``ros2 run safe_linkage bringup``."""
    raise SystemExit(run(sys.argv[1:] if args is None else args, prog='bringup'))


if __name__ == '__main__':
    main()
