#!/usr/bin/env python3
"""The README's parameter tables, generated from the nodes' own tables (delta_node_common.parameters).

    scripts/parameter_tables.py           print them
    scripts/parameter_tables.py --write   put them into README.md (between the marker comments)

test/test_parameters.py fails when README.md and the nodes' tables differ.
"""
from __future__ import annotations

import pathlib
import sys

README = pathlib.Path(__file__).resolve().parents[1] / 'README.md'


def tables() -> dict[str, str]:
    """{node name: Markdown table} for every node of the stack."""
    from delta_control.controller_node import CONFIG_PARAMETERS, run_parameters
    from delta_control.trajectory_node import PARAMETERS as TRAJECTORY
    from delta_description.names import CONTROLLER_NODE, MARKERS_NODE, PLANT_NODE, RECORDER_NODE, TRAJECTORY_NODE, VIEW_NODE
    from delta_ident.recorder_node import PARAMETERS as RECORDER
    from delta_node_common.managed import AUTOSTART
    from delta_node_common.parameters import markdown_table
    from delta_sim.plant_node import PARAMETERS as PLANT
    from delta_viz.markers_node import PARAMETERS as MARKERS
    from delta_viz.view_node import PARAMETERS as VIEW
    # the lifecycle nodes' autostart (delta_node_common.managed) comes first
    return {PLANT_NODE: markdown_table((AUTOSTART, *PLANT)),
            CONTROLLER_NODE: markdown_table((AUTOSTART, *CONFIG_PARAMETERS, *run_parameters())),
            TRAJECTORY_NODE: markdown_table((AUTOSTART, *TRAJECTORY)), RECORDER_NODE: markdown_table(RECORDER),
            MARKERS_NODE: markdown_table(MARKERS), VIEW_NODE: markdown_table(VIEW)}


def markers(node: str) -> tuple[str, str]:
    return f'<!-- parameters of {node}: begin -->', f'<!-- parameters of {node}: end -->'


def in_readme(text: str, node: str) -> str | None:
    begin, end = markers(node)
    if begin not in text or end not in text:
        return None
    return text.split(begin)[1].split(end)[0].strip()


def main(argv) -> int:
    generated = tables()
    if '--write' not in argv:
        for node, table in generated.items():
            print(f'### {node}\n\n{table}\n')
        return 0
    text = README.read_text()
    for node, table in generated.items():
        begin, end = markers(node)
        if begin not in text:
            sys.exit(f'parameter_tables: README.md has no "{begin}" marker')
        head, rest = text.split(begin)
        text = head + begin + '\n' + table + '\n' + end + rest.split(end, 1)[1]
    README.write_text(text)
    print(f'parameter_tables: wrote {len(generated)} tables into {README}')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
