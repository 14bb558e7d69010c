#!/usr/bin/env python3
"""The picking-cell study (delta_experiments/cell_study.py): every law in the standard cell at
belt speeds of 0.1-0.6 m/s and objects of 0.05-1 kg, and with more objects than it can take, on
pybullet and MuJoCo, offline.

    scripts/cell_study.py [--out results] [--laws pd,smc,...]

Writes OUT/cell.md (tables, where each law starts to miss), OUT/cell.json and OUT/cell.png.
"""
import argparse
import json
import pathlib
import sys

from delta_description import load_robot
from delta_experiments import cell_study as S
from delta_experiments import provenance


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--out', default='results')
    ap.add_argument('--laws', default='', help='comma-separated laws (default: every installed law)')
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    laws = [n for n in args.laws.split(',') if n] or None

    def progress(case, row):
        print(f'cell_study: {case.engine} {case.mass:g} kg {case.belt_speed:g} m/s {case.law}: '
              f'{row["placed"]}/{row["objects"]} placed, {row["max_pick_error_mm"]:.3f} mm', file=sys.stderr)
    rows = S.run_cases(S.cases(laws) + S.capacity_cases(laws), progress)
    from delta_sim.picking import standard_cell
    cell = standard_cell(load_robot())
    text = (f'The standard cell (delta_sim.picking.standard_cell): the belt {-cell.belt.y * 1e3:.0f} mm to one '
            f'side of the axis, the place point {cell.place[1] * 1e3:.0f} mm to the other, at z = '
            f'{cell.place[2]:.3f} m, picks within x = ±{cell.window[1] * 1e3:.0f} mm; camera latency '
            f'{cell.latency * 1e3:g} ms, noise {cell.noise * 1e3:g} mm per axis; gripper tolerance '
            f'{cell.tolerance * 1e3:g} mm, {cell.speed_tolerance * 1e3:g} mm/s.')
    command = 'scripts/cell_study.py' + (f' --laws {args.laws}' if args.laws else '')
    report = S.report(rows, command, provenance.stamp(), text)
    (out / 'cell.md').write_text(report)
    (out / 'cell.json').write_text(json.dumps(rows, indent=1, sort_keys=True))
    S.figure(rows, out / 'cell.png')
    print(report)
    return 0


if __name__ == '__main__':
    sys.exit(main())
