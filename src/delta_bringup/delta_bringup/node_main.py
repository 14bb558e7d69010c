"""The ``main()`` every node of the stack shares: init, spin, clean shutdown, exit status.

Spins with :func:`delta_bringup.fast_spin.spin_fast` (one reused wait set;
services through a SingleThreadedExecutor), which costs a fraction of
``rclpy.spin`` per message. (rclpy's experimental EventsExecutor of these
wheels was tried: nodes spinning with it busy-looped and were not discovered
by their peers.)
A ``SystemExit`` raised in a callback ends the node with that status; any
other exception is printed as one clear line and gives status 1.
"""
from __future__ import annotations

import gc
import os
import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException

from delta_bringup.fast_spin import spin_fast
from delta_bringup.processes import use_middleware_defaults


def run_node(factory: Callable[[], 'rclpy.node.Node'], name: str, args=None,
             on_close: Callable[['rclpy.node.Node'], None] | None = None,
             spin: Callable[['rclpy.node.Node'], None] | None = None, own_signals: bool = False) -> int:
    """Create the node, spin it (``spin_fast`` or ``spin(node)``), close, return the exit status.

    ``own_signals=True`` leaves SIGINT/SIGTERM to the caller's ``spin`` (rclpy's handlers would
    shut the context down at once, before the node could finish its work).
    """
    use_middleware_defaults()
    if own_signals:
        from rclpy.signals import SignalHandlerOptions
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    else:
        rclpy.init(args=args)
    node = None
    status = 0
    try:
        node = factory()
        # everything built so far lives for the whole run: keep it out of the cyclic GC's scans,
        # so that a full collection in the 1 kHz loop stays short
        gc.collect()
        gc.freeze()
        spin = spin or spin_fast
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
    except Exception as exc:  # noqa: BLE001 - one clear line, non-zero exit
        print(f'{name}: {type(exc).__name__}: {exc}', file=sys.stderr)
        status = 1
    finally:
        if node is not None:
            if on_close is not None:
                on_close(node)
            node.destroy_node()
        rclpy.try_shutdown()
    return status
