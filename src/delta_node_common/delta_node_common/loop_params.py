"""The parameters of a realtime loop that answers the stack's commands, shared by the nodes that
run one (delta_plant in realtime, delta_hardware): written once, so the watchdog, the brakes and
the statistics mean the same on the simulation and on the robot. No ROS import."""
from __future__ import annotations

from delta_node_common.parameters import Param
from delta_node_common.realtime import DEFAULT_PRIORITY, PRIORITY_HELP

STATS_FILE = Param('stats_file', '', 'realtime: write deadline and latency statistics (JSON) here at exit')
RT_PRIORITY = Param('rt_priority', DEFAULT_PRIORITY, PRIORITY_HELP, low=0, high=99)
WATCHDOG_PERIODS = Param('watchdog_periods', 3, 'realtime: zero torque after this many periods without a valid '
                         'command', 'periods', settable=True, low=1, high=100_000)
BRAKE_PERIODS = Param('brake_periods', 20, 'realtime: brakes on after this many periods without a valid command, '
                      'never before watchdog_periods (off again with the next one)', 'periods', settable=True,
                      low=1, high=100_000)
MISS_WARN = Param('diagnostics.miss_warn', 0.25, 'realtime: WARN when more than this fraction of the last '
                  'second\'s periods went unanswered', settable=True, low=0.0, high=1.0)
LOOP_PARAMETERS = (STATS_FILE, RT_PRIORITY, WATCHDOG_PERIODS, BRAKE_PERIODS, MISS_WARN)


def watchdog_output(since: int, watchdog_periods: int, brake_periods: int) -> str:
    """What the loop applies after ``since`` periods without a valid command: ``command`` (the
    last one), ``zero`` torque from ``watchdog_periods`` on, ``brakes`` from ``brake_periods`` on."""
    if since < watchdog_periods:
        return 'command'
    return 'brakes' if since >= brake_periods else 'zero'
