"""Where a report's figures come from: the commit and the date it names beside its command."""
from __future__ import annotations

import datetime
import os
import pathlib
import subprocess


def commit(checkout: str | os.PathLike | None = None) -> str:
    """The short hash of HEAD of ``checkout`` (default: the one holding this package), or 'unknown'
    outside a git checkout (an installed package)."""
    where = pathlib.Path(checkout) if checkout is not None else pathlib.Path(__file__).resolve().parent
    try:
        out = subprocess.run(['git', '-C', str(where), 'rev-parse', '--short', 'HEAD'], capture_output=True,
                             text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired):
        return 'unknown'
    return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else 'unknown'


def stamp(checkout: str | os.PathLike | None = None, cpus: bool = False) -> str:
    """'commit abc1234, 2026-12-18' (and the machine's CPU count when ``cpus``)."""
    text = f'commit {commit(checkout)}, {datetime.date.today().isoformat()}'
    return f'{text}, {os.cpu_count()} CPUs' if cpus else text
