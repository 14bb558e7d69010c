#!/usr/bin/env python3
"""Replay regression of a recorded run: its joint states and reference through a controller, the
torques compared with the recorded ones (delta_control/replay.py).

    scripts/replay_compare.py BAG [--controller pd|smc|fosmc] [--gains-file F] [--figure F.png] [--graph]

Default controller: the one the run used (its ControllerState). Prints the per-joint difference
table; with the recorded controller and gains the difference is zero (to 1e-12). ``--graph``
feeds a real delta_controller node over a private ROS domain instead of its core in this
process (delta_bringup/replay_graph.py): the node's input checks and the middleware included.
"""
import argparse
import sys

import numpy as np

from delta_description import exit_codes, load_robot
from delta_description.chunks import REFERENCE_LAYOUT
from delta_control.law_api import law_names
from delta_description.names import CONTROLLER_STATE, JOINT_STATES, REFERENCE, ROBOT_DESCRIPTION

NS = 1_000_000_000


def same_robot(data, robot, args) -> None:
    """A bag that carries /robot_description (delta_markers ran) must come from this robot file."""
    from delta_description.urdf import urdf
    from delta_ident.bags import BagError
    recorded = data.get(ROBOT_DESCRIPTION)
    if recorded is not None and recorded.messages and recorded.messages[-1].data != urdf(robot):
        raise BagError(f'{args.bag} was recorded with another robot (its {ROBOT_DESCRIPTION} differs from the URDF '
                       f'of {args.robot_file or "the reference robot file"}); pass the run\'s --robot-file')


def replay_node(robot, args, states, reference, recorded, controller):
    """The replay through a delta_controller node: the Replay of the stamps it answered."""
    import tempfile

    from delta_bringup.replay_graph import replay_over_graph
    from delta_control.replay import Replay
    with tempfile.TemporaryDirectory(prefix='delta_replay_') as logs:
        answers = replay_over_graph(robot.joint_names, args.period, states, reference, controller,
                                    args.gains_file, logs)
    stamps = sorted(s for s in answers if s in recorded)
    if not stamps:
        raise ValueError('no recorded state has both a reference sample and a recorded answer')
    return Replay(np.array(stamps) * 1e-9, np.array([recorded[s] for s in stamps], dtype=float),
                  np.array([answers[s] for s in stamps], dtype=float))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('bag')
    ap.add_argument('--controller', choices=law_names(), help='default: the recorded one')
    ap.add_argument('--gains-file', help='YAML gains (default: the gains table, gains.py)')
    ap.add_argument('--period', type=float, default=1e-3, help='control period, s')
    ap.add_argument('--figure', help='write the per-joint difference over time as a PNG here')
    ap.add_argument('--robot-file', help='robot YAML of the run (default: the reference robot)')
    ap.add_argument('--graph', action='store_true',
                    help='replay through a delta_controller node (lockstep, private domain), not in-process')
    args = ap.parse_args(argv)
    from delta_control.controller_node import load_gains_file
    from delta_control.replay import replay
    from delta_ident.bags import BagError, chunk_series, read_bag, require_topics
    robot = load_robot(args.robot_file)
    try:
        data = read_bag(args.bag, topics=[JOINT_STATES, REFERENCE, CONTROLLER_STATE, ROBOT_DESCRIPTION])
        same_robot(data, robot, args)
        require_topics(data, [JOINT_STATES, REFERENCE, CONTROLLER_STATE], args.bag)
        reference = chunk_series(data, REFERENCE, REFERENCE_LAYOUT, int(round(args.period * 1e9)))
        gains = load_gains_file(args.gains_file) if args.gains_file else None
    except (BagError, OSError, ValueError) as exc:
        print(f'replay_compare: {exc}', file=sys.stderr)
        return exit_codes.BAD_INPUT
    js = data[JOINT_STATES].messages
    names = list(robot.joint_names)
    try:
        perm = [list(js[0].name).index(n) for n in names]
    except ValueError:
        print(f'replay_compare: {args.bag}: joint names {list(js[0].name)} are not the robot\'s {names}',
              file=sys.stderr)
        return exit_codes.BAD_INPUT
    t_ns = np.array([m.header.stamp.sec * NS + m.header.stamp.nanosec for m in js])
    q = np.array([np.asarray(m.position)[perm] for m in js])
    qd = np.array([np.asarray(m.velocity)[perm] for m in js])
    states = data[CONTROLLER_STATE].messages
    recorded = {m.header.stamp.sec * NS + m.header.stamp.nanosec: np.asarray(m.effort) for m in states}
    recorded_type = states[-1].controller_type
    controller = args.controller or recorded_type
    try:
        if args.graph:
            result = replay_node(robot, args, (t_ns, q, qd), reference, recorded, controller)
        else:
            result = replay(robot, args.period, (t_ns, q, qd), reference, recorded, controller, gains)
    except ValueError as exc:
        print(f'replay_compare: {args.bag}: {exc}', file=sys.stderr)
        return exit_codes.BAD_INPUT
    print(f'{args.bag}: recorded {recorded_type}, replayed {controller}{" (node over the graph)" if args.graph else ""}'
          f'{" with " + args.gains_file if args.gains_file else ""}, {len(result.t)} states')
    print(result.table())
    if args.figure:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(7, 3.5))
        for j in range(3):
            ax.plot(result.t, result.difference[:, j], label=f'joint {j + 1}')
        ax.set(xlabel='t (s)', ylabel=f'{controller} - recorded {recorded_type} (N m)')
        ax.legend()
        fig.tight_layout()
        fig.savefig(args.figure, dpi=120)
    return exit_codes.OK


if __name__ == '__main__':
    sys.exit(main())
