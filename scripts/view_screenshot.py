#!/usr/bin/env python3
"""A screenshot of the live view (bringup.py --view) after a run, for the documentation (getting started).

    scripts/view_screenshot.py OUT.png [--duration S] [--controller fosmc] [--trajectory 1]

Runs the stack headless with the live view on a free port, opens the page in Debian's
chromium (delta_viz.browser), waits until the run has ended and the robot is drawn, saves the
page, stops bringup. Exit statuses: delta_description.exit_codes.
"""
import argparse
import pathlib
import signal
import subprocess
import sys

from delta_bringup.bringup import announced_view
from delta_control.law_api import DEFAULT_LAW, law_names
from delta_description import exit_codes
from delta_viz.browser import CHROMIUM_ENV, chromium_path, launch, shot_until, wait_for_text

REPO = pathlib.Path(__file__).resolve().parents[1]
VIEWPORT = {'width': 1200, 'height': 760}
SCENE = {'x': 0, 'y': 160, 'width': 800, 'height': 560}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('out', help='PNG file to write')
    ap.add_argument('--duration', type=float, default=10.0, help='s of sim time')
    ap.add_argument('--controller', default=DEFAULT_LAW, choices=law_names())
    ap.add_argument('--trajectory', default='1')
    args = ap.parse_args(argv)
    if chromium_path() is None:       # before starting the stack
        print(f'view_screenshot: chromium is not installed (Debian: apt-get install chromium; or set {CHROMIUM_ENV})',
              file=sys.stderr)
        return exit_codes.ERROR
    from playwright.sync_api import sync_playwright
    cmd = [sys.executable, str(REPO / 'scripts' / 'bringup.py'), '--duration', str(args.duration), '--view',
           '--view-port', '0', '--controller', args.controller, '--trajectory', args.trajectory]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        url = announced_view(proc.stderr)
        if url is None:
            print('view_screenshot: bringup ended before the run did', file=sys.stderr)
            return exit_codes.NODE_FAILED
        with sync_playwright() as pw:
            browser = launch(pw)
            page = browser.new_page(viewport=VIEWPORT)
            page.goto(url)
            wait_for_text(page, 'run ended')
            shot_until(page, SCENE, lambda shot: shot.sum() > 400, 'the robot')
            page.screenshot(path=args.out)
            browser.close()
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        print(f'view_screenshot: wrote {args.out}')
        return exit_codes.OK
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


if __name__ == '__main__':
    sys.exit(main())
