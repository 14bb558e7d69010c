"""Parameters: one table per node; bad start-up values end the node at once with one line naming
the parameter and its range, the same values set while running are refused and the old value stays,
``describe`` shows the ranges, and the documented tables (docs/ros-interface.md) are the tables."""
from __future__ import annotations

import pathlib
import subprocess
import sys

import pytest

from delta_description import exit_codes
from delta_node_common.parameters import Param

REPO = pathlib.Path(__file__).resolve().parents[1]


def test_a_param_checks_type_range_and_choices():
    p = Param('watchdog_periods', 3, 'periods without a command', 'periods', settable=True, low=1, high=100)
    assert p.check(3) is None and p.check(1) is None and p.check(100) is None
    assert 'must be an integer in [1, 100] periods' in p.check(0)
    assert p.check(101) and p.check(2.5) and p.check(True) and p.check('3')
    alpha = Param('fosmc.alpha', 0.5, 'order', low=0.0, open_low=True, high=1.0, open_high=True)
    assert alpha.check(0.0) and alpha.check(1.0) and alpha.check(float('nan')) and alpha.check(0.999) is None
    assert alpha.allowed() == 'a number in (0, 1)'
    mode = Param('mode', 'lockstep', 'mode', choices=('lockstep', 'realtime'))
    assert mode.check('realtime') is None and 'one of: lockstep, realtime' in mode.check('fast')
    with pytest.raises(ValueError):
        Param('bad', 0, 'a default outside its own range', low=1)


def test_descriptors_carry_the_range_and_read_only():
    p = Param('period', 1e-3, 'control period', 's', low=1e-5, high=1.0)
    d = p.descriptor()
    assert d.read_only and d.floating_point_range[0].from_value == 1e-5 and d.floating_point_range[0].to_value == 1.0
    assert 'must be a number in [1e-05, 1] s' == d.additional_constraints
    i = Param('stale_periods', 3, 'x', settable=True, low=1, high=10).descriptor()
    assert not i.read_only and (i.integer_range[0].from_value, i.integer_range[0].to_value) == (1, 10)


BAD_START = [
    ('delta_sim.plant_node', ['-p', 'mode:=realtime', '-p', 'watchdog_periods:=0'], 'watchdog_periods'),
    ('delta_sim.plant_node', ['-p', 'resend_timeout:=0.0'], 'resend_timeout'),
    ('delta_sim.plant_node', ['-p', 'period:=0'], 'period'),
    ('delta_sim.plant_node', ['-p', 'mode:=fast'], 'mode'),
    ('delta_control.controller_node', ['-p', 'stale_periods:=-1'], 'stale_periods'),
    ('delta_control.controller_node', ['-p', 'state_timeout_periods:=0'], 'state_timeout_periods'),
    ('delta_control.controller_node', ['-p', 'fosmc.alpha:=1.5'], 'fosmc.alpha'),
    ('delta_control.controller_node', ['-p', 'period:=0.0'], 'period'),
    ('delta_control.trajectory_node', ['-p', 'chunk:=0'], 'chunk'),
    ('delta_ident.recorder_node', ['-p', 'output:=/tmp/x', '-p', 'storage:=zip'], 'storage'),
]


@pytest.mark.ros
def test_bad_start_up_values_end_the_node_with_one_line(tmp_path):
    """Started side by side (no graph needed: they must exit by themselves)."""
    from delta_bringup.processes import reserve_domain_id, ros_environment
    with reserve_domain_id() as domain:
        _run_bad_starts(ros_environment(domain))


def _run_bad_starts(env):
    procs = [(subprocess.Popen([sys.executable, '-m', module, '--ros-args', *args], env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True), module, name) for module, args, name in BAD_START]
    for proc, module, name in procs:
        out, _ = proc.communicate(timeout=180)
        lines = [l for l in out.strip().splitlines() if not l.startswith('pybullet build time')]
        assert proc.returncode == exit_codes.BAD_PARAMETER, (module, name, out)
        assert len(lines) == 1 and f'bad parameter: {name} = ' in lines[0] and 'must be' in lines[0], lines
        assert 'Traceback' not in out


@pytest.mark.ros
def test_the_same_values_set_while_running_are_refused_and_describe_shows_ranges(ros_graph):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters

    from rosutil import spin_until
    ros_graph.start_module('plant', 'delta_sim.plant_node', '--ros-args', '-p', 'mode:=realtime')
    ros_graph.start_module('controller', 'delta_control.controller_node')
    ros_graph.wait_for_nodes('delta_plant', 'delta_controller')
    node = ros_graph.node

    def call(service_type, service, request):
        client = node.create_client(service_type, service)
        spin_until(ros_graph, client.service_is_ready, what=f'{service}')
        future = client.call_async(request)
        spin_until(ros_graph, future.done, what=f'an answer of {service}')
        return future.result()

    def pv(v):
        if isinstance(v, int):
            return ParameterValue(type=ParameterType.PARAMETER_INTEGER, integer_value=v)
        return ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v)
    for target, name, bad in (('delta_plant', 'watchdog_periods', 0), ('delta_plant', 'resend_timeout', 0.0),
                              ('delta_controller', 'stale_periods', -1),
                              ('delta_controller', 'state_timeout_periods', 0),
                              ('delta_controller', 'fosmc.alpha', 1.5)):
        before = call(GetParameters, f'/{target}/get_parameters', GetParameters.Request(names=[name])).values[0]
        result = call(SetParameters, f'/{target}/set_parameters',
                      SetParameters.Request(parameters=[Parameter(name=name, value=pv(bad))])).results[0]
        assert not result.successful and name in result.reason, (name, result.reason)
        after = call(GetParameters, f'/{target}/get_parameters', GetParameters.Request(names=[name])).values[0]
        assert after == before, name
    described = call(DescribeParameters, '/delta_controller/describe_parameters',
                     DescribeParameters.Request(names=['fosmc.alpha'])).descriptors[0]
    assert described.floating_point_range[0].from_value == 0.0 and described.floating_point_range[0].to_value == 1.0
    assert described.additional_constraints == 'must be a number in (0, 1)' and not described.read_only
    mode = call(DescribeParameters, '/delta_plant/describe_parameters',
                DescribeParameters.Request(names=['mode'])).descriptors[0]
    assert mode.read_only and 'lockstep, realtime' in mode.additional_constraints


def test_the_documented_parameter_and_topic_tables_are_the_codes():
    """Regenerate with: .venv/bin/python scripts/parameter_tables.py --write"""
    sys.path.insert(0, str(REPO / 'scripts'))
    import parameter_tables
    page = parameter_tables.PAGE.read_text()
    for name, table in parameter_tables.generated().items():
        assert parameter_tables.in_page(page, name) == table, \
            f'{parameter_tables.PAGE.name}: the table of {name} differs from the code: run scripts/parameter_tables.py --write'


def test_every_exit_code_is_distinct_and_documented():
    codes = [v for k, v in vars(exit_codes).items() if k.isupper() and isinstance(v, int)]
    assert len(codes) == len(set(codes)) and set(codes) == set(exit_codes.MEANINGS)
    readme = (REPO / 'docs' / 'ros-interface.md').read_text()
    for code, meaning in exit_codes.MEANINGS.items():
        assert f'| {code} | {meaning} |' in readme, (code, meaning)


def test_the_watchdog_holds_the_command_then_zero_torque_then_the_brakes():
    from delta_node_common.loop_params import watchdog_output
    assert [watchdog_output(k, 3, 20) for k in (0, 2, 3, 19, 20, 500)] == \
        ['command', 'command', 'zero', 'zero', 'brakes', 'brakes']
    assert watchdog_output(5, 10, 4) == 'command' and watchdog_output(10, 10, 4) == 'brakes'   # never before the watchdog
