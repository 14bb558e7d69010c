"""The gains of each control law, written once: name, default, unit, allowed values.

Every other place reads this table: the laws' constructor defaults and checks
(:mod:`.laws`), the controller core's defaults, the controller node's ROS
parameters (``<law>.<gain>``, e.g. ``fosmc.alpha``, with their ranges), gains
files (``gains: {<law>: {<gain>: value}}``) and the README's parameter table.
Defaults are the paper's Table 2 where it gives one (PD K_p, K_d; SMC lambda;
FOSMC K_p, alpha); K_s, eta and the boundary layer are this project's choice.

One name per gain everywhere. ``kp`` is the paper's name in both PD and FOSMC,
but not the same quantity: PD's K_p multiplies e in the acceleration (1/s^2),
FOSMC's K_p is a surface gain like SMC's lambda (1/s); each entry states its unit.
"""
from __future__ import annotations

import dataclasses

import numpy as np

SWITCHING = ('sign', 'sat', 'tanh')


class GainError(ValueError):
    """A gain is negative, non-finite, out of its range, or an option is unknown; the message says which."""


@dataclasses.dataclass(frozen=True)
class Gain:
    """One gain of one law. Numbers: ``low`` < value (``open_low``) or <= value, and value < ``high``
    (``open_high``); per-joint gains are (3,) arrays or scalars. Options: one of ``choices``."""

    name: str
    default: float | str
    unit: str
    description: str
    low: float | None = 0.0
    open_low: bool = False
    high: float | None = None
    open_high: bool = False
    choices: tuple[str, ...] = ()

    def allowed(self) -> str:
        if self.choices:
            return 'one of: ' + ', '.join(self.choices)
        lo = '-inf' if self.low is None else f'{self.low:g}'
        hi = 'inf' if self.high is None else f'{self.high:g}'
        return f'{"(" if self.open_low else "["}{lo}, {hi}{")" if self.open_high else "]"}'

    def check(self, value, law: str = ''):
        """The value as the law uses it ((3,) float array, or the option); GainError if not allowed."""
        where = f'{law} gain {self.name}' if law else self.name
        if self.choices:
            if value not in self.choices:
                raise GainError(f'{where} = {value!r}: must be {self.allowed()}')
            return value
        try:
            arr = np.broadcast_to(np.asarray(value, dtype=float), (3,)).copy()
        except (TypeError, ValueError):
            raise GainError(f'{where} = {value!r}: must be a number or 3 numbers') from None
        bad = (not np.all(np.isfinite(arr))
               or (self.low is not None and np.any(arr < self.low if not self.open_low else arr <= self.low))
               or (self.high is not None and np.any(arr > self.high if not self.open_high else arr >= self.high)))
        if bad:
            unit = f' {self.unit}' if self.unit else ''
            raise GainError(f'{where} = {value!r}: must be in {self.allowed()}{unit}')
        return arr


_KS = Gain('ks', 1.0, 'N m s/rad', 'surface feedback K_s')
_ETA = Gain('eta', 0.2, 'N m', 'switching gain eta')
_SWITCHING = Gain('switching', 'sat', '', 'switching function sw(s)', low=None, choices=SWITCHING)
_BOUNDARY = Gain('boundary', 0.02, 'rad/s', 'boundary layer phi of sat and tanh', open_low=True)

GAINS: dict[str, tuple[Gain, ...]] = {
    'pd': (Gain('kp', 81.6718, '1/s^2', 'position gain K_p (Table 2)'),
           Gain('kd', 27.2603, '1/s', 'velocity gain K_d (Table 2)', open_low=True)),
    'smc': (Gain('lam', 10.3064, '1/s', 'surface gain lambda: s = edot + lambda e (Table 2)', open_low=True),
            _KS, _ETA, _SWITCHING, _BOUNDARY),
    'fosmc': (Gain('kp', 68.2263, '1/s', 'surface gain K_p: s = edot + D^alpha e + K_p e (Table 2)', open_low=True),
              Gain('alpha', 0.2327, '', 'fractional order alpha of D^alpha e (Table 2)', open_low=True, high=1.0,
                   open_high=True),
              _KS, _ETA, _SWITCHING, _BOUNDARY),
}
DEFAULT_GAINS: dict[str, dict] = {law: {g.name: g.default for g in gains} for law, gains in GAINS.items()}


def gain(law: str, name: str) -> Gain:
    """The table entry of one gain; GainError for an unknown law or gain."""
    if law not in GAINS:
        raise GainError(f'unknown controller type {law!r}; valid: {", ".join(GAINS)}')
    for g in GAINS[law]:
        if g.name == name:
            return g
    raise GainError(f'{law}: unknown gain {name!r}; valid: {", ".join(g.name for g in GAINS[law])}')


def check_gains(law: str, gains: dict) -> dict:
    """{name: value as the law uses it} for ``gains`` (a subset of the law's); GainError on any
    unknown name or value not allowed."""
    if law not in GAINS:
        raise GainError(f'unknown controller type {law!r}; valid: {", ".join(GAINS)}')
    return {name: gain(law, name).check(value, law) for name, value in gains.items()}
