#!/usr/bin/env python3
"""Play a recorded bag back on its topics, with the recorded timing (``ros2 bag play`` stands in).

    scripts/play_bag.py BAG [--rate R] [--loop] [--topics T ...] [--start S] [--clock] [--wait-subscribers]
                        [--domain-id N] [--view [--view-port P]]

Subscribers see the run as if it were live: ``ros2 topic echo``, RViz or Foxglove on
``/delta/markers``, or nodes. Without ``--domain-id`` it plays on ROS_DOMAIN_ID of the
environment (the stack's own runs use private domains), on this host only unless
DELTA_NETWORK=1. Ctrl-C stops it cleanly. See delta_bringup/player.py.

``--view`` also starts the live 3D view (delta_view, http://127.0.0.1:8080/ by default), waits
until it follows the bag's ground truth, plays, and keeps the page up until Ctrl-C.
"""
import argparse
import signal
import sys

from delta_bringup.bringup import LINGER_ANNOUNCEMENT, VIEW_ANNOUNCEMENT
from delta_description import exit_codes
from delta_ident.bags import BagError


def start_view(node, executor, args, stop, matched):
    """Start delta_view on the player's domain; wait until its page is served and it follows the
    ground truth. (ProcessGroup, page address) or None (the view failed, or a signal came)."""
    import os
    import tempfile

    from delta_bringup.processes import ProcessGroup
    from delta_description.names import GROUND_TRUTH
    from delta_node_common.middleware import NETWORK_ENV
    logs = tempfile.mkdtemp(prefix='delta_play_view_')
    url_file = os.path.join(logs, 'view_url')
    domain = args.domain_id if args.domain_id is not None else int(os.environ.get('ROS_DOMAIN_ID', '0'))
    group = ProcessGroup(domain, logs, localhost_only=os.environ.get(NETWORK_ENV) != '1')
    child = group.start('delta_view', [sys.executable, '-m', 'delta_viz.view_node', '--ros-args', '-p',
                                       f'port:={args.view_port}', '-p', f'url_file:={url_file}'])
    # matched, not only discovered: the ground truth is volatile, what goes out before the match is lost
    while not (os.path.exists(url_file) and matched(GROUND_TRUTH)):
        if stop['flag'] or not child.alive():
            if not child.alive():
                print(f'play_bag: the live view failed: {child.log_tail(1)}', file=sys.stderr)
            group.stop_all()
            return None
        executor.spin_once(timeout_sec=0.05)     # graph events wake it; the timeout bounds a poll
    url = open(url_file).read().strip()
    print(f'play_bag: {VIEW_ANNOUNCEMENT}{url}', file=sys.stderr, flush=True)
    return group, url


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('bag')
    ap.add_argument('--rate', type=float, default=1.0, help='x the recorded pace (default 1)')
    ap.add_argument('--loop', action='store_true', help='play again from the start when done')
    ap.add_argument('--topics', nargs='+', help='only these topics (default: all)')
    ap.add_argument('--start', type=float, default=0.0, help='skip the first S seconds of the bag')
    ap.add_argument('--clock', action='store_true', help='publish /clock from the bag time (not the recorded one)')
    ap.add_argument('--wait-subscribers', action='store_true',
                    help='start only when every topic has a subscriber (else: at once, as ros2 bag play)')
    ap.add_argument('--domain-id', type=int, help='ROS_DOMAIN_ID to play on (default: the environment\'s)')
    ap.add_argument('--view', action='store_true', help='show the bag in the live view (browser), kept up until Ctrl-C')
    ap.add_argument('--view-port', type=int, default=8080, help='port of the live view (0: any free port)')
    args = ap.parse_args(argv)
    if not args.rate > 0:
        ap.error('--rate must be > 0')
    from delta_bringup.player import Player, load
    try:
        types, messages = load(args.bag, args.topics, args.start)
    except BagError as exc:
        print(f'play_bag: {exc}', file=sys.stderr)
        return exit_codes.BAD_INPUT
    if args.view:       # the view draws the robot file's robot: the bag must be of that robot
        from delta_bringup.player import recorded_urdf
        from delta_description import load_robot
        from delta_description.urdf import urdf
        recorded = recorded_urdf(messages)
        if recorded is not None and recorded != urdf(load_robot()):
            print(f'play_bag: {args.bag} was recorded with another robot (its /robot_description differs from '
                  'the reference robot file): the view would draw the wrong robot', file=sys.stderr)
            return exit_codes.BAD_INPUT
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from delta_node_common.middleware import use_middleware_defaults
    use_middleware_defaults()
    stop = {'flag': False}
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.update(flag=True))
    rclpy.init(domain_id=args.domain_id, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node('delta_bag_player')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    view = None
    try:
        player = Player(node, types, clock=args.clock)
        print(f'play_bag: {len(messages)} messages on {len(player.publishers)} topics from {args.bag}', file=sys.stderr)
        if args.view:
            def matched(topic):
                pub = player.publishers.get(topic)
                return pub.get_subscription_count() >= 1 if pub else node.count_subscribers(topic) >= 1
            view = start_view(node, executor, args, stop, matched)
            if view is None:
                return exit_codes.INTERRUPTED if stop['flag'] else exit_codes.NODE_FAILED
        while args.wait_subscribers and not stop['flag'] and not player.subscribed():
            executor.spin_once(timeout_sec=0.05)        # discovery events wake it; the timeout bounds a poll
        while True:
            sent = player.play(messages, args.rate, stop=lambda: stop['flag'],
                               spin_once=lambda t: executor.spin_once(timeout_sec=t))
            print(f'play_bag: sent {sent} messages', file=sys.stderr)
            if not args.loop or stop['flag']:
                break
        if not stop['flag'] and not player.wait_for_delivery():
            print('play_bag: a subscriber did not acknowledge everything within 30 s', file=sys.stderr)
        if view is not None and not stop['flag']:
            group, url = view
            print(f'play_bag: done; {LINGER_ANNOUNCEMENT} at {url} until Ctrl-C', file=sys.stderr, flush=True)
            while not stop['flag'] and group.children[0].alive():
                executor.spin_once(timeout_sec=0.2)
            stop['flag'] = False            # Ctrl-C after a complete playback is the normal end
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        if view is not None:
            view[0].stop_all()
    return exit_codes.INTERRUPTED if stop['flag'] else exit_codes.OK


if __name__ == '__main__':
    sys.exit(main())
