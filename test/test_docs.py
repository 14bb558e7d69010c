"""The documentation site builds as `make docs` builds it, with warnings as errors: every page in a
table of contents, every link to a page and every cross-reference to the code resolving, every
docstring valid reStructuredText; and a broken link or reference would fail it."""
from __future__ import annotations

import subprocess
import sys
import urllib.parse

import pytest
from bs4 import BeautifulSoup
from conftest import REPO

SPHINX = [sys.executable, '-m', 'sphinx', '-W', '--keep-going', '-q', '-b', 'html', '-c', str(REPO / 'docs')]


@pytest.fixture(scope='module')
def built_site(tmp_path_factory):
    """The site built once for this file's tests (xdist's loadfile keeps them on one worker)."""
    out = tmp_path_factory.mktemp('docs') / 'html'
    res = subprocess.run(SPHINX + [str(REPO), str(out)], capture_output=True, text=True, timeout=600)
    return out, res


def test_the_site_builds_without_a_warning_and_renders_the_code(built_site):
    out, res = built_site
    assert res.returncode == 0, res.stderr[-4000:]
    site = out / 'docs'
    assert (out / 'index.html').read_text().count('docs/index.html')
    # the API reference renders the laws' derivations (MathJax) and the generated tables are there
    assert site.joinpath('api/generated/delta_control.html').read_text().count('class="math') > 10
    interface = site.joinpath('ros-interface.html').read_text()
    assert 'watchdog_periods' in interface and '/effort_controller/commands' in interface
    assert 'Changelog for package delta_control' in site.joinpath('changelog.html').read_text()
    assert (out / 'results' / 'verdicts.html').exists()


def test_the_control_laws_render_as_maths_with_the_local_mathjax(built_site):
    """The equations of docs/control.md are MathJax maths, not text with a visible ``^{``, and
    the page loads the MathJax bundled into the site (the build runs and is read offline)."""
    out, res = built_site
    assert res.returncode == 0, res.stderr[-4000:]
    page = out / 'docs' / 'control.html'
    soup = BeautifulSoup(page.read_text(), 'html.parser')
    assert len(soup.select('div.math.notranslate.nohighlight')) >= 3
    assert len(soup.select('span.math.notranslate.nohighlight')) > 10
    mathjax = [s['src'] for s in soup.find_all('script', src=True) if 'mathjax' in s['src'].lower()]
    assert len(mathjax) == 1, mathjax
    src = urllib.parse.urlsplit(mathjax[0])
    assert not src.scheme and not src.netloc, mathjax[0]          # no CDN
    script = (page.parent / src.path).resolve()
    assert script == (out / '_static' / 'mathjax' / 'tex-chtml.js').resolve(), mathjax[0]
    assert script.is_file() and script.stat().st_size > 100_000
    for tag in soup.select('.math, script, style'):
        tag.decompose()
    assert '^{' not in soup.get_text()


def test_a_missing_page_or_a_renamed_function_fails_the_build(tmp_path):
    src = tmp_path / 'src'
    (src / 'docs').mkdir(parents=True)
    (src / 'docs' / 'index.md').write_text('# Broken\n\nSee [the plant](plant_that_moved.md) and\n'
                                           '{py:func}`delta_sim.offline.run_offline_renamed`.\n')
    res = subprocess.run(SPHINX + [str(src), str(tmp_path / 'html')], capture_output=True, text=True, timeout=300)
    assert res.returncode != 0
    assert 'plant_that_moved' in res.stderr and 'run_offline_renamed' in res.stderr, res.stderr[-2000:]
