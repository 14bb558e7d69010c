#!/usr/bin/env python3
"""Reproduce the paper's Tables 3-6 and Figs. 7-14 on our plant (offline runner, in parallel).

    scripts/experiments.py [--seeds 10] [--duration 10] [--out results] [--gains-file F]
                           [--workers N | --scheduler tcp://host:8786] [--scenarios ...]
                           [--engine pybullet|mujoco|both] [--substeps N]

Writes OUT/table{3,4,5,6}_*.md and .csv (ours beside the paper's), OUT/verdicts.md,
OUT/figures/*.png and OUT/summary.md. With ``--engine both`` the MuJoCo matrix goes to
OUT/mujoco/ and OUT/engines.md compares the two engines' verdicts and values.
"""
import argparse
import pathlib
import sys
import time

import yaml

from delta_control.law_api import law_names
from delta_description.names import ENGINES, INTEGRATORS
from delta_experiments import experiments as E
from delta_ident.executors import make_executor


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--out', default='results')
    ap.add_argument('--laws', nargs='+', default=list(law_names()), choices=law_names(),
                    help='the control laws to compare (default: every installed law)')
    ap.add_argument('--seeds', type=int, default=10, help='noise-scenario repetitions')
    ap.add_argument('--duration', type=float, default=10.0)
    ap.add_argument('--scenarios', nargs='+', default=list(E.SCENARIO_ORDER), choices=E.SCENARIO_ORDER)
    ap.add_argument('--gains-file', help='YAML gains (e.g. src/delta_control/config/tuned_gains.yaml); default: Table 2 gains')
    ap.add_argument('--workers', type=int)
    ap.add_argument('--scheduler', help='Dask scheduler address')
    ap.add_argument('--no-figures', action='store_true')
    ap.add_argument('--engine', default='pybullet', choices=(*ENGINES, 'both'),
                    help="the plant's physics engine; both: the matrix on each, the first engine's tables in OUT, "
                         "the others' in OUT/<engine>/, and OUT/engines.md comparing verdicts and values")
    ap.add_argument('--substeps', type=int, default=1, help='physics steps per control period')
    ap.add_argument('--integrator', default='Euler', choices=INTEGRATORS,
                    help="MuJoCo's integrator (pybullet has one: semi-implicit Euler, whatever this says)")
    ap.add_argument('--error-bars', metavar='JSON',
                    help="the step study's integration errors (scripts/step_study.py: results/step_study.json), "
                         "shown beside the values of the engine, step and gains (Table 2) they were measured for")
    ap.add_argument('--via-ros', action='store_true',
                    help='run each case through the ROS graph (bringup, lockstep) instead of offline; no figures')
    args = ap.parse_args(argv)
    if args.seeds < 1:
        ap.error('--seeds must be >= 1')
    if args.substeps < 1:
        ap.error('--substeps must be >= 1')
    gains = yaml.safe_load(open(args.gains_file))['gains'] if args.gains_file else None
    out = pathlib.Path(args.out)
    (out / 'figures').mkdir(parents=True, exist_ok=True)
    engines = ENGINES if args.engine == 'both' else (args.engine,)
    aggs, runs = {}, 0
    for k, engine in enumerate(engines):
        where = out if k == 0 else out / engine
        (where / 'figures').mkdir(parents=True, exist_ok=True)
        label = engine if engine == 'pybullet' or args.integrator == 'Euler' else f'{engine} ({args.integrator})'
        aggs[label], n_runs, wall, written = run_study(args, gains, engine, where)
        runs += n_runs
    if len(engines) > 1:
        text = E.engine_comparison(aggs, 'scripts/experiments.py ' + ' '.join(argv if argv is not None else sys.argv[1:]))
        (out / 'engines.md').write_text(text)
        print(text)
        written.append(out / 'engines.md')
    print(f'experiments: {runs} runs; wrote the tables under {out}', file=sys.stderr)
    return 0


def run_study(args, gains, engine, out):
    """The matrix on one engine: tables, verdicts, figures and summary in ``out``."""
    case_list = E.cases(controllers=args.laws, scenarios=args.scenarios, seeds=args.seeds, duration=args.duration, gains=gains,
                        via_ros=args.via_ros, engine=engine, substeps=args.substeps,
                        integrator=args.integrator if engine == 'mujoco' else 'Euler')
    t0 = time.monotonic()
    with make_executor('process', args.workers, args.scheduler) as (ex, n):
        print(f'experiments: {len(case_list)} runs on {n} worker(s), {engine} plant', file=sys.stderr)
        results = E.run_matrix(case_list, ex, progress=sys.stderr.isatty())
    wall = time.monotonic() - t0
    agg = E.aggregate(results)
    bars = None
    if args.error_bars:
        from delta_experiments.step_study import read_error_bars, read_error_bars_config
        # the study ran the Table 2 gains on one engine and step: its bars belong to those values only
        if read_error_bars_config(args.error_bars) == (engine, args.substeps) and not args.gains_file:
            bars = read_error_bars(args.error_bars)
    written = E.write_tables(agg, out, bars)
    verdict = E.verdicts(agg)
    (out / 'verdicts.md').write_text(verdict)
    if not (args.no_figures or args.via_ros):
        written += E.write_figures(results, out / 'figures')
    engine_args = (f' --engine {engine}' if engine != 'pybullet' else '') + \
        (f' --substeps {args.substeps}' if args.substeps != 1 else '') + \
        (f' --integrator {args.integrator}' if engine == 'mujoco' and args.integrator != 'Euler' else '')
    summary = (f'# Results\n\nProduced by `scripts/experiments.py --seeds {args.seeds} --duration {args.duration}'
               f'{engine_args}{" --via-ros" if args.via_ros else ""}'
               f'{" --error-bars " + args.error_bars if args.error_bars else ""}'
               f'{" --gains-file " + args.gains_file if args.gains_file else ""}`: {len(case_list)} offline runs '
               f'on the {engine} plant in {wall:.0f} s on {n} worker(s).\n\n' + verdict)
    (out / 'summary.md').write_text(summary)
    print(verdict)
    print(f'experiments: {len(case_list)} runs in {wall:.1f} s on {engine}; wrote {len(written) + 2} files under {out}',
          file=sys.stderr)
    return agg, len(case_list), wall, written


if __name__ == '__main__':
    sys.exit(main())
