#!/usr/bin/env python3
"""The fieldbus's frame count: the master cycles the three simulated drives on the delta_hub bus for
DURATION s, then both ends' counters are compared (every frame one end sent, the other received).

    scripts/bus_check.py [--duration 60] [--period 0.002] [--out results/hardware_bus.md]

The drives stay SWITCHED ON (the brakes hold), so the cyclic frames flow as in a run: each period
three RPDOs and the SYNC from the master, six TPDOs back, and the heartbeats. Also reported: the
time from each SYNC to the cycle's last TPDO, the cycle thread's lateness, PDOs missed.
Exit status 1 when a frame was lost.
"""
import argparse
import json
import pathlib
import sys
import threading
import time


def main(argv=None) -> int:
    import can
    from delta_experiments import provenance
    from delta_hardware import cia402
    from delta_hardware.hardware_file import load_hardware
    from delta_hardware.loopback import SimulatedRobot
    from delta_hardware.master import Cia402Master, CyclicLoop
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--duration', type=float, default=60.0, help='s of cyclic exchange')
    ap.add_argument('--period', type=float, default=0.002, help='SYNC period, s')
    ap.add_argument('--out', default='', help='write the report (Markdown) here, and JSON beside it')
    args = ap.parse_args(argv)
    hardware = load_hardware()
    answered = threading.Event()
    with SimulatedRobot(args.period) as robot:
        master = Cia402Master(hardware, can.Bus(interface='delta_hub', channel=robot.channel), args.period,
                              on_feedback=lambda m: answered.set() if m.feedbacks and m.cycles == stop_at[0] else None)
        stop_at = [-1]
        master.boot()
        loop = CyclicLoop(args.period, lambda: master.cycle([cia402.SWITCHED_ON] * 3))
        loop.start()
        time.sleep(args.duration)           # the measurement's length, not a synchronisation
        loop.stop()
        stop_at[0] = master.cycles
        last_answered = answered.wait(5.0) or master.links[0].got == 3   # the last SYNC's TPDOs are in
        counts = robot.stop_drives()
        # the drives' three boot-up messages went out before the master joined the bus
        expected = counts.frames_sent - 3
        deadline = time.monotonic() + 5.0
        while master.network.frames_received < expected and time.monotonic() < deadline:
            time.sleep(0.01)                # frames already on their way through the hub
        row = {'duration_s': args.duration, 'period_s': args.period, 'cycles': master.cycles,
               'master_sent': master.network.frames_sent, 'drives_received': counts.frames_received,
               'drives_sent_after_master_joined': expected, 'master_received': master.network.frames_received,
               'lost_master_to_drives': master.network.frames_sent - counts.frames_received,
               'lost_drives_to_master': expected - master.network.frames_received,
               'pdos_missed': sum(link.pdos_missed for link in master.links), 'last_cycle_answered': last_answered,
               'feedback_p50_s': master.feedback_latency.percentile(50),
               'feedback_p99_s': master.feedback_latency.percentile(99), 'feedback_max_s': master.feedback_latency.max,
               'tick_lateness_rms_s': loop.jitter()[0], 'tick_lateness_max_s': loop.jitter()[1],
               'cycles_skipped': loop.skipped}
        master.close()
    lost = row['lost_master_to_drives'] + row['lost_drives_to_master']
    text = '\n'.join([
        '# The test bus: frames counted at both ends', '',
        f'`scripts/bus_check.py --duration {args.duration:g}` ({provenance.stamp(cpus=True)}): the master cycling the '
        f'three simulated drives on the delta_hub bus for {args.duration:g} s at {1e3 * args.period:g} ms.', '',
        '| | frames |', '|---|---|',
        f'| master sent | {row["master_sent"]:,} |', f'| drives received | {row["drives_received"]:,} |',
        f'| drives sent (after the master joined) | {row["drives_sent_after_master_joined"]:,} |',
        f'| master received | {row["master_received"]:,} |', f'| **lost** | **{lost}** |', '',
        f'{row["cycles"]:,} cycles; PDOs missed {row["pdos_missed"]}; SYNC to the cycle\'s last TPDO p50 '
        f'{1e3 * row["feedback_p50_s"]:.2f} ms, p99 {1e3 * row["feedback_p99_s"]:.2f} ms, max '
        f'{1e3 * row["feedback_max_s"]:.2f} ms; the cycle thread late by {1e6 * row["tick_lateness_rms_s"]:.0f} us rms, '
        f'{1e3 * row["tick_lateness_max_s"]:.2f} ms at most, {row["cycles_skipped"]} cycles skipped '
        '(no real-time priority here: the cycle thread runs as an ordinary process).', ''])
    print(text)
    if args.out:
        out = pathlib.Path(args.out)
        out.write_text(text)
        out.with_suffix('.json').write_text(json.dumps(row, indent=1))
    return 0 if lost == 0 else 1


if __name__ == '__main__':
    sys.exit(main())
