#!/usr/bin/env python3
"""An animation of a recorded run: the robot following its reference, from any bag of the stack.

    scripts/animate.py BAG OUT.gif [--fps 20] [--speed 1.0] [--duration S] [--size 5]

Each frame draws the robot at one instant of the ground truth (base, upper arms, parallelogram
rods, platform: delta_description.markers, the kinematics' own geometry), the reference path
and the path travelled so far, with the time and the active controller. --speed plays sim time
faster (>1) or slower; GIF via matplotlib + pillow.
"""
import argparse
import sys

import numpy as np

from delta_description import exit_codes, load_robot
from delta_description.chunks import REFERENCE_LAYOUT, TRUTH_LAYOUT
from delta_description.markers import PARTS, robot_segments
from delta_description.names import CONTROLLER_STATE, GROUND_TRUTH, REFERENCE

COLOURS = {'base': '0.4', 'upper_arms': 'tab:orange', 'rods': '0.6', 'platform': 'tab:blue'}
NS = 1_000_000_000


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('bag')
    ap.add_argument('out', help='the animation, .gif')
    ap.add_argument('--fps', type=float, default=20.0)
    ap.add_argument('--speed', type=float, default=1.0, help='sim seconds per second of animation')
    ap.add_argument('--duration', type=float, help='only the first S seconds of the run')
    ap.add_argument('--size', type=float, default=5.0, help='figure size, inches')
    args = ap.parse_args(argv)
    if not args.out.endswith('.gif'):
        ap.error('OUT must end in .gif')
    if not (args.fps > 0 and args.speed > 0):
        ap.error('--fps and --speed must be > 0')
    from delta_ident.bags import BagError, chunk_series, read_bag, require_topics
    try:
        data = read_bag(args.bag, topics=[GROUND_TRUTH, REFERENCE, CONTROLLER_STATE])
        require_topics(data, [GROUND_TRUTH, REFERENCE], args.bag)
        truth = chunk_series(data, GROUND_TRUTH, TRUTH_LAYOUT)
        ref = chunk_series(data, REFERENCE, REFERENCE_LAYOUT)
    except BagError as exc:
        print(f'animate: {exc}', file=sys.stderr)
        return exit_codes.BAD_INPUT
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    robot = load_robot()
    states = data[CONTROLLER_STATE].messages if CONTROLLER_STATE in data else []
    ctrl_t = np.array([m.header.stamp.sec * NS + m.header.stamp.nanosec for m in states])
    t_end = truth.t[-1] if args.duration is None else min(truth.t[-1], args.duration)
    times = np.arange(truth.t[0], t_end + 1e-12, args.speed / args.fps)
    index = np.searchsorted(truth.t, times).clip(0, len(truth) - 1)
    fig = plt.figure(figsize=(args.size, args.size))
    ax = fig.add_subplot(projection='3d')
    ax.plot(*ref['ee_position'].T, color='tab:green', lw=0.8, label='reference')
    travelled, = ax.plot([], [], [], color='tab:red', lw=0.8, label='travelled')
    lines = {part: [ax.plot([], [], [], color=COLOURS[part], lw=2.5 if part != 'rods' else 1.0)[0]
                    for _ in robot_segments(robot, truth['joint_position'][0])[part]] for part in PARTS}
    r = robot.base_radius + robot.upper_arm_length        # the elbows' reach
    ax.set(xlim=(-r, r), ylim=(-r, r), zlim=(-(robot.upper_arm_length + robot.lower_arm_length), 0.5 * r),
           xlabel='x (m)', ylabel='y (m)', zlabel='z (m)')
    ax.set_box_aspect((1, 1, (1.5 * r + robot.upper_arm_length + robot.lower_arm_length) / (2 * r)))
    ax.legend(loc='upper right', fontsize=8)
    title = ax.set_title('')

    def draw(frame):
        i = index[frame]
        segments = robot_segments(robot, truth['joint_position'][i], truth['ee_position'][i])
        for part in PARTS:
            for line, seg in zip(lines[part], segments[part]):
                line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
        path = truth['ee_position'][:i + 1]
        travelled.set_data_3d(path[:, 0], path[:, 1], path[:, 2])
        k = np.searchsorted(ctrl_t, truth.t_ns[i], side='right') - 1
        controller = states[k].controller_type if len(states) and k >= 0 else '?'
        title.set_text(f't = {truth.t[i]:.2f} s   controller: {controller}')
        return [travelled, title, *[l for ls in lines.values() for l in ls]]

    FuncAnimation(fig, draw, frames=len(times), blit=False).save(args.out, writer=PillowWriter(fps=args.fps))
    plt.close(fig)
    print(f'animate: {len(times)} frames ({t_end:.2f} s of the run) in {args.out}', file=sys.stderr)
    return exit_codes.OK


if __name__ == '__main__':
    sys.exit(main())
