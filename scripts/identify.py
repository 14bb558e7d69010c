#!/usr/bin/env python3
"""Identify the Delta robot's dynamic model from recorded bags (the paper's Section III-B).

    scripts/identify.py ESTIMATION_BAG [VALIDATION_BAG ...] [--out-dir DIR]

The first bag is the estimation run (the paper uses trajectory 1), the others
validate. Prints a Markdown report (parameters like Table 1, Eq. 17 costs,
torque RMSE, conditioning, identifiability, cross-validation) and writes
``paper_model.yaml`` and ``identified_model.yaml`` (load them in the
controller with ``model:=paper`` / ``model:=identified`` and ``model_file:=...``).
"""
import argparse
import pathlib
import sys

from delta_description import exit_codes, load_robot
from delta_ident.bags import BagError
from delta_ident import identify as I


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('bags', nargs='+', help='rosbag2 folders recorded by delta_recorder (first: estimation)')
    ap.add_argument('--out-dir', default='.', help='where to write the model files and report.md')
    ap.add_argument('--cutoff', type=float, default=20.0, help='zero-phase low-pass cut-off, Hz')
    ap.add_argument('--seed', type=int, default=0)
    ap.add_argument('--particles', type=int, default=60)
    ap.add_argument('--iterations', type=int, default=400)
    args = ap.parse_args(argv)
    robot = load_robot()
    try:
        data = [I.regression_data_from_bag(robot, b, args.cutoff) for b in args.bags]
    except (BagError, ValueError) as exc:
        print(f'identify: {exc}', file=sys.stderr)
        return exit_codes.BAD_INPUT
    est, val = data[0], data[1:]
    print(f'identify: estimating on {est.name} ({len(est)} samples), validating on '
          f'{", ".join(d.name for d in val) or "nothing"}', file=sys.stderr)
    ls = I.fit_least_squares(robot, est, 'paper')
    ps = I.fit_paper_pso(robot, est, ls, seed=args.seed, particles=args.particles, iterations=args.iterations,
                         progress=sys.stderr.isatty())
    ph = I.fit_least_squares(robot, est, 'lumped')
    report = I.table([ls, ps, ph], robot, val)
    out = pathlib.Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ps.write(out / 'paper_model.yaml')
    ph.write(out / 'identified_model.yaml')
    title = (f'# Identification: estimated on {est.name}, validated on {", ".join(d.name for d in val) or "nothing"}\n\n'
             f'`scripts/identify.py {" ".join(sys.argv[1:])}`\n\n')
    (out / 'report.md').write_text(title + report + '\n')
    print(report)
    print(f'\n{ps.pso.summary()}\nwrote {out / "paper_model.yaml"}, {out / "identified_model.yaml"}, '
          f'{out / "report.md"}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
