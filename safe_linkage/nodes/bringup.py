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
``bringup`` / ``safe-linkage run``: the whole suite from one command, for users without launch.

``arm_sim``, ``preload_controller`` and ``impact_monitor`` run in this process on rclpy's
events executor, the last two on simulated time. With ``--bag`` the ``bag_recorder`` runs as
a process of its own (the ``bag_recorder`` node, on simulated time), so that recording does
not share this interpreter's lock with the simulation; the simulation waits until it has
subscribed to every topic the simulator publishes, and at the end until the bag holds every
contact sample published. The run ends by itself after ``--duration`` seconds of simulated
time (or on Ctrl-C / SIGTERM, the bag finalised either way) and prints each impact's report.
"""

import argparse
import ctypes
import json
import os
import signal
import subprocess
import sys
import time
from typing import List, Optional

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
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
        print(f'error: bag folder {args.bag!r} exists already; a bag is never overwritten',
              file=sys.stderr)
        return 2
    if args.duration <= 0 or args.duration > 1e6:
        print(f'error: --duration = {args.duration!r} s is invalid; valid range: (0, 1e6] s',
              file=sys.stderr)
        return 2
    if not 0 <= args.real_time_factor <= 100:
        print(f'error: --real-time-factor = {args.real_time_factor!r} is invalid; valid range:'
              ' [0, 100]', file=sys.stderr)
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
            recorder = _start_recorder(args.bag, argv)
        monitor = ImpactMonitor(parameter_overrides=[Parameter('use_sim_time', value=True)])
        nodes.append(monitor)
        if not args.no_controller:
            nodes.append(PreloadController(parameter_overrides=ctl_params))
        executor = _executor()
        for node in nodes:
            executor.add_node(node)
        sim = ArmSim(parameter_overrides=sim_params)
        nodes.append(sim)
        executor.add_node(sim)
        if recorder is not None:
            # Hold the simulation until the recorder has subscribed to every topic the
            # simulator publishes, so the bag starts with the first sample.
            sim.timer.cancel()
            _wait_for_recorder(executor, sim, recorder)
            sim.timer.reset()
        while rclpy.ok() and sim.sim.t < args.duration:
            executor.spin_once(timeout_sec=0.1)
        sim.timer.cancel()
        # Let the monitor (and the recorder) take what is still queued: every contact-force
        # sample published, then a little more for the recorder.
        deadline = time.monotonic() + 60.0
        while rclpy.ok() and time.monotonic() < deadline and _seen(monitor) < sim.published:
            executor.spin_once(timeout_sec=0.05)
        if recorder is not None:
            _wait_for_bag(executor, args.bag, sim.resolve_topic_name(topics.CONTACT_WRENCH),
                          sim.published, recorder)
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
        print(f'error: {exc}', file=sys.stderr)
        status = 2
    finally:
        if recorder is not None and _stop_recorder(recorder) != 0 and not status:
            print(f'error: the recorder ended with status {recorder.returncode}; see its '
                  'log above', file=sys.stderr)
            status = 1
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


def _start_recorder(bag: str, argv: List[str]) -> subprocess.Popen:
    """Start the ``bag_recorder`` node as a process of its own, with the run's ROS arguments."""
    ros_args = argv[argv.index('--ros-args') + 1:] if '--ros-args' in argv else []
    # A session of its own, so a terminal's Ctrl-C reaches this process alone, which then
    # ends the recorder once; should this process die, the kernel sends the recorder SIGINT.
    return subprocess.Popen([sys.executable, '-m', 'safe_linkage.nodes.bag_recorder',
                             '--ros-args', '-p', f'bag_path:={bag}', '-p', 'use_sim_time:=true',
                             *ros_args], start_new_session=True, preexec_fn=_end_with_parent)


def _libc_prctl():
    try:
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):  # not Linux: the parent still ends it in any exit path
        return None


_PRCTL = _libc_prctl()
_PR_SET_PDEATHSIG = 1


def _end_with_parent() -> None:
    """In the child before exec: SIGINT when the parent dies (Linux prctl PR_SET_PDEATHSIG)."""
    # Runs between fork and exec beside the parent's DDS threads: no import, no allocation
    # beyond the call itself.
    if _PRCTL is not None:
        _PRCTL(_PR_SET_PDEATHSIG, signal.SIGINT)


def _recorder_subscribed(sim) -> bool:
    """Return whether a ``bag_recorder`` node subscribes to every topic ``sim`` publishes."""
    for pub in sim.publishers:
        if pub.topic_name == '/rosout':
            continue
        names = {info.node_name for info in sim.get_subscriptions_info_by_topic(pub.topic_name)}
        if 'bag_recorder' not in names:
            return False
    return True


def _wait_for_recorder(executor, sim, recorder: subprocess.Popen,
                       timeout: float = 60.0) -> None:
    """Spin until the recorder has subscribed (discovery takes seconds on a busy machine)."""
    deadline = time.monotonic() + timeout
    while not _recorder_subscribed(sim):
        if recorder.poll() is not None:
            raise SafeLinkageError(f'the recorder ended at start with status '
                                   f'{recorder.returncode}; see its log above')
        if time.monotonic() > deadline:
            raise SafeLinkageError(f"the recorder did not subscribe to the simulator's "
                                   f'topics within {timeout:g} s')
        executor.spin_once(timeout_sec=0.05)


def _recorded(bag: str, topic: str) -> int:
    """Return how many messages of ``topic`` the bag being recorded holds on disk so far."""
    from safe_linkage.bag import open_bag
    try:
        return sum(1 for _ in open_bag(bag).messages([topic]))
    except Exception:  # noqa: B902 - not written yet, or a chunk half-flushed: nothing yet
        return 0


def _wait_for_bag(executor, bag: str, topic: str, count: int, recorder: subprocess.Popen,
                  timeout: float = 60.0) -> None:
    """Spin until the bag holds ``count`` messages of ``topic`` (it flushes every second)."""
    deadline = time.monotonic() + timeout
    next_look = 0.0
    while rclpy.ok() and recorder.poll() is None and time.monotonic() < deadline:
        if time.monotonic() >= next_look:
            if _recorded(bag, topic) >= count:
                return
            next_look = time.monotonic() + 0.5
        executor.spin_once(timeout_sec=0.05)


def _stop_recorder(recorder: subprocess.Popen, timeout: float = 60.0) -> int:
    """End the recorder with SIGINT (it finalises the bag); return its exit status."""
    if recorder.poll() is None:
        recorder.send_signal(signal.SIGINT)
    try:
        return recorder.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        recorder.kill()
        return recorder.wait()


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
