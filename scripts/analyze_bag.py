#!/usr/bin/env python3
"""The Eq. 32-35 metrics and the figures of a recorded run, from its bag alone.

    scripts/analyze_bag.py BAG [--metrics-json FILE] [--figures DIR] [--period 0.001]

Samples are aligned by stamp on the control grid: ground truth and reference
at t_k = k * period, for every k where both were recorded and the next ground
truth too (its applied torque is the torque of sample k). bringup uses the
same rule, so the numbers match a bringup run; the controller states name
the controller and feed the figures.
"""
import argparse
import json
import pathlib
import sys

import numpy as np

from delta_bringup.bringup import metrics_from_messages
from delta_control.metrics import format_table
from delta_description.names import CONTROLLER_STATE, GROUND_TRUTH, REFERENCE
from delta_ident.bags import BagError, read_bag, require_topics


def aligned(data, period):
    index = {}
    for name, topic in (('truth', GROUND_TRUTH), ('ref', REFERENCE), ('ctrl', CONTROLLER_STATE)):
        td = data[topic]
        by_k = {}
        for stamp, msg in zip(td.stamp, td.messages):
            k = round(stamp / period)
            if abs(k * period - stamp) < 1e-9 and k not in by_k:
                by_k[k] = msg
        index[name] = by_k
    ks = sorted(k for k in set(index['truth']) & set(index['ref']) if k + 1 in index['truth'])
    # the reference's last grid point is the end of the run, not a sample of it (as in bringup)
    last = max(index['ref']) if index['ref'] else None
    return [k for k in ks if k != last], index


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
        return 2
    ks, idx = aligned(data, args.period)
    if args.duration is not None:
        ks = [k for k in ks if k * args.period < args.duration - 1e-12]
    if not ks:
        print(f'analyze_bag: {args.bag}: no sample has ground truth (and the next one) and reference', file=sys.stderr)
        return 2
    truth, ref = ([idx[n][k] for k in ks] for n in ('truth', 'ref'))
    tau = np.array([np.asarray(idx['truth'][k + 1].applied_effort, dtype=float) for k in ks])
    m = metrics_from_messages(truth, ref, tau)
    ctrl = [idx['ctrl'][k] for k in ks if k in idx['ctrl']]
    t_ctrl = np.array([k for k in ks if k in idx['ctrl']]) * args.period
    controller = ctrl[-1].controller_type if ctrl else "unknown controller"
    trajectory = ref[0].trajectory_name
    print(format_table(m, f'{args.bag}: {controller} on {trajectory}, {len(ks)} samples'))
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
        t = np.array(ks) * args.period
        p = np.array([np.asarray(x.ee_position) for x in truth]) * 1e3
        pd = np.array([np.asarray(x.ee_position) for x in ref]) * 1e3
        fig, axes = plt.subplots(1, 3, figsize=(14, 4))
        axes[0].plot(t, p[:, 0] - pd[:, 0]), axes[0].set_ylabel('x error (mm)')
        axes[1].plot(t_ctrl, [x.error[0] for x in ctrl]), axes[1].set_ylabel('joint 1 error (rad)')
        axes[2].plot(t, tau[:, 0]), axes[2].set_ylabel('joint 1 torque applied (N m)')
        for ax in axes:
            ax.set_xlabel('t (s)'), ax.grid(True, alpha=0.3)
        fig.suptitle(f'{controller} on {trajectory} (from {pathlib.Path(args.bag).name})')
        fig.tight_layout()
        fig.savefig(out / 'run.png', dpi=90)
        print(f'wrote {out / "run.png"}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
