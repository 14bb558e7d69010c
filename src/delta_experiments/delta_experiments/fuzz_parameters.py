"""Parameters fuzzed through a node's real parameter services (delta_experiments.fuzz runs it in
each worker): two clients at once, single and atomic multi-parameter sets, values at and beyond
each range and of other types; every refusal named, every accepted value within its range as
rclpy judges it, nothing half-applied."""
from __future__ import annotations

import array
import math
import re
import time

from delta_control.law_api import law_names

from .fuzz_strategies import _st, hostile_floats


def line_kind(text: str) -> str:
    """What a log line is about: its text up to the first colon, digits masked, at most 60 characters."""
    head = text.split(':', 1)[0]
    return re.sub(r'\d+', '#', head)[:60]
def _python(value_msg):
    from rclpy.parameter import parameter_value_to_python
    return parameter_value_to_python(value_msg)


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, (list, tuple, array.array)) and isinstance(b, (list, tuple, array.array)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


def _in_range(descriptor, value) -> bool:
    """Within the declared range as rclpy decides it: an edge counts within rclpy's relative
    tolerance (Node.PARAM_REL_TOL) of it."""
    from rclpy.node import Node
    for r in descriptor.floating_point_range:
        lo, hi = min(r.from_value, r.to_value), max(r.from_value, r.to_value)
        near = any(math.isclose(value, edge, rel_tol=Node.PARAM_REL_TOL) for edge in (lo, hi)) \
            if isinstance(value, float) else False
        if not (isinstance(value, float) and (lo <= value <= hi or near)):
            return False
    for r in descriptor.integer_range:
        if not (isinstance(value, int) and r.from_value <= value <= r.to_value):
            return False
    return True


def parameter_values(descriptor):
    """Values to try on one parameter: of its type at and beyond its range, and of other types."""
    st = _st()
    from rcl_interfaces.msg import ParameterType as T
    edges = []
    for r in descriptor.floating_point_range:
        span = max(abs(r.to_value - r.from_value), 1.0)
        # at each edge, and beyond it by more than rclpy's tolerance (1e-6 relative)
        edges += [r.from_value, r.to_value, r.from_value - 1e-4 * span, r.to_value + 1e-4 * span, -r.to_value]
    for r in descriptor.integer_range:
        edges += [r.from_value, r.to_value, r.from_value - 1, r.to_value + 1]
    own = {T.PARAMETER_DOUBLE: st.one_of(st.sampled_from([e for e in edges if isinstance(e, float)] or [0.0]),
                                         hostile_floats()),
           T.PARAMETER_INTEGER: st.one_of(st.sampled_from([e for e in edges if isinstance(e, int)] or [0]),
                                          st.integers(-2 ** 63, 2 ** 63 - 1)),
           T.PARAMETER_BOOL: st.booleans(),
           T.PARAMETER_STRING: st.one_of(st.sampled_from([*law_names(), 'lockstep', 'realtime', '',
                                                          'external', '0.0,0.0,-0.3', 'nope']), st.text(max_size=20)),
           T.PARAMETER_STRING_ARRAY: st.lists(st.text(max_size=10), max_size=3),
           T.PARAMETER_DOUBLE_ARRAY: st.lists(hostile_floats(), max_size=4)}
    other = st.one_of(st.booleans(), st.integers(-10, 10), hostile_floats(), st.text(max_size=8),
                      st.lists(st.integers(-3, 3), max_size=3))
    return st.one_of(own.get(descriptor.type, other), own.get(descriptor.type, other), other)


def fuzz_parameters(node_name: str, executor, asker, budget: int, seed: int) -> dict:
    """Sets through the node's own parameter services: two clients at once (one set each, both in
    flight), single and atomic multi-parameter sets, values at and beyond each range and of other
    types. Checked: every refusal has a reason; an accepted value is what the node then reports,
    of the declared type and within its range; a refused set changes nothing (an atomic one: none
    of its parameters)."""
    from hypothesis import HealthCheck, Phase, given, settings
    from hypothesis import seed as fixed_seed
    from rcl_interfaces.srv import (DescribeParameters, GetParameters, ListParameters, SetParameters,
                                    SetParametersAtomically)
    from rclpy.parameter import Parameter
    st = _st()
    import rclpy
    other = rclpy.create_node('delta_fuzz_second_client')
    executor.add_node(other)
    base = f'/{node_name}'
    clients = {name: asker.create_client(kind, f'{base}/{name}') for name, kind in (
        ('list_parameters', ListParameters), ('describe_parameters', DescribeParameters),
        ('get_parameters', GetParameters), ('set_parameters', SetParameters),
        ('set_parameters_atomically', SetParametersAtomically))}
    second = other.create_client(SetParameters, f'{base}/set_parameters')
    deadline = time.monotonic() + 30
    while not second.service_is_ready() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    row = {'sets': 0, 'accepted': 0, 'refused': 0, 'atomic_sets': 0, 'reasons': {}, 'violations': []}

    def call(client, request, timeout=30.0):
        deadline = time.monotonic() + timeout
        while not client.service_is_ready() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        future = client.call_async(request)
        while not future.done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        if not future.done():
            raise TimeoutError(f'{client.srv_name} did not answer')
        return future.result()

    def get(names):
        return [_python(v) for v in call(clients['get_parameters'], GetParameters.Request(names=names)).values]
    try:
        names = sorted(call(clients['list_parameters'], ListParameters.Request()).result.names)
        names = [n for n in names if n not in ('use_sim_time', 'start_type_description_service')]
        described = call(clients['describe_parameters'], DescribeParameters.Request(names=names)).descriptors
    except TimeoutError as exc:
        row['violations'].append(str(exc))
        return row
    descriptors = dict(zip(names, described))
    writable = [n for n in names if not descriptors[n].read_only] or names
    choice = st.sampled_from(writable).flatmap(lambda n: st.tuples(st.just(n), parameter_values(descriptors[n])))
    operation = st.tuples(st.sampled_from(['one', 'two clients', 'atomic']), st.lists(choice, min_size=1, max_size=3),
                          choice)

    def refused(result, what):
        row['refused'] += 1
        reason = line_kind(result.reason or '')
        row['reasons'][reason] = row['reasons'].get(reason, 0) + 1
        if not result.reason:
            row['violations'].append(f'{what} refused without a reason')

    def record(name, result, value, touched_by_other, before):
        if result.successful:
            row['accepted'] += 1
            now = get([name])[0]
            if not touched_by_other and not _same(now, value):
                row['violations'].append(f'{name}: accepted {value!r} but reports {now!r}')
            elif not _in_range(descriptors[name], now):
                row['violations'].append(f'{name}: accepted {now!r} outside its declared range')
        else:
            refused(result, f'{name}: {value!r}')
            now = get([name])[0]
            if not touched_by_other and not _same(now, before):
                row['violations'].append(f'{name}: refused {value!r} but changed from {before!r} to {now!r}')

    def apply(op):
        how, batch, rival = op
        if len(row['violations']) >= 20:
            return
        wanted = {}
        for name, value in batch:
            wanted[name] = value
        try:
            before = dict(zip(wanted, get(list(wanted))))
            msgs = [Parameter(n, value=v).to_parameter_msg() for n, v in wanted.items()]
        except (TimeoutError, TypeError, ValueError) as exc:
            if isinstance(exc, TimeoutError):
                row['violations'].append(str(exc))
            return
        try:
            if how == 'atomic':
                row['atomic_sets'] += 1
                result = call(clients['set_parameters_atomically'], SetParametersAtomically.Request(parameters=msgs)).result
                now = dict(zip(wanted, get(list(wanted))))
                if result.successful:
                    row['accepted'] += 1
                    bad = [n for n in wanted if not _same(now[n], wanted[n])]
                    row['violations'] += [f'{n}: accepted {now[n]!r} outside its declared range' for n in wanted
                                          if not _in_range(descriptors[n], now[n])]
                else:
                    refused(result, f'atomic set {wanted!r}')
                    bad = [n for n in wanted if not _same(now[n], before[n])]
                if bad:
                    row['violations'].append(f'atomic set {wanted!r} {"accepted" if result.successful else "refused"}'
                                             f' but {bad} are {[now[n] for n in bad]!r}: half applied')
            else:
                rival_future = None
                if how == 'two clients':
                    try:
                        rival_msg = Parameter(rival[0], value=rival[1]).to_parameter_msg()
                        rival_future = second.call_async(SetParameters.Request(parameters=[rival_msg]))
                    except (TypeError, ValueError):
                        rival_future = None
                results = call(clients['set_parameters'], SetParameters.Request(parameters=msgs)).results
                deadline = time.monotonic() + 30
                while rival_future is not None and not rival_future.done() and time.monotonic() < deadline:
                    executor.spin_once(timeout_sec=0.05)
                if rival_future is not None and not rival_future.done():
                    row['violations'].append('the second client\'s set got no answer')
                elif rival_future is not None:
                    rival_result = rival_future.result().results[0]
                    if not rival_result.successful:
                        refused(rival_result, f'{rival[0]}: {rival[1]!r} (second client)')
                touched = {rival[0]} if rival_future is not None else set()
                for (name, value), result in zip(wanted.items(), results):
                    record(name, result, value, name in touched, before[name])
            row['sets'] += 1
        except TimeoutError as exc:
            row['violations'].append(str(exc))

    run = fixed_seed(seed)(settings(max_examples=budget, database=None, deadline=None, phases=[Phase.generate],
                                    suppress_health_check=list(HealthCheck))(given(operation)(apply)))
    run()
    executor.remove_node(other)
    other.destroy_node()
    return row
