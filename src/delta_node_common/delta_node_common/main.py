"""The ``main()`` every node of the stack shares: init, spin, clean shutdown, exit status.

Spins with :func:`delta_node_common.fast_spin.spin_fast` (one reused wait set;
services through a SingleThreadedExecutor), which costs a fraction of
``rclpy.spin`` per message. (rclpy's experimental EventsExecutor of these
wheels was tried: nodes spinning with it busy-looped and were not discovered
by their peers.)
A managed node (:class:`delta_node_common.managed.ManagedNode`) with ``autostart``
goes through configure and activate before the spin, and through deactivate and
shutdown after it (also on SIGINT/SIGTERM).
A ``SystemExit`` raised in a callback ends the node with that status; any
other exception is printed as one clear line and gives status 1.

A missing or broken install (a package of the stack not built, a data file not
installed) ends the process with one line that names what is missing and how to
build it, also when it is found while the node's module is still importing
(:mod:`delta_node_common.startup`, installed when this package is imported, so node
modules import it first).
``DELTA_DEBUG=1`` in the environment prints the full traceback as well.
"""
from __future__ import annotations

import gc
import os
import signal
import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from delta_description import exit_codes

from delta_node_common.fast_spin import spin_fast
from delta_node_common.managed import ManagedNode
from delta_node_common.realtime import enable_realtime, leave_realtime
from delta_node_common.middleware import use_middleware_defaults
from delta_node_common.parameters import ParameterError
from delta_node_common.startup import DEBUG_ENV, debug, report_install_problem


_signalled = False      # a SIGINT/SIGTERM arrived: the node is stopping on request


def _interrupt(signum, _frame):
    """SIGINT/SIGTERM: leave the spin loop. The signals stay armed until the teardown starts: an
    interrupt swallowed on its way (inside a lifecycle transition called from rclpy's C++) must not
    leave a node that ignores every later stop request."""
    global _signalled
    _signalled = True
    raise KeyboardInterrupt


def _ignore_signals() -> None:
    """The teardown has started: a second signal must not interrupt it."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)


def run_node(factory: Callable[[], 'rclpy.node.Node'], name: str, args=None,
             on_close: Callable[['rclpy.node.Node'], None] | None = None,
             spin: Callable[['rclpy.node.Node'], None] | None = None, own_signals: bool = False) -> int:
    """Create the node, spin it (``spin_fast`` or ``spin(node)``), close, return the exit status.

    ``own_signals=True`` leaves SIGINT/SIGTERM to the caller's ``spin`` (the recorder drains its
    queues first); otherwise either signal ends the spin loop and the node closes cleanly.
    """
    use_middleware_defaults()
    # rclpy's own handlers would shut the context down from the signal handler, possibly while the
    # main thread is inside the middleware (a rare segfault at Ctrl-C, seen under load); here a
    # signal ends the spin loop in the main thread (within spin_fast's 0.1 s wait) and the node is
    # torn down in order.
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    if not own_signals:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, _interrupt)
    node = None
    status = 0
    try:
        node = factory()
        if isinstance(node, ManagedNode) and node.autostart:
            node.bring_up()     # started alone: unconfigured -> inactive -> active by itself
        if _signalled:          # a stop request came during start-up and was swallowed there
            raise KeyboardInterrupt
        # everything built so far lives for the whole run: keep it out of the cyclic GC's scans,
        # so that a full collection in the 1 kHz loop stays short (tens of ms: before FIFO)
        gc.collect()
        gc.freeze()
        priority = getattr(node, 'rt_priority', 0)
        if priority:
            # this thread runs the loop and the middleware's threads exist already: all get the priority
            applied, line = enable_realtime(priority)
            (node.get_logger().info if applied else node.get_logger().warn)(line)
        spin = spin or spin_fast
        if isinstance(node, ManagedNode):
            node.loop_started()
        profile_dir = os.environ.get('DELTA_PROFILE_DIR')
        if profile_dir:     # developer aid: a cProfile dump per node, <dir>/<node>.prof
            import cProfile
            profiler = cProfile.Profile()
            try:
                profiler.runcall(spin, node)
            finally:
                profiler.dump_stats(os.path.join(profile_dir, f'{name}.prof'))
        else:
            spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except SystemExit as exc:
        status = int(exc.code or 0)
    except ParameterError as exc:       # a start-up value: one line naming it and what is allowed
        print(f'{name}: bad parameter: {exc}', file=sys.stderr)
        status = exit_codes.BAD_PARAMETER
    except RuntimeError as exc:
        if not _signalled:
            status = _report(name, exc)
        # else: the KeyboardInterrupt of a stop request, raised while rclpy's C++ was calling into
        # Python, comes back re-wrapped by pybind11 ("Unable to convert call argument"): the
        # requested stop, not a failure (seen at Ctrl-C under load)
    except Exception as exc:  # noqa: BLE001 - one clear line, non-zero exit
        status = _report(name, exc)
    finally:
        if not own_signals:
            _ignore_signals()
        if isinstance(node, ManagedNode) and node.loop_audit is not None:
            node.loop_audit.disarm()        # the spin is over: what follows is the way out, not the loop
        leave_realtime()
        if node is not None:
            if isinstance(node, ManagedNode):
                _shut_down(node)
                try:
                    node.close_log()
                except Exception as exc:  # noqa: BLE001 - on the way out; say it, do not mask the status
                    print(f'{name}: closing the log failed: {type(exc).__name__}: {exc}', file=sys.stderr)
            if on_close is not None:
                on_close(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return status


def _shut_down(node) -> None:
    """The lifecycle's way out (deactivate: the safe output; then shutdown), best effort: the
    process is ending either way."""
    try:
        node.shut_down()
    except Exception as exc:  # noqa: BLE001 - already on the way out; say it, do not mask the status
        print(f'{node.get_name()}: shutdown transition failed: {type(exc).__name__}: {exc}', file=sys.stderr)


def _report(name: str, exc: Exception) -> int:
    """One clear line for an unexpected error (the traceback too with DELTA_DEBUG=1); its status."""
    if debug():
        import traceback
        traceback.print_exc()
    if not report_install_problem(name, exc):
        print(f'{name}: {type(exc).__name__}: {exc} (set {DEBUG_ENV}=1 for the traceback)', file=sys.stderr)
    return exit_codes.ERROR
