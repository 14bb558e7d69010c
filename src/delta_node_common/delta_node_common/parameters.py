"""One parameter table per node: each parameter's name, type, default, unit, range or choices,
whether it can be set while running, and its description, written once.

From the table a node declares its parameters with rclpy descriptors (ranges that
``ros2 param describe`` shows, read-only where they are), and one validation path
serves the values given at start-up (``--ros-args -p``, a params file) and those
set while running (``ros2 param set``): the node registers the table's check
before it declares, and rclpy runs the same check on both. A bad start-up value
ends the node at once with one line naming the parameter and what is allowed
(:class:`ParameterError`); a bad run-time value is refused with that reason and
the old value stays. The documented parameter tables (docs/ros-interface.md) are generated from the same
tables (:func:`markdown_table`; a test compares).

The table itself (:class:`Param`) has no ROS import.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable, Iterable, Sequence


class ParameterError(ValueError):
    """A start-up parameter value is not allowed; the message names it and the allowed values."""


@dataclasses.dataclass(frozen=True)
class Param:
    """One parameter: ``low``/``high`` are inclusive bounds, ``open_low``/``open_high`` make them
    exclusive (``0 < alpha < 1``); ``choices`` lists the allowed strings."""

    name: str
    default: bool | int | float | str | tuple
    description: str
    unit: str = ''
    settable: bool = False            # False: read-only (only at start-up)
    choices: tuple[str, ...] = ()
    low: float | None = None
    high: float | None = None
    open_low: bool = False
    open_high: bool = False

    def __post_init__(self):
        reason = self.check(self.default)
        if reason:
            raise ValueError(f'default of {reason}')

    @property
    def kind(self) -> str:
        """'bool', 'integer', 'number', 'text' or 'text list' (the ROS parameter type)."""
        d = self.default
        if isinstance(d, bool):
            return 'bool'
        if isinstance(d, int):
            return 'integer'
        if isinstance(d, float):
            return 'number'
        if isinstance(d, str):
            return 'text'
        return 'text list'

    def allowed(self) -> str:
        """What values are allowed, in words ('an integer in [1, 10000]', 'one of: a, b')."""
        if self.choices:
            return 'one of: ' + ', '.join(self.choices)
        article = {'bool': 'true or false', 'integer': 'an integer', 'number': 'a number', 'text': 'text',
                   'text list': 'a list of texts'}[self.kind]
        if self.low is None and self.high is None:
            return article
        lo = '-inf' if self.low is None else f'{self.low:g}'
        hi = 'inf' if self.high is None else f'{self.high:g}'
        unit = f' {self.unit}' if self.unit else ''
        return f'{article} in {"(" if self.open_low else "["}{lo}, {hi}{")" if self.open_high else "]"}{unit}'

    def check(self, value) -> str | None:
        """None if ``value`` is allowed, else the reason (one line, names the parameter)."""
        ok_type = {'bool': lambda v: isinstance(v, bool),
                   'integer': lambda v: isinstance(v, int) and not isinstance(v, bool),
                   'number': lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
                   'text': lambda v: isinstance(v, str),
                   'text list': lambda v: isinstance(v, (list, tuple)) and all(isinstance(x, str) for x in v),
                   }[self.kind](value)
        bad = f'{self.name} = {value!r} is not allowed: must be {self.allowed()}'
        if not ok_type:
            return bad
        if self.choices and value not in self.choices:
            return bad
        if self.kind in ('integer', 'number'):
            if not math.isfinite(value):
                return bad
            if self.low is not None and (value < self.low or (self.open_low and value == self.low)):
                return bad
            if self.high is not None and (value > self.high or (self.open_high and value == self.high)):
                return bad
        return None

    def descriptor(self):
        """The rclpy ParameterDescriptor: description with unit and allowed values, range, read-only."""
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
        text = self.description + (f' ({self.unit})' if self.unit and self.kind != 'text' else '')
        desc = ParameterDescriptor(description=text, read_only=not self.settable,
                                   additional_constraints=f'must be {self.allowed()}')
        if self.kind == 'integer' and (self.low is not None or self.high is not None):
            lo = -2**63 if self.low is None else int(self.low) + (1 if self.open_low else 0)
            hi = 2**63 - 1 if self.high is None else int(self.high) - (1 if self.open_high else 0)
            desc.integer_range = [IntegerRange(from_value=lo, to_value=hi, step=1)]
        elif self.kind == 'number' and (self.low is not None or self.high is not None):
            # the descriptor's range is inclusive; an open end is enforced by check()
            desc.floating_point_range = [FloatingPointRange(
                from_value=-1e308 if self.low is None else float(self.low),
                to_value=1e308 if self.high is None else float(self.high), step=0.0)]
        return desc


def parse_point(text: str, name: str) -> tuple:
    """'x,y,z' (m) -> (x, y, z); '' -> () (the standard cycle's); ParameterError naming ``name``."""
    if not text.strip():
        return ()
    try:
        values = tuple(float(v) for v in text.replace(' ', ',').split(',') if v)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ParameterError(f"{name} = {text!r}: give 3 finite coordinates in m, 'x,y,z'")
    return values


def table_check(table: Sequence[Param], params) -> str | None:
    """The first reason any of ``params`` (rclpy Parameters or (name, value) pairs) is refused."""
    specs = {p.name: p for p in table}
    for p in params:
        name, value = (p.name, p.value) if hasattr(p, 'name') else p
        if name in specs:
            reason = specs[name].check(value)
            if reason:
                return reason
    return None


def declare(node, table: Sequence[Param], extra_check: Callable[[list], str | None] | None = None) -> dict:
    """Declare every parameter of ``table`` on ``node`` and return {name: value}.

    ``extra_check(params)`` (a reason or None) adds checks that involve more than one
    parameter or the node's state; it runs on start-up values and on run-time sets alike.
    Raises :class:`ParameterError` for a start-up value that is not allowed.
    """
    from rcl_interfaces.msg import SetParametersResult
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    def on_set(params):
        reason = table_check(table, params) or (extra_check(params) if extra_check else None)
        return SetParametersResult(successful=reason is None, reason=reason or '')
    node.add_on_set_parameters_callback(on_set)     # before declaring: start-up values pass through it too
    overrides = getattr(node, '_parameter_overrides', {})
    for spec in table:
        default = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        try:
            node.declare_parameter(spec.name, default, spec.descriptor())
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            given = overrides[spec.name].value if spec.name in overrides else '?'
            raise ParameterError(spec.check(given) or f'{spec.name} = {given!r} refused: {exc}') from None
    return {spec.name: node.get_parameter(spec.name).value for spec in table}


def markdown_table(table: Iterable[Param]) -> str:
    """The table as Markdown: parameter, type, default, unit, allowed, set while running, description."""
    rows = ['| parameter | type | default | allowed | set while running | description |',
            '|---|---|---|---|---|---|']
    for p in table:
        default = p.default if not isinstance(p.default, tuple) else list(p.default)
        rows.append(f'| `{p.name}` | {p.kind} | `{default!r}` | {p.allowed()} | {"yes" if p.settable else "no"} '
                    f'| {p.description} |')
    return '\n'.join(rows)
