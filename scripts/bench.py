#!/usr/bin/env python3
"""Run every benchmark in benchmarks/ and print one table.

Each benchmarks/bench_*.py defines ``run() -> list[dict]`` with keys
``name``, ``value``, ``unit``, ``target`` (text such as '<= 20 us') and
``ok`` (bool or None when there is no target). Timings are medians of
repeated runs; on a noisy machine compare the ratios, not the absolute figures.

    scripts/bench.py               # all
    scripts/bench.py description   # only benchmarks/bench_description.py
"""
import importlib.util
import pathlib
import sys

BENCH_DIR = pathlib.Path(__file__).resolve().parents[1] / 'benchmarks'


def main(argv):
    selected = set(argv[1:])
    rows = []
    for path in sorted(BENCH_DIR.glob('bench_*.py')):
        topic = path.stem[len('bench_'):]
        if selected and topic not in selected:
            continue
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        print(f'[bench] {topic} ...', file=sys.stderr, flush=True)
        for row in module.run():
            rows.append((topic, row))
    if not rows:
        print('no benchmarks selected', file=sys.stderr)
        return 1
    header = ('area', 'benchmark', 'measured', 'target', 'status')
    table = [header] + [(t, r['name'], f"{r['value']:.4g} {r['unit']}", r.get('target', ''),
                         {True: 'ok', False: 'MISSED', None: '-'}[r.get('ok')]) for t, r in rows]
    widths = [max(len(str(line[k])) for line in table) for k in range(len(header))]
    for n, line in enumerate(table):
        print(' | '.join(str(cell).ljust(w) for cell, w in zip(line, widths)))
        if n == 0:
            print('-+-'.join('-' * w for w in widths))
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
