#!/usr/bin/env python3
"""Read-only commissioning of a robot's drives: boot them, keep them disabled, print each joint's angle.

    scripts/commission.py --hardware-file my_robot.yaml [--duration 30] [--can-interface socketcan --can-channel can0]

Move each arm by hand and watch: the right joint moves (node id), its angle grows as the arm turns
down (direction), it reads 0 with the arm horizontal (zero offset). No torque is applied.
docs/commissioning.md. Exit status 0, 3 for a bad hardware file, 7 when a drive fails to boot.
"""
import argparse
import json
import sys

from delta_description import exit_codes, load_robot


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--hardware-file', default='', help="the drives (default: the reference robot's)")
    ap.add_argument('--can-interface', default='', help="python-can interface (default: the hardware file's)")
    ap.add_argument('--can-channel', default='', help="python-can channel (default: the hardware file's)")
    ap.add_argument('--period', type=float, default=0.002, help='SYNC period, s')
    ap.add_argument('--duration', type=float, default=10.0, help='how long to watch, s')
    ap.add_argument('--every', type=float, default=0.5, help='print every this many s')
    ap.add_argument('--json', action='store_true', help='print the last readings as JSON only')
    args = ap.parse_args(argv)
    import can
    from delta_hardware.commissioning import format_readings, watch
    from delta_hardware.hardware_file import HardwareFileError, load_hardware
    from delta_hardware.master import DriveError
    try:
        hardware = load_hardware(args.hardware_file or None, load_robot().joint_names)
    except HardwareFileError as exc:
        print(f'commission: {exc}', file=sys.stderr)
        return exit_codes.BAD_PARAMETER
    try:
        bus = can.Bus(interface=args.can_interface or hardware.interface,
                      channel=args.can_channel or hardware.channel, bitrate=hardware.bitrate)
        rows = watch(hardware, bus, args.period, args.duration, args.every,
                     (lambda _r: None) if args.json else (lambda r: print(format_readings(r), flush=True)))
    except (DriveError, can.CanError) as exc:
        print(f'commission: {exc}', file=sys.stderr)
        return exit_codes.NODE_FAILED
    if args.json:
        print(json.dumps(rows, indent=1))
    return exit_codes.OK


if __name__ == '__main__':
    sys.exit(main())
