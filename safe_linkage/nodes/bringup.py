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
time, or on Ctrl-C / SIGTERM (exit status 130), when an impact under way is reported as cut
short (truncated), as the monitor node does; the bag is finalised either way. It prints each
impact's report, and errors on stderr.
"""

import argparse
import ctypes
import math
import os
import signal
import subprocess
import sys
import time
from typing import Callable, List, Optional, Tuple

import rclpy
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args
from safe_linkage import names
from safe_linkage.core.errors import SafeLinkageError
from safe_linkage.core.export import write_json
from safe_linkage.nodes import topics
from safe_linkage.nodes.foxglove_live import add_foxglove_argument, foxglove_view
from safe_linkage.nodes.runner import events_executor, shutting_down_ok
from safe_linkage.nodes.signals import interrupted, stop_signals_noted

__all__ = ['build_parser', 'run', 'main']


def build_parser(prog: str = 'safe-linkage run') -> argparse.ArgumentParser:
    """Return the argument parser of ``safe-linkage run`` / ``ros2 run safe_linkage bringup``."""
    parser = argparse.ArgumentParser(
        prog=prog, description='Run the simulated arm, the preload controller and the impact '
                               'monitor in one process, and with --bag the recorder in a '
                               'process of its own.')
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
        0 on success, 2 on a user's mistake, 130 when stopped by SIGINT or SIGTERM, 1 when
        the recorder failed.

    """
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(prog).parse_args(remove_ros_args(['x'] + argv)[1:])
    try:
        _check_arguments(args)
        live = foxglove_view(args)
    except SafeLinkageError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    # SIGINT and SIGTERM are only noted, as for a node with a last word (runner.run_node):
    # the context stays valid after a stop, so the monitor can still report the impact
    # under way as cut short, and the recorder can still record it, before the nodes go.
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    stop_signals_noted()
    rclpy.init(args=['bringup'] + argv, signal_handler_options=SignalHandlerOptions.NO)
    suite = _Suite(live)
    status = 0
    try:
        with shutting_down_ok():
            _start(suite, args, argv)
            _simulate(suite, args)
    except SafeLinkageError as exc:
        print(f'error: {exc}', file=sys.stderr)
        status = 2
    finally:
        if interrupted() and not status:
            status = 130
        try:
            recorder_status = _stop(suite)
        finally:
            rclpy.try_shutdown()
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    if recorder_status and not status:
        print(f'error: the recorder ended with status {recorder_status}; see its log above',
              file=sys.stderr)
        status = 1
    if status == 2 and not suite.reports:
        return status  # refused before anything was simulated: the error line says why
    _print_reports(suite.reports)
    if args.report:
        _write_report(args, suite.reports)
    if args.bag:
        print(f'bag: {args.bag}')
    if args.report:
        print(f'report: {args.report}')
    return status


class _Suite:
    """What a run has started, so that whatever happened it is all ended."""

    def __init__(self, live) -> None:
        self.live = live
        self.nodes: list = []
        self.executor = None
        self.recorder: Optional[subprocess.Popen] = None
        self.monitor = None
        self.sim = None
        self.reports: List[dict] = []


def _check_arguments(args: argparse.Namespace) -> None:
    """Refuse what cannot run, naming the option, its unit, the value and the valid range."""
    if args.bag and os.path.exists(args.bag):
        raise SafeLinkageError(f'bag folder {args.bag!r} exists already; a bag is never '
                               'overwritten')
    if args.duration <= 0 or args.duration > 1e6:
        raise SafeLinkageError(f'--duration = {args.duration!r} s is invalid; valid range: '
                               '(0, 1e6] s')
    if not 0 <= args.real_time_factor <= 100:
        raise SafeLinkageError(f'--real-time-factor = {args.real_time_factor!r} is invalid; '
                               'valid range: [0, 100]')


def _node_parameters(args: argparse.Namespace) -> Tuple[list, list]:
    """Return the parameters of ``arm_sim`` and of ``preload_controller`` for this run."""
    common = [Parameter('scenario', value=args.scenario)]
    sim = common + [Parameter('real_time_factor', value=args.real_time_factor),
                    Parameter('cycle_sequence', value=args.cycles)]
    controller = common + [Parameter('use_sim_time', value=True)]
    if args.payload is not None:
        sim.append(Parameter('arm.payload', value=float(args.payload)))
        controller.append(Parameter('payload_mass', value=float(args.payload)))
        controller.append(Parameter('arm.payload', value=float(args.payload)))
    return sim, controller


def _start(suite: _Suite, args: argparse.Namespace, argv: List[str]) -> None:
    """Start the live view, the recorder and the nodes; the simulation waits for the bag."""
    from safe_linkage.nodes.arm_sim import ArmSim
    from safe_linkage.nodes.impact_monitor import ImpactMonitor
    from safe_linkage.nodes.preload_controller import PreloadController

    if interrupted():  # Ctrl-C before anything started
        return
    sim_params, ctl_params = _node_parameters(args)
    if args.bag:
        suite.recorder = _start_recorder(args.bag, argv)
    suite.executor = events_executor()
    suite.monitor = ImpactMonitor(parameter_overrides=[Parameter('use_sim_time', value=True)])
    _add(suite, suite.monitor)
    if not args.no_controller:
        _add(suite, PreloadController(parameter_overrides=ctl_params))
    suite.sim = ArmSim(parameter_overrides=sim_params)
    _add(suite, suite.sim)
    if suite.live is not None:
        suite.live.start()  # after the nodes: the channels of their topics come first
    if suite.recorder is not None:
        # Hold the simulation until the recorder has subscribed to every topic the
        # simulator publishes, so the bag starts with the first sample.
        suite.sim.timer.cancel()
        _wait_for_recorder(suite.executor, suite.sim, suite.recorder)
        suite.sim.timer.reset()


def _add(suite: _Suite, node) -> None:
    suite.nodes.append(node)
    suite.executor.add_node(node)


def _simulate(suite: _Suite, args: argparse.Namespace) -> None:
    """Run to ``--duration`` of simulated time, then let the monitor and the bag catch up."""
    sim, monitor, executor = suite.sim, suite.monitor, suite.executor
    if sim is None:
        return
    _spin_until(executor, lambda: sim.sim.t >= args.duration, step=0.1)
    sim.timer.cancel()
    if interrupted():
        return  # _stop reports the impact under way as cut short
    # Let the monitor (and the recorder) take what is still queued: every contact-force
    # sample published, then a little more for the recorder.
    _spin_until(executor, lambda: _seen(monitor) >= sim.published, timeout=60.0)
    if suite.recorder is not None:
        short = _wait_for_bag(executor, args.bag, _expected_in_bag(sim), suite.recorder)
        if short:
            print('warning: the bag is short of what arm_sim published (recorded of '
                  'published): ' + ', '.join(f'{t} {got} of {n}' for t, (got, n) in
                                             sorted(short.items())), file=sys.stderr)
    _spin_until(executor, lambda: False, timeout=0.5)
    monitor.close()


def _stop(suite: _Suite) -> int:
    """
    End what the run started; return the recorder's exit status (0 without one).

    The monitor first: an impact still open is reported (cut short if in contact) while
    the recorder still records; then the recorder finalises its bag.
    """
    status = 0
    monitor = suite.monitor
    try:
        if monitor is not None and interrupted():
            with shutting_down_ok(monitor):
                monitor.stop()   # as the monitor node does on a stop
        if suite.recorder is not None:
            status = _stop_recorder(suite.recorder)
    finally:
        suite.reports = list(monitor.recent_reports) if monitor is not None else []
        if suite.live is not None:
            suite.live.close()
        for node in suite.nodes:
            node.destroy_node()
    return status


def _spin_until(executor, done: Callable[[], bool], timeout: float = math.inf,
                step: float = 0.05) -> bool:
    """
    Spin until ``done()``, a stop (SIGINT, SIGTERM) or ``timeout`` [s, wall clock].

    Returns
    -------
    bool
        Whether ``done()`` came true.

    """
    deadline = time.monotonic() + timeout
    while rclpy.ok() and not interrupted():
        if done():
            return True
        if time.monotonic() >= deadline:
            return False
        executor.spin_once(timeout_sec=step)
    return False


def _write_report(args: argparse.Namespace, reports: List[dict]) -> None:
    # Strict JSON: a NaN (HIC not measured, a context unknown) or an infinite threshold (a
    # locked linkage) is null, as in analyze --json.
    impacts = [dict(r['values'], level=r['level']) for r in reports]
    write_json({'scenario': args.scenario, 'duration_s': args.duration,
                'payload_kg': args.payload, 'bag': args.bag, 'impacts': impacts}, args.report)


def _start_recorder(bag: str, argv: List[str]) -> subprocess.Popen:
    """Start the ``bag_recorder`` node as a process of its own, with the run's ROS arguments."""
    ros_args = argv[argv.index('--ros-args') + 1:] if '--ros-args' in argv else []
    # A session of its own, so a terminal's Ctrl-C reaches this process alone, which then
    # ends the recorder once; should this process die, the kernel sends the recorder SIGINT.
    return subprocess.Popen([sys.executable, '-m', 'safe_linkage.entry_points',
                             'bag_recorder', '--ros-args', '-p', f'bag_path:={bag}', '-p',
                             'use_sim_time:=true', *ros_args],
                            start_new_session=True, preexec_fn=_end_with_parent)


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
    """
    Return whether ``bag_recorder`` subscribes to every topic ``sim`` publishes, matched.

    Matched, not only seen in the graph: discovery is asymmetric, and a sample published
    before the recorder's reader has matched the simulator's writer is lost.
    """
    topics = [pub.topic_name for pub in sim.publishers if pub.topic_name != names.ROSOUT]
    return not sim.waiting_for([names.BAG_RECORDER], topics)


def _wait_for_recorder(executor, sim, recorder: subprocess.Popen,
                       timeout: float = 60.0) -> None:
    """Spin until the recorder has subscribed (discovery takes seconds on a busy machine)."""
    def ended() -> bool:
        return recorder.poll() is not None

    if _spin_until(executor, lambda: _recorder_subscribed(sim) or ended(), timeout):
        if not _recorder_subscribed(sim):
            raise SafeLinkageError(f'the recorder ended at start with status '
                                   f'{recorder.returncode}; see its log above')
    elif rclpy.ok() and not interrupted():
        raise SafeLinkageError(f"the recorder did not subscribe to the simulator's "
                               f'topics within {timeout:g} s')


def _expected_in_bag(sim) -> dict:
    """
    Return ``{topic: count}`` the bag must hold of what ``sim`` published, before it stops.

    Every topic only the simulator publishes, and that is not latched: a latched topic's
    values published before the recorder subscribed reach it as the last one alone.
    """
    latched = {sim.resolve_topic_name(name) for name, (_, qos) in topics.OFFERED.items()
               if qos.durability == topics.STATE_QOS.durability}
    shared = {names.DIAGNOSTICS, names.PARAMETER_EVENTS, names.ROSOUT}
    return {topic: n for topic, n in sim.counts.items()
            if topic.startswith('/') and topic not in latched | shared}


def _recorded(bag: str) -> dict:
    """Return ``{topic: count}`` of what the bag being recorded holds on disk so far."""
    from safe_linkage.bag import open_bag
    counts: dict = {}
    try:
        for message in open_bag(bag).messages():
            counts[message.topic] = counts.get(message.topic, 0) + 1
    except Exception:  # noqa: B902 - not written yet, or a chunk half-flushed: nothing yet
        return {}
    return counts


def _wait_for_bag(executor, bag: str, counts: dict, recorder: subprocess.Popen,
                  timeout: float = 60.0) -> dict:
    """
    Spin until the bag holds ``counts[topic]`` messages of every topic (it flushes each second).

    The recorder takes its topics in no order across them: all of one may be in while the
    last samples of another are still on their way. Returns what is still short after
    ``timeout`` [s] (``{topic: (recorded, published)}``), or ``{}``.
    """
    next_look = [0.0]
    short: dict = {}

    def done() -> bool:
        if recorder.poll() is not None:
            return True   # it ended: _stop reports its status
        if time.monotonic() < next_look[0]:
            return False
        next_look[0] = time.monotonic() + 0.5   # reading the bag so far costs; not too often
        held = _recorded(bag)
        short.clear()
        short.update({topic: (held.get(topic, 0), n) for topic, n in counts.items()
                      if held.get(topic, 0) < n})
        return not short

    if _spin_until(executor, done, timeout) or recorder.poll() is not None:
        return {}
    return dict(short) if rclpy.ok() and not interrupted() else {}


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
