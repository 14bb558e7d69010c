#!/usr/bin/env python3
"""The Eq. 32-35 metrics and the figures of a recorded run, from its bag alone.

    scripts/analyze_bag.py BAG [--metrics-json FILE] [--figures DIR] [--period 0.001]

Samples are aligned on the control grid: ground truth and reference (both
recorded as chunks) at t_k = k * period, for every k where both were recorded
and the next ground truth too (its applied torque is the torque of sample k).
bringup uses the same rule (``metrics_from_series``), so the numbers match a
bringup run; the controller states name the controller and feed the figures.
"""
import argparse
import json
import pathlib
import sys

import numpy as np

from delta_description import exit_codes

from delta_bringup.collector import aligned, metrics_from_series
from delta_control.metrics import format_table
from delta_description.chunks import REFERENCE_LAYOUT, TRUTH_LAYOUT, stamp_ns
from delta_description.names import CONTROLLER_STATE, GROUND_TRUTH, REFERENCE
from delta_ident.bags import BagError, chunk_series, read_bag, require_topics


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('bag')
    ap.add_argument('--metrics-json')
    ap.add_argument('--figures', help='write PNG figures into this folder')
    ap.add_argument('--period', type=float, default=1e-3, help='control period, s')
    ap.add_argument('--duration', type=float, help='use samples with t < duration only (s)')
    args = ap.parse_args(argv)
    try:
        data = read_bag(args.bag, topics=[GROUND_TRUTH, REFERENCE, CONTROLLER_STATE])
        require_topics(data, [GROUND_TRUTH, REFERENCE, CONTROLLER_STATE], args.bag)
    except BagError as exc:
        print(f'analyze_bag: {exc}', file=sys.stderr)
        return exit_codes.BAD_INPUT
    period_ns = int(round(args.period * 1e9))
    try:
        truth = chunk_series(data, GROUND_TRUTH, TRUTH_LAYOUT, period_ns)
        ref = chunk_series(data, REFERENCE, REFERENCE_LAYOUT, period_ns)
    except BagError as exc:
        print(f'analyze_bag: {exc}', file=sys.stderr)
        return exit_codes.BAD_INPUT
    # the reference's last grid point is the end of the run, not a sample of it (as in bringup)
    n = int(ref.grid_indices()[-1])
    if args.duration is not None:
        n = min(n, int(np.ceil(args.duration / args.period - 1e-9)))
    try:
        m, count = metrics_from_series(truth, ref, n)
    except RuntimeError:
        print(f'analyze_bag: {args.bag}: no sample has ground truth (and the next one) and reference', file=sys.stderr)
        return exit_codes.BAD_INPUT
    ctrl = [c for c in data[CONTROLLER_STATE].messages if stamp_ns(c.header.stamp) < n * period_ns]
    t_ctrl = np.array([stamp_ns(c.header.stamp) for c in ctrl]) * 1e-9
    controller = ctrl[-1].controller_type if ctrl else "unknown controller"
    trajectory = data[REFERENCE].messages[0].trajectory_name
    print(format_table(m, f'{args.bag}: {controller} on {trajectory}, {count} samples'))
    if args.metrics_json:
        pathlib.Path(args.metrics_json).write_text(json.dumps(
            {'bag': str(args.bag), 'controller': controller, 'trajectory': trajectory, **m.as_dict()},
            indent=2, sort_keys=True))
    if args.figures:
        import matplotlib
        matplotlib.use('Agg')
        import matplotlib.pyplot as plt
        out = pathlib.Path(args.figures)
        out.mkdir(parents=True, exist_ok=True)
        ks, it, ir, _ = aligned(truth, ref, n)
        t = ks * args.period
        fig, axes = plt.subplots(1, 3, figsize=(14, 4))
        axes[0].plot(t, 1e3 * (truth['ee_position'][it, 0] - ref['ee_position'][ir, 0]))
        axes[0].set_ylabel('x error (mm)')
        axes[1].plot(t_ctrl, [x.error[0] for x in ctrl]), axes[1].set_ylabel('joint 1 error (rad)')
        axes[2].plot(truth.t, truth['applied_effort'][:, 0]), axes[2].set_ylabel('joint 1 torque applied (N m)')
        for ax in axes:
            ax.set_xlabel('t (s)'), ax.grid(True, alpha=0.3)
        fig.suptitle(f'{controller} on {trajectory} (from {pathlib.Path(args.bag).name})')
        fig.tight_layout()
        fig.savefig(out / 'run.png', dpi=90)
        print(f'wrote {out / "run.png"}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
