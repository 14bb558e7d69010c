"""A headless chromium for the live view's test and its screenshot (no ROS import).

Debian's chromium driven by playwright (the Python package drives an installed browser; it does
not download one here). The flags are what chromium needs on this kind of machine: root (no
sandbox), no GPU (software WebGL), and none of its own network traffic.
"""
from __future__ import annotations

import os
import shutil

CHROMIUM_ARGS = ('--no-sandbox', '--disable-gpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
                 '--disable-background-networking', '--disable-component-update', '--disable-sync',
                 '--no-first-run', '--disable-quic')
CHROMIUM_ENV = 'DELTA_CHROMIUM'      # a chromium binary other than the one on PATH


def chromium_path() -> str | None:
    """The chromium to drive: $DELTA_CHROMIUM, else ``chromium`` on PATH; None when there is none
    (or $DELTA_CHROMIUM is not an executable)."""
    path = os.environ.get(CHROMIUM_ENV) or shutil.which('chromium')
    return path if path and os.access(path, os.X_OK) else None


def launch(playwright, timeout_ms: float = 120_000):
    """A headless chromium browser from a ``sync_playwright()`` context."""
    path = chromium_path()
    if path is None:
        raise FileNotFoundError('chromium is not installed (Debian: apt-get install chromium; or set '
                                f'{CHROMIUM_ENV})')
    return playwright.chromium.launch(executable_path=path, args=list(CHROMIUM_ARGS), timeout=timeout_ms)


def wait_for_text(page, text: str, timeout_ms: float = 120_000) -> None:
    """Until the page's text contains ``text``."""
    page.wait_for_function('t => document.body.innerText.includes(t)', arg=text, timeout=timeout_ms)


def robot_pixels(png: bytes):
    """(h, w) bool array: the pixels of a screenshot in the colours of the upper arms or the platform
    (``delta_description.markers.STYLE``; the grid, the rods and the background have neither)."""
    import io

    import numpy as np
    from PIL import Image

    from delta_description.markers import STYLE
    rgb = np.asarray(Image.open(io.BytesIO(png)).convert('RGB'), dtype=int)
    mask = np.zeros(rgb.shape[:2], dtype=bool)
    for part in ('upper_arms', 'platform'):
        mask |= np.abs(rgb - 255 * np.array(STYLE[part][0])).sum(axis=2) < 90     # anti-aliasing blends edges
    return mask


def shot_until(page, clip: dict, ok, what: str, timeout_ms: float = 120_000):
    """Screenshots of ``clip`` until ``ok(robot_pixels(shot))``; that mask. The page's text and its
    WebGL frame update separately, so a drawing is waited for by what it shows."""
    import time
    deadline = time.monotonic() + timeout_ms / 1000
    while True:
        shot = robot_pixels(page.screenshot(clip=clip))
        if ok(shot):
            return shot
        if time.monotonic() > deadline:
            raise TimeoutError(f'the page never showed {what} ({int(shot.sum())} robot pixels)')
