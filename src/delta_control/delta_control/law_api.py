"""The interface of a control law, and how the stack finds every installed law.

A law is a class in any installed Python package, a subclass of
:class:`delta_control.laws.ComputedTorqueLaw`, registered under the entry-point group
``delta_control.laws`` (``<name> = <module>:<Class>``). Everything that lists laws
reads this registry: the controller node (``controller_type`` and the ``<law>.<gain>``
parameters with their ranges), the controller core, the offline runner, bringup's
``--controller``, gains files, the documented parameter tables, experiments and their
figures, PSO tuning, the replay tools and the live view. The built-in laws (pd, smc,
fosmc, sta) are registered by delta_control's own ``setup.cfg``; a law in another package
needs no change here (``examples/delta_law_example``; docs/control.md, "Your own law").

What a law declares (class attributes; :class:`delta_control.laws.ComputedTorqueLaw`):

* ``name``: the ``controller_type`` value and the gains' parameter prefix;
* ``gains``: its gains table (:class:`delta_control.gains.Gain` entries: name, default,
  unit, range, description, PSO search bounds);
* ``state_rows``: the (rows, 3) floats it carries between ticks besides the shared
  fractional memory (0: none); reset to zero when the law becomes active, when the
  controller resets, and at a run's start;
* ``memory_order_gain``: the name of its gain that sets the order of the shared fractional
  memory (FOSMC's ``alpha``), or None;
* ``law_output``: its torque as a *law function* with the signature below, run as Python;
* ``compiled_tick`` / ``compiled_period`` (optional): the same law function fused with the
  model and the memory into one compiled call per tick, and into the offline runner's
  compiled period (as :func:`delta_control.kernel.fosmc_tick` and :func:`delta_control.kernel.fosmc_period` do).

The law function's signature (``LAW_SIGNATURE``)::

    law_output(gains, switching, boundary, effort_limit, period, M, C, GF,
               q, qd, q_d, qd_d, qdd_d, frac, dfrac, state, out) -> None

gains (k, 3) float rows; switching an int (``SWITCH_IDS``); boundary (rad/s), effort
limit (N m), period (s) floats; M, C: 9 floats by rows, GF: G + F, 3 floats; q ... qdd_d,
frac (D^alpha e), dfrac (D^(alpha+1) e): (3,) float arrays; state (rows, 3) updated in
place; ``out`` (9, 3): the law writes rows TAU, TAU_RAW, SATURATED, E, EDOT, S, FRAC
(delta_control.tick_core).

A law that fails to import is named at start-up (:func:`load_errors`) and the others load.
"""
from __future__ import annotations

import functools
from importlib import metadata

from .gains import GainError

LAW_GROUP = 'delta_control.laws'
DEFAULT_LAW = 'fosmc'           # the paper's law: what bringup, the node and the offline runner start with
LAW_SIGNATURE = ('gains', 'switching', 'boundary', 'effort_limit', 'period', 'M', 'C', 'GF', 'q', 'qd', 'q_d',
                 'qd_d', 'qdd_d', 'frac', 'dfrac', 'state', 'out')
# the paper's three laws (its study compares them), and the order laws are listed in when nothing
# else decides: the paper's, then the rest by name
PAPER_LAWS = ('pd', 'smc', 'fosmc')
PREFERRED_ORDER = PAPER_LAWS + ('sta',)
# figure colours of laws that do not declare one (matplotlib's tab palette, by position)
PALETTE = ('tab:green', 'tab:blue', 'tab:red', 'tab:purple', 'tab:orange', 'tab:brown', 'tab:pink', 'tab:olive')


class LawLoadError(ImportError):
    """An installed law could not be loaded; the message names it and why."""


@functools.lru_cache(maxsize=1)
def _load() -> tuple[dict, tuple]:
    laws, errors = {}, []
    for ep in metadata.entry_points(group=LAW_GROUP):
        try:
            cls = ep.load()
            name = getattr(cls, 'name', None)
            if name != ep.name:
                raise LawLoadError(f'its class {cls!r} has name {name!r}, not the entry point\'s {ep.name!r}')
            if not isinstance(getattr(cls, 'gains', None), tuple):
                raise LawLoadError('it declares no gains table (a tuple of delta_control.gains.Gain)')
        except Exception as exc:  # noqa: BLE001 - a broken law is named, the others still load
            errors.append(f'control law {ep.name!r} ({ep.value}) did not load: {type(exc).__name__}: {exc}')
            continue
        if ep.name in laws and laws[ep.name] is not cls:
            errors.append(f'control law {ep.name!r} is registered twice ({ep.value}); the first one is used')
            continue
        laws[ep.name] = cls
    order = [n for n in PREFERRED_ORDER if n in laws] + sorted(n for n in laws if n not in PREFERRED_ORDER)
    return {n: laws[n] for n in order}, tuple(errors)


def laws() -> dict:
    """{name: law class} of every installed law, in ``PREFERRED_ORDER`` then by name."""
    return dict(_load()[0])


def law_names() -> tuple[str, ...]:
    return tuple(_load()[0])


def default_gains() -> dict[str, dict]:
    """{law: {gain: default}} of every installed law (a fresh dict: callers may change it)."""
    return {law: {g.name: g.default for g in cls.gains} for law, cls in laws().items()}


def law_class(name: str):
    """The class of law ``name``; ValueError naming the installed ones if there is none."""
    found = _load()[0].get(name)
    if found is None:
        raise GainError(f'unknown controller type {name!r}; valid: {", ".join(law_names())}')
    return found


def load_errors() -> tuple[str, ...]:
    """One line per installed law that did not load (empty when all did)."""
    return _load()[1]


def colour(name: str) -> str:
    """The law's figure colour: its ``colour`` attribute, else one of ``PALETTE`` by position."""
    cls = _load()[0].get(name)
    declared = getattr(cls, 'colour', '') if cls is not None else ''
    if declared:
        return declared
    names = law_names()
    return PALETTE[(names.index(name) if name in names else len(names)) % len(PALETTE)]


def refresh() -> None:
    """Forget the registry (after a law was installed or removed in this process)."""
    _load.cache_clear()
