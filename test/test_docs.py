"""The documentation site builds as `make docs` builds it, with warnings as errors: every page in a
table of contents, every link to a page and every cross-reference to the code resolving, every
docstring valid reStructuredText; and a broken link or reference would fail it."""
from __future__ import annotations

import subprocess
import sys

from conftest import REPO

SPHINX = [sys.executable, '-m', 'sphinx', '-W', '--keep-going', '-q', '-b', 'html', '-c', str(REPO / 'docs')]


def test_the_site_builds_without_a_warning_and_renders_the_code(tmp_path):
    out = tmp_path / 'html'
    res = subprocess.run(SPHINX + [str(REPO), str(out)], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-4000:]
    site = out / 'docs'
    assert (out / 'index.html').read_text().count('docs/index.html')
    # the API reference renders the laws' derivations (MathJax) and the generated tables are there
    assert site.joinpath('api/generated/delta_control.html').read_text().count('class="math') > 10
    interface = site.joinpath('ros-interface.html').read_text()
    assert 'watchdog_periods' in interface and '/effort_controller/commands' in interface
    assert 'Changelog for package delta_control' in site.joinpath('changelog.html').read_text()
    assert (out / 'results' / 'verdicts.html').exists()


def test_a_missing_page_or_a_renamed_function_fails_the_build(tmp_path):
    src = tmp_path / 'src'
    (src / 'docs').mkdir(parents=True)
    (src / 'docs' / 'index.md').write_text('# Broken\n\nSee [the plant](plant_that_moved.md) and\n'
                                           '{py:func}`delta_sim.offline.run_offline_renamed`.\n')
    res = subprocess.run(SPHINX + [str(src), str(tmp_path / 'html')], capture_output=True, text=True, timeout=300)
    assert res.returncode != 0
    assert 'plant_that_moved' in res.stderr and 'run_offline_renamed' in res.stderr, res.stderr[-2000:]
