#!/usr/bin/env python3
"""Bring the Delta stack up: plant, controller, trajectory (and recorder) as processes.

Not complete yet: the end-to-end issue adds the plant, controller and
trajectory nodes this script starts. Until they exist it says what is missing
and exits non-zero, so that `make run` never reports a fake success.
"""
import importlib.util
import sys

REQUIRED = {
    'delta_sim.plant_node': 'the plant node delta_plant (issue: delta_sim)',
    'delta_control.controller_node': 'the controller node delta_controller (issue: delta_control)',
    'delta_control.trajectory_node': 'the trajectory node delta_trajectory (issue: end-to-end)',
}


def main() -> int:
    missing = [what for module, what in REQUIRED.items() if importlib.util.find_spec(module) is None]
    if missing:
        print('bringup: cannot run the main job yet; missing:', file=sys.stderr)
        for what in missing:
            print(f'  - {what}', file=sys.stderr)
        return 2
    print('bringup: all nodes present but the supervisor is not implemented yet', file=sys.stderr)
    return 2


if __name__ == '__main__':
    sys.exit(main())
