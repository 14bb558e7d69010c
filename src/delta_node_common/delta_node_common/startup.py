"""What a node process does when the install is incomplete: one line, not a traceback.

No import of rclpy or of another project package at import time: this must work when one of
them is the missing piece.
"""
from __future__ import annotations

import os
import sys

DEBUG_ENV = 'DELTA_DEBUG'
PROJECT_PREFIX = 'delta_'     # every package of this workspace is named delta_*


def debug() -> bool:
    """True when ``DELTA_DEBUG`` asks for full tracebacks."""
    return os.environ.get(DEBUG_ENV, '') not in ('', '0')


def install_problem(exc: BaseException) -> str | None:
    """One line for an exception that means "not installed", else None."""
    if isinstance(exc, FileNotFoundError) and getattr(exc, 'missing_install', False):
        return str(exc)         # delta_description.resources.MissingInstallError
    if isinstance(exc, ModuleNotFoundError) and exc.name:
        top = exc.name.split('.')[0]
        if top.startswith(PROJECT_PREFIX):
            import importlib.util
            if importlib.util.find_spec(top) is not None:
                return None     # the package is there and lacks a module: a bug, show the traceback
            try:
                from delta_description.resources import how_to_install
            except ImportError:     # delta_description is the package that is missing
                return (f'package {top!r} is not installed: build the workspace with `colcon build` and '
                        f'`source install/setup.bash`, or run `make env` in the project')
            return f'package {top!r} is not installed: ' + how_to_install(top)
        return f'Python module {exc.name!r} is not installed (see the package.xml of this node\'s package)'
    return None


def report_install_problem(name: str, exc: BaseException) -> bool:
    """Print the one line for a "not installed" exception; False (nothing printed) for any other."""
    line = install_problem(exc)
    if line is not None:
        print(f'{name}: cannot start: {line}', file=sys.stderr)
    return line is not None


def _excepthook(kind, exc, tb, _previous=sys.excepthook):
    if install_problem(exc) is None or debug():
        _previous(kind, exc, tb)
    report_install_problem(os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else 'delta', exc)


def install_hook() -> None:
    """Make an uncaught "not installed" error print one line instead of a traceback."""
    if sys.excepthook is not _excepthook:
        sys.excepthook = _excepthook
