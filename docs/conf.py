"""Sphinx configuration of the documentation site (``make docs``).

The source folder is the repository itself, restricted to ``docs/`` and ``results/``, so the
pages and the result files render as they are in the tree and their links to each other
resolve; the API reference is generated from the docstrings (autodoc), the parameter tables
from the nodes' own tables (scripts/parameter_tables.py).

Why Sphinx with MyST (and not MkDocs with mkdocstrings): the docstrings carry the derivations in
reStructuredText with maths, which autodoc renders as written, and cross-references to the code
are checked (``nitpicky``), while the pages stay Markdown that reads well on a forge too. furo is
a clean, maintained theme. External links are not checked: the build runs offline.
"""
import datetime
import pathlib
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[1]
# the API reference: one page per package, every module of it in turn (written here, at each build,
# so that a new module is documented without a list to keep)
API_PACKAGES = ('delta_description', 'delta_control', 'delta_sim', 'delta_hardware', 'delta_ident', 'delta_node_common', 'delta_viz',
                'delta_bringup', 'delta_experiments')


def write_api_pages(out: pathlib.Path = ROOT / 'docs' / 'api' / 'generated') -> None:
    import importlib
    import pkgutil
    out.mkdir(parents=True, exist_ok=True)
    for package in API_PACKAGES:
        modules = sorted(m.name for m in pkgutil.iter_modules(importlib.import_module(package).__path__))
        lines = [package, '=' * len(package), '', f'.. automodule:: {package}', '   :no-members:', '']
        for name in modules:
            full = f'{package}.{name}'
            lines += [f'``{full}``', '-' * (len(full) + 4), '', f'.. automodule:: {full}', '']
        text = '\n'.join(lines)
        page = out / f'{package}.rst'
        if not page.exists() or page.read_text() != text:      # unchanged pages stay unread
            page.write_text(text)


write_api_pages()

project = 'Delta robot control stack'
author = 'the delta_control contributors'
copyright = f'{datetime.date.today().year}, {author}'
try:
    release = subprocess.run(['git', 'describe', '--always', '--dirty'], cwd=ROOT, capture_output=True,
                             text=True, check=True).stdout.strip()
except (OSError, subprocess.CalledProcessError):
    release = 'unknown'

extensions = [
    'myst_parser',
    'sphinx.ext.autodoc',
    'sphinx.ext.mathjax',
    'sphinx.ext.napoleon',
    'sphinx-mathjax-offline',   # MathJax 3 bundled into _static (mathjax_path): the site renders maths offline
]

root_doc = 'docs/index'
include_patterns = ['docs/**.md', 'docs/api/**.rst', 'results/**.md']
# the source is the repository's root: prune every folder that holds no page, or Sphinx walks
# the whole venv looking for them
exclude_patterns = ['docs/_root/**', '.*', 'build', 'src', 'test', 'benchmarks', 'scripts', 'examples']
source_suffix = {'.rst': 'restructuredtext', '.md': 'markdown'}

myst_enable_extensions = ['dollarmath', 'amsmath', 'deflist', 'colon_fence']
myst_heading_anchors = 3
# result files are generated tables; their first heading may be of any level
suppress_warnings = ['myst.header']

# a package's page documents what its modules define, not its re-exports (one target per name)
autodoc_default_options = {'members': True, 'undoc-members': False, 'show-inheritance': True,
                           'ignore-module-all': True}
autodoc_member_order = 'bysource'
autodoc_typehints = 'description'
napoleon_google_docstring = False
napoleon_numpy_docstring = True

# every cross-reference must resolve (a renamed function fails the build), except into other
# projects' APIs, which this site does not link (no intersphinx: the build runs offline)
nitpicky = True
nitpick_ignore_regex = [(r'py:class', r'PPoly'),   # scipy's, as annotated
                        (r'py:.*', r'(numpy|np|pathlib|rclpy|subprocess|concurrent|os|random|argparse|typing|'
                                   r'collections|threading|io|enum|dataclasses|'
                                   r'[a-z_]+_msgs|builtin_interfaces|rosgraph_msgs|mujoco|pybullet|toppra|scipy|viser|'
                                   r'rosbags|hypothesis|distributed|numba|can|canopen)(\..*)?')]

html_theme = 'furo'
html_title = f'Delta robot control stack ({release})'
html_static_path = []
# the output folder's own index.html leads to the site's first page (docs/index.html)
html_extra_path = ['_root']
