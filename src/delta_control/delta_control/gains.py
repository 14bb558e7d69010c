"""What a gain is (:class:`~delta_control.gains.Gain`), and every installed law's gains table.

Each law declares its table (``gains``, a tuple of :class:`Gain`) in its own class; the
built-in laws' are in :mod:`.laws`. Every other place reads them through
:func:`delta_control.law_api.default_gains` ({law: {gain: default}} of every installed law) or
each law's class (:func:`delta_control.law_api.law_class`): the laws' constructors and checks, the controller core's defaults, the
controller node's ROS parameters (``<law>.<gain>``, e.g. ``fosmc.alpha``, with their
ranges), gains files (``gains: {<law>: {<gain>: value}}``), PSO tuning's search bounds
(``search``) and the documented parameter table (docs/ros-interface.md).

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
    search: tuple[float, float] | None = None     # PSO tuning's bounds (delta_ident.tuning); None: not tuned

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


# gains several laws share (one entry, one meaning)
KS = Gain('ks', 1.0, 'N m s/rad', 'surface feedback K_s', search=(0.0, 10.0))
ETA = Gain('eta', 0.2, 'N m', 'switching gain eta', search=(0.0, 2.0))
SWITCHING_GAIN = Gain('switching', 'sat', '', 'switching function sw(s)', low=None, choices=SWITCHING)
BOUNDARY = Gain('boundary', 0.02, 'rad/s', 'boundary layer phi of sat and tanh', open_low=True)
