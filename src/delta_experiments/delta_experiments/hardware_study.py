"""The hardware study: every law through the fieldbus beside the direct plant, and what the drives'
units do to tracking (results/hardware.md; ``scripts/hardware_study.py``).

Each case is one ``scripts/bringup.py`` run in realtime at the bus's period (2 ms): the direct plant
(``--realtime``) or the whole stack through the bus (``--hardware sim-can``: delta_hardware, the
delta_hub bus, three simulated CiA 402 drives moving the same plant). The quantization cases run
FOSMC on spiral 1 through the bus with hardware files that differ from the reference robot's in one
unit only: a finer or a coarser encoder, a coarser torque unit. The bus's own figures come from
delta_hardware's statistics file: SYNC to the cycle's last TPDO, deadline misses (an answer that
missed the next SYNC: one more period of delay), frames sent and received, PDOs missed.
"""
from __future__ import annotations

import dataclasses
import json
import pathlib
import statistics
import subprocess
import sys
import tempfile

import yaml

REPO = pathlib.Path(__file__).resolve().parents[3]
BRINGUP = REPO / 'scripts' / 'bringup.py'
PERIOD = 0.002
SPIRAL_S = 10.0
PICK_PLACE_CYCLES = 3
# hardware files that differ from the reference in one unit: (encoder increments per motor turn,
# rated motor torque N m); the reference is 2^17 and 1.5 N m (0.015 N m per torque unit at the joint)
QUANTIZATION = {'reference': (131072, 1.5), 'encoder 2^24': (2 ** 24, 1.5), 'encoder 2^12': (4096, 1.5),
                'torque unit 0.15 N m': (131072, 15.0), 'torque unit 0.0015 N m': (131072, 0.15)}


@dataclasses.dataclass(frozen=True)
class Case:
    law: str
    trajectory: str
    path: str                   # 'plant' (direct, realtime) or 'sim-can'
    variant: str = 'reference'
    repeat: int = 0


def cases(laws, repeats: int = 3) -> list[Case]:
    out = []
    for law in laws:
        for trajectory in ('1', 'pick_place'):
            # alternated: direct, bus, direct, bus ... (FOSMC on spiral 1 repeated for the spread)
            n = repeats if (law == 'fosmc' and trajectory == '1') else 1
            for r in range(n):
                for path in ('plant', 'sim-can'):
                    out.append(Case(law, trajectory, path, repeat=r))
    for variant in QUANTIZATION:
        if variant != 'reference':
            out.append(Case('fosmc', '1', 'sim-can', variant))
    return out


def hardware_file(variant: str, folder: pathlib.Path) -> str:
    """The reference hardware file with the variant's encoder and rated torque ('' for the reference)."""
    if variant == 'reference':
        return ''
    from delta_hardware.hardware_file import load_hardware, reference_path
    tree = yaml.safe_load(reference_path().read_text())
    tree['eds'] = str(load_hardware().eds)
    increments, rated = QUANTIZATION[variant]
    for joint in tree['joints']:
        joint['encoder_increments'], joint['rated_torque'] = increments, rated
    path = folder / f'{variant.replace(" ", "_").replace("^", "")}.yaml'
    path.write_text(yaml.safe_dump(tree))
    return str(path)


def run_case(case: Case) -> dict:
    with tempfile.TemporaryDirectory(prefix='delta_hw_study_') as tmp:
        tmp = pathlib.Path(tmp)
        metrics, stats = tmp / 'metrics.json', tmp / 'stats.json'
        argv = [sys.executable, str(BRINGUP), '--controller', case.law, '--trajectory', case.trajectory,
                '--period', str(PERIOD), '--metrics-json', str(metrics), '--realtime-stats', str(stats)]
        argv += ['--duration', str(SPIRAL_S)] if case.trajectory != 'pick_place' else \
            ['--cycles', str(PICK_PLACE_CYCLES)]
        argv += ['--realtime'] if case.path == 'plant' else ['--hardware', 'sim-can']
        hw = hardware_file(case.variant, tmp)
        if hw:
            argv += ['--hardware-file', hw]
        res = subprocess.run(argv, capture_output=True, text=True, timeout=900)
        row = dataclasses.asdict(case)
        if res.returncode != 0:
            row['error'] = (res.stderr.strip().splitlines() or ['?'])[-1]
            return row
        m = json.loads(metrics.read_text())
        s = json.loads(stats.read_text())
    row.update({'global_norm_mm': m['global_norm_mm'], 'rmse_position_mm': m.get('rmse_position_mm'),
                'rmse_joint': m.get('rmse_joint'), 'individual_norm': m.get('individual_norm'),
                'rms_torque': m.get('rms_torque'),
                'deadline_misses': s.get('deadline_misses'), 'ticks': s.get('ticks'),
                'latency_p99_s': s.get('latency_p99_s'),
                'feedback_p50_s': s.get('feedback_latency_p50_s'), 'feedback_p99_s': s.get('feedback_latency_p99_s'),
                'frames_sent': s.get('frames_sent'), 'frames_received': s.get('frames_received'),
                'pdos_missed': sum((s.get('pdos_missed') or {}).values()) if 'pdos_missed' in s else None,
                'stops': s.get('stops')})
    return row


def _rms(values) -> float:
    return (sum(v * v for v in values) / len(values)) ** 0.5


def _fmt(v, spec='.3f'):
    return '-' if v is None else format(v, spec)


def report(rows: list[dict], command: str, stamp: str) -> str:
    laws = list(dict.fromkeys(r['law'] for r in rows))
    lines = ['# The stack through the fieldbus', '',
             f'`{command}` ({stamp}). Every run realtime at the bus\'s period, {PERIOD * 1e3:g} ms: the direct plant '
             '(`scripts/bringup.py --realtime --period 0.002`) beside the whole stack through the bus '
             '(`--hardware sim-can`: delta_hardware, the delta_hub bus, three simulated CiA 402 drives moving '
             f'the same pybullet plant). Spiral 1 for {SPIRAL_S:g} s; the pick-and-place cycle {PICK_PLACE_CYCLES} '
             'times. Global norm (Eq. 35) in mm, mm/s.', '',
             'Through the bus the platform is the forward kinematics of the drives\' encoders, as on a robot '
             'without an external tracker; the direct plant\'s is the simulated platform, whose parallelograms '
             'close with the plant\'s own small error. So the joint-space figures compare like with like (the '
             'RMS over the three joints of Eq. 32\'s joint RMSE, and of Eq. 34\'s individual norm); the global '
             'norm (Eq. 35) is shown for each path as it is.', '',
             '## Each law, direct and through the bus', '',
             '| law | trajectory | joint RMSE (mrad): direct / bus | individual norm: direct / bus | '
             'global norm (mm): direct / bus | bus: misses | bus: SYNC to feedback p50 / p99 (ms) | '
             'bus: frames sent / received | bus: PDOs missed |',
             '|---|---|---|---|---|---|---|---|---|']
    for law in laws:
        for traj in ('1', 'pick_place'):
            mine = [r for r in rows if r['law'] == law and r['trajectory'] == traj and r['variant'] == 'reference']
            direct_rows = [r for r in mine if r['path'] == 'plant' and 'global_norm_mm' in r]
            bus_rows = [r for r in mine if r['path'] == 'sim-can' and 'global_norm_mm' in r]
            if not direct_rows or not bus_rows:
                errors = '; '.join(r.get('error', '') for r in mine if 'error' in r)
                lines.append(f'| {law} | {traj} | failed: {errors} | | | | | | |')
                continue

            def med(rows_, key, scale=1.0):
                xs = [scale * _rms(r[key]) if isinstance(r[key], list) else scale * r[key] for r in rows_]
                text = f'{statistics.median(xs):.3g}'
                return text + (f' ({min(xs):.3g}-{max(xs):.3g}, {len(xs)} runs)' if len(xs) > 1 else '')
            last = bus_rows[-1]
            misses = '/'.join(f'{r["deadline_misses"]}' for r in bus_rows)
            lines.append(f'| {law} | {"spiral 1" if traj == "1" else "pick and place"} | '
                         f'{med(direct_rows, "rmse_joint", 1e3)} / {med(bus_rows, "rmse_joint", 1e3)} | '
                         f'{med(direct_rows, "individual_norm")} / {med(bus_rows, "individual_norm")} | '
                         f'{med(direct_rows, "global_norm_mm")} / {med(bus_rows, "global_norm_mm")} | '
                         f'{misses} of {last["ticks"]} | '
                         f'{_fmt(last["feedback_p50_s"] and last["feedback_p50_s"] * 1e3, ".2f")} / '
                         f'{_fmt(last["feedback_p99_s"] and last["feedback_p99_s"] * 1e3, ".2f")} | '
                         f'{last["frames_sent"]} / {last["frames_received"]} | {last["pdos_missed"]} |')
    lines += ['', '## What the drives\' units do (FOSMC, spiral 1, through the bus)', '',
              '| hardware file | encoder increments per motor turn | joint rad per increment | joint N m per torque unit '
              '| joint RMSE (mrad) | global norm (mm) |', '|---|---|---|---|---|---|']
    for variant, (inc, rated) in QUANTIZATION.items():
        mine = [r for r in rows if r['variant'] == variant and r['law'] == 'fosmc' and r['trajectory'] == '1'
                and r['path'] == 'sim-can' and 'global_norm_mm' in r]
        if not mine:
            continue
        g = statistics.median(r['global_norm_mm'] for r in mine)
        j = statistics.median(1e3 * _rms(r['rmse_joint']) for r in mine)
        lines.append(f'| {variant} | {inc} | {2 * 3.141592653589793 / (inc * 10):.3g} | {10 * rated / 1000:.4g} | '
                     f'{j:.4f} | {g:.3f} |')
    lines += ['', 'The bus adds no period to the loop: the answer to the state sampled at SYNC k reaches the drives '
              'with the RPDO before SYNC k+1, as the direct realtime plant applies the answer to state k at its '
              'tick k+1; a deadline miss (the answer later than the next SYNC) is one more period. Frames sent and '
              'received are the master\'s counters; the test suite checks them against the drives\' own '
              '(test_hardware.py). Reproduce: the command above; each row is one bringup run.', '']
    return '\n'.join(lines)
