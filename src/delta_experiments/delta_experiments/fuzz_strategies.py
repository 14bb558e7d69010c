"""The hypothesis strategies of the fuzzer (delta_experiments.fuzz): messages of any ROS interface
type built from its rosidl description, a valid message of the input with each field corrupted by
a value of its type (NaN, +-inf, subnormals, the ends of every integer type, sequences of any
length, any string), stamps chosen among the next, the same, going back, far past, far future or
any, and serialized messages truncated or with a byte flipped."""
from __future__ import annotations

import array
import copy
import math
import re

NS = 1_000_000_000
INT_RANGES = {'int8': (-2 ** 7, 2 ** 7 - 1), 'uint8': (0, 2 ** 8 - 1), 'octet': (0, 255), 'char': (0, 255),
              'int16': (-2 ** 15, 2 ** 15 - 1), 'uint16': (0, 2 ** 16 - 1), 'int32': (-2 ** 31, 2 ** 31 - 1),
              'uint32': (0, 2 ** 32 - 1), 'int64': (-2 ** 63, 2 ** 63 - 1), 'uint64': (0, 2 ** 64 - 1)}
STAMP_MODES = ('next', 'same', 'back', 'far_past', 'far_future', 'any')


def _st():
    from hypothesis import strategies as st
    return st


def hostile_floats(width: int = 64):
    st = _st()
    specials = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e-300, 5e-324, -1e308, 1e308, 1e6, -1e6]
    if width == 32:
        specials = [math.nan, math.inf, -math.inf, 0.0, -0.0, 1e-38, 3.0e38, -3.0e38, 1e6]
    return st.one_of(st.sampled_from(specials), st.floats(width=width), st.floats(-10.0, 10.0, width=width))


def _element_type(typ: str) -> tuple[str, str, int | None]:
    """('sequence' | 'array' | 'scalar', element type, bound or size)."""
    m = re.fullmatch(r'sequence<([^,>]+)(?:,\s*(\d+))?>', typ)
    if m:
        return 'sequence', m.group(1), int(m.group(2)) if m.group(2) else None
    m = re.fullmatch(r'(.+)\[(\d+)\]', typ)
    if m:
        return 'array', m.group(1), int(m.group(2))
    return 'scalar', typ, None


def _message_class(typ: str):
    from delta_node_common.messages import message_class
    package, name = typ.split('/')
    return message_class(f'{package}/msg/{name}')


def scalar(typ: str, base):
    """Any value of a scalar field type, near ``base`` or not."""
    st = _st()
    if typ in ('double', 'float64'):
        return st.one_of(st.just(base), hostile_floats())
    if typ in ('float', 'float32'):
        return st.one_of(st.just(base), hostile_floats(32))
    if typ in INT_RANGES:
        lo, hi = INT_RANGES[typ]
        return st.one_of(st.just(base), st.sampled_from([lo, hi, 0, 1]), st.integers(lo, hi))
    if typ == 'boolean':
        return st.booleans()
    if typ.startswith(('string', 'wstring')):
        m = re.fullmatch(r'w?string<(\d+)>', typ)
        bound = int(m.group(1)) if m else 60
        names = ['delta_joint_1', 'delta_joint_2', 'delta_joint_3', 'platform', '', 'fosmc', 'pd', 'nope']
        return st.one_of(st.just(base), st.sampled_from([n for n in names if len(n) <= bound]),
                         st.text(max_size=bound))
    if '/' in typ:
        return message(_message_class(typ), base)
    raise ValueError(f'no strategy for the field type {typ!r}')


def field_value(typ: str, base):
    st = _st()
    kind, element, size = _element_type(typ)
    if kind == 'scalar':
        return scalar(element, base)
    items = list(base)
    default = items[0] if items else _default(element)
    if kind == 'array':
        return st.lists(scalar(element, default), min_size=size, max_size=size)
    n = len(items)
    lengths = st.sampled_from(sorted({0, 1, 2, 3, 4, 6, max(n - 1, 0), n, n + 1, 2 * n + 3}))
    if size is not None:
        lengths = lengths.map(lambda k: min(k, size))
    element_values = scalar(element, default)

    def build(k):
        # the valid elements (repeated to length k) with up to 4 replaced, or k drawn ones (short)
        def edit(changes):
            values = [copy.deepcopy(items[i % n]) if n else _default(element) for i in range(k)]
            for i, v in changes:
                values[i % k] = v
            return values
        edits = st.lists(st.tuples(st.integers(0, max(k - 1, 0)), element_values), max_size=4 if k else 0).map(edit)
        return edits if k > 12 else st.one_of(edits, st.lists(element_values, min_size=k, max_size=k))
    return lengths.flatmap(build)


def _default(element: str):
    if element in ('double', 'float64', 'float', 'float32'):
        return 0.0
    if element in INT_RANGES:
        return 0
    if element == 'boolean':
        return False
    if element.startswith(('string', 'wstring')):
        return ''
    return _message_class(element)()


def message(cls, base):
    """Messages of ``cls``: ``base`` with each field replaced, with probability 1/4, by any value of
    its type (recursively)."""
    st = _st()
    fields = cls.get_fields_and_field_types()
    parts = {name: st.one_of(st.just(None), st.just(None), st.just(None), field_value(typ, getattr(base, name)))
             for name, typ in fields.items()}

    def assemble(values):
        msg = copy.deepcopy(base)
        for name, value in values.items():
            if value is not None:
                _assign(msg, name, fields[name], value)
        return msg
    return st.fixed_dictionaries(parts).map(assemble)


def _assign(msg, name: str, typ: str, value) -> None:
    kind, element, _ = _element_type(typ)
    if kind != 'scalar' and element in ('double', 'float64'):
        value = array.array('d', value)
    elif kind != 'scalar' and element in ('float', 'float32'):
        value = array.array('f', value)
    try:
        setattr(msg, name, value)
    except (AssertionError, TypeError, ValueError, OverflowError):
        pass                    # a value the message type itself refuses never reaches a node


def stamped(cls, base):
    """(message, stamp mode, any stamp in ns) for inputs with a header or a clock."""
    st = _st()
    return st.tuples(message(cls, base), st.sampled_from(STAMP_MODES),
                     st.integers(-2 ** 31 * NS, (2 ** 31 - 1) * NS + NS - 1))


def raw_bytes(cls, base):
    """Serialized messages of ``cls`` (as :func:`message`), truncated or with a byte flipped now and then."""
    st = _st()
    from rclpy.serialization import serialize_message

    def mangle(args):
        msg, how, at = args
        data = bytearray(serialize_message(msg))
        if how == 'truncate' and data:
            return bytes(data[:at % len(data)])
        if how == 'flip' and data:
            data[at % len(data)] ^= 1 << (at % 8)
        if how == 'garbage':
            return bytes((at * 2654435761 >> k) & 0xFF for k in range(at % 64))
        return bytes(data)
    return st.tuples(message(cls, base), st.sampled_from(['as is', 'as is', 'truncate', 'flip', 'garbage']),
                     st.integers(0, 2 ** 20)).map(mangle)


def _time_field(msg):
    """The message's stamp object: header.stamp, or a Clock's clock; None without one."""
    if hasattr(msg, 'header') and hasattr(msg.header, 'stamp'):
        return msg.header.stamp
    return getattr(msg, 'clock', None)


def _set_stamp(stamp, ns: int) -> None:
    sec, nanosec = divmod(int(ns), NS)
    stamp.sec, stamp.nanosec = max(min(sec, 2 ** 31 - 1), -2 ** 31), nanosec
