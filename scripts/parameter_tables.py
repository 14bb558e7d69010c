#!/usr/bin/env python3
"""The ROS interface's generated tables (docs/ros-interface.md): every node's parameters, from the
nodes' own tables (delta_node_common.parameters), and every topic with its type and QoS, from
delta_description.names and delta_node_common.qos.

    scripts/parameter_tables.py           print them
    scripts/parameter_tables.py --write   put them into docs/ros-interface.md (between the marker comments)

test/test_parameters.py fails when the page and the code differ; the documentation site is built
from the page.
"""
from __future__ import annotations

import pathlib
import sys

PAGE = pathlib.Path(__file__).resolve().parents[1] / 'docs' / 'ros-interface.md'
TOPICS = 'topics'


def tables() -> dict[str, str]:
    """{node name: Markdown table} for every node of the stack."""
    from delta_control.controller_node import CONFIG_PARAMETERS, run_parameters
    from delta_control.trajectory_node import PARAMETERS as TRAJECTORY
    from delta_description.names import CONTROLLER_NODE, HARDWARE_NODE, MARKERS_NODE, PLANT_NODE, RECORDER_NODE, TRAJECTORY_NODE, VIEW_NODE
    from delta_hardware.hardware_node import PARAMETERS as HARDWARE
    from delta_ident.recorder_node import PARAMETERS as RECORDER
    from delta_node_common.managed import AUTOSTART
    from delta_node_common.parameters import markdown_table
    from delta_sim.plant_node import PARAMETERS as PLANT
    from delta_viz.markers_node import PARAMETERS as MARKERS
    from delta_viz.view_node import PARAMETERS as VIEW
    # the lifecycle nodes' autostart (delta_node_common.managed) comes first
    return {PLANT_NODE: markdown_table((AUTOSTART, *PLANT)), HARDWARE_NODE: markdown_table((AUTOSTART, *HARDWARE)),
            CONTROLLER_NODE: markdown_table((AUTOSTART, *CONFIG_PARAMETERS, *run_parameters())),
            TRAJECTORY_NODE: markdown_table((AUTOSTART, *TRAJECTORY)), RECORDER_NODE: markdown_table(RECORDER),
            MARKERS_NODE: markdown_table(MARKERS), VIEW_NODE: markdown_table(VIEW)}


def topic_table() -> str:
    """Every topic of the stack: its type, and the QoS its publishers offer (the recorder and the
    bag player use the same: delta_node_common.qos.stack_qos)."""
    from rclpy.qos import DurabilityPolicy
    from delta_description.names import MOTION_INPUTS, TOPIC_TYPES
    from delta_node_common.qos import WRITER_LATCHED_TOPICS, stack_qos
    rows = ['| topic | type | reliability | history (keep last) | durability |', '|---|---|---|---|---|']
    for topic, type_name in TOPIC_TYPES.items():
        qos = stack_qos(topic, publisher=True)
        durability = 'transient local' if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL else 'volatile'
        if topic in MOTION_INPUTS or topic in WRITER_LATCHED_TOPICS:
            durability += ' (taken from a publisher of either)'
        rows.append(f'| `{topic}` | `{type_name}` | reliable | {qos.depth:,} | {durability} |')
    return '\n'.join(rows)


def generated() -> dict[str, str]:
    """{marker name: table}: the topics, then each node's parameters."""
    return {TOPICS: topic_table(), **tables()}


def markers(name: str) -> tuple[str, str]:
    what = 'the topics' if name == TOPICS else f'parameters of {name}'
    return f'<!-- {what}: begin -->', f'<!-- {what}: end -->'


def in_page(text: str, name: str) -> str | None:
    begin, end = markers(name)
    if begin not in text or end not in text:
        return None
    return text.split(begin)[1].split(end)[0].strip()


def main(argv) -> int:
    tables_ = generated()
    if '--write' not in argv:
        for name, table in tables_.items():
            print(f'### {name}\n\n{table}\n')
        return 0
    text = PAGE.read_text()
    for name, table in tables_.items():
        begin, end = markers(name)
        if begin not in text:
            sys.exit(f'parameter_tables: {PAGE} has no "{begin}" marker')
        head, rest = text.split(begin)
        text = head + begin + '\n' + table + '\n' + end + rest.split(end, 1)[1]
    PAGE.write_text(text)
    print(f'parameter_tables: wrote {len(tables_)} tables into {PAGE}')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
