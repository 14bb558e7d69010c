"""ROS 2 node ``delta_view``: the live 3D view in the browser (:mod:`delta_viz.live_view`).

Follows ``/delta/ground_truth`` (pose, path travelled, applied torques),
``/delta/reference`` (reference path), ``/delta/controller_state`` (joint
errors, the active ``controller_type``) and ``/diagnostics`` (the stack's worst
health level and the plant's safe stop, :mod:`delta_viz.health`) and serves a page at
``http://host:port/`` (default ``127.0.0.1:8080``: this host only). The scene
and plots are pushed ``refresh_rate`` times per second of wall clock, whatever
the pace of the run (lockstep runs faster than real time), from the newest
state. With no plant left on the graph (the run ended, or a bag finished
playing) the page stays up with the last state and says so.

``bringup.py --view`` starts it beside the stack; ``play_bag.py BAG --view``
beside a recording. ``url_file`` (optional) receives the page's address once
it is served: the node's own signal that the page is up.
"""
from __future__ import annotations

import delta_node_common  # noqa: F401 - first: an incomplete install then ends in one clear line

import pathlib

import numpy as np
import rclpy  # noqa: F401 - ROS node module
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from delta_description import load_robot
from delta_description.chunks import REFERENCE_LAYOUT, TRUTH_LAYOUT, ChunkError, decode, stamp_ns
from delta_description.names import CONTROLLER_STATE, DIAGNOSTICS, GROUND_TRUTH, REFERENCE, VIEW_NODE
from delta_msgs.msg import ControllerState, PlantGroundTruthChunk, TrackingReferenceChunk
from delta_node_common.main import run_node
from delta_node_common.managed import OK, Diagnostics, serve_endpoints
from delta_node_common.parameters import Param, ParameterError, declare
from delta_node_common.qos import stack_qos
from delta_node_common.throttle import ThrottledLogger

from .health import Health
from .live_view import DEFAULT_PORT, LOOPBACK, LiveView, PortInUse

# the view node's parameters, written once (delta_node_common.parameters)
PARAMETERS = (
    Param('host', LOOPBACK, 'address the page is served on (0.0.0.0: every interface)'),
    Param('port', DEFAULT_PORT, 'TCP port of the page (0: any free port)', low=0, high=65535),
    Param('refresh_rate', 10.0, 'scene and plot updates per second of wall clock', 'Hz', low=0.5, high=60.0),
    Param('window', 5.0, 'sim time shown by the plots', 's', low=0.1, high=3600.0),
    Param('path_every', 10, 'one path point every this many samples', low=1, high=100_000),
    Param('plot_every', 5, 'one plot point every this many controller states', low=1, high=100_000),
    Param('robot_file', '', 'robot YAML (empty: the reference robot)'),
    Param('url_file', '', "write the page's address here once it is served (empty: do not)"),
)


class ViewNode(Node):
    def __init__(self):
        super().__init__(VIEW_NODE)
        self._say = ThrottledLogger(self.get_logger())     # throttled lines without rclpy's per-call cost
        values = declare(self, PARAMETERS)
        robot = load_robot(values['robot_file'] or None)
        try:
            self.view = LiveView(robot, values['host'], values['port'], window_s=values['window'])
        except PortInUse as exc:
            raise ParameterError(f'port = {values["port"]} is not allowed: {exc}') from None
        self.path_every, self.plot_every = values['path_every'], values['plot_every']
        self.pose = None            # newest (t, q, p) not yet drawn
        self.reference: list[np.ndarray] = []
        self.reference_changed = False
        self.samples = self.states = 0
        self.had_plant = False
        self.health = Health()      # wall clock (monotonic): staleness is for a person, like the page
        self.create_subscription(PlantGroundTruthChunk, GROUND_TRUTH, self._on_truth, stack_qos(topic=GROUND_TRUTH))
        self.create_subscription(TrackingReferenceChunk, REFERENCE, self._on_reference, stack_qos(topic=REFERENCE))
        self.create_subscription(ControllerState, CONTROLLER_STATE, self._on_state, stack_qos(topic=CONTROLLER_STATE))
        # /diagnostics is the usual ROS topic, not one of the stack's latched ones: a late view wants the present
        self.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diagnostics,
                                 QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                                            durability=DurabilityPolicy.VOLATILE))
        serve_endpoints(self)
        Diagnostics(self, 'view', lambda: (OK, f'serving {self.view.url}', {'url': self.view.url,
                                                                            'samples drawn': self.samples}))
        # wall clock: the page is for a person, whatever the pace of the run
        self.create_timer(1.0 / values['refresh_rate'], self._refresh, clock=Clock(clock_type=ClockType.STEADY_TIME))
        if values['url_file']:
            pathlib.Path(values['url_file']).write_text(self.view.url + '\n')
        self.get_logger().info(f'live view at {self.view.url}')

    def _decode(self, msg, layout):
        try:
            return decode(msg, layout)
        except ChunkError as exc:
            self._say.warn('dropped chunk', f'dropped chunk: {exc}')
            return None

    def _on_truth(self, msg) -> None:
        chunk = self._decode(msg, TRUTH_LAYOUT)
        if chunk is None or not len(chunk):
            return
        ok = chunk.finite()
        if not ok.any():
            return
        last = np.flatnonzero(ok)[-1]
        self.pose = (chunk.t[last], chunk['joint_position'][last], chunk['ee_position'][last])
        # the path travelled: one point every path_every samples, appended as the chunks come
        picks = np.flatnonzero(ok & ((self.samples + np.arange(len(chunk))) % self.path_every == 0))
        self.samples += len(chunk)
        self.view.add_travelled(chunk['ee_position'][picks])

    def _on_reference(self, msg) -> None:
        chunk = self._decode(msg, REFERENCE_LAYOUT)
        if chunk is None:
            return
        points = chunk['ee_position'][chunk.finite()][::self.path_every]
        self.reference.extend(points)
        self.reference_changed = True

    def _on_state(self, msg) -> None:
        self.states += 1
        if msg.controller_type != self.view.controller:
            self.view.set_controller(msg.controller_type)
        if self.states % self.plot_every:
            return
        error, effort = np.array(msg.error), np.array(msg.effort)
        if error.shape == (3,) and effort.shape == (3,) and np.isfinite(error).all() and np.isfinite(effort).all():
            self.view.add_sample(stamp_ns(msg.header.stamp) * 1e-9, error, effort)

    def _on_diagnostics(self, msg) -> None:
        self.health.update(msg.status)

    def _refresh(self) -> None:
        plant = self.count_publishers(GROUND_TRUTH) > 0
        self.had_plant |= plant
        if plant:
            self.view.set_status('running')
        elif self.had_plant:
            self.view.set_status('run ended: no plant on the graph, showing the last state')
        if self.pose is not None:
            self.view.show_pose(*self.pose)
            self.pose = None
        if self.reference_changed:
            self.view.set_reference_path(np.array(self.reference))
            self.reference_changed = False
        self.view.set_health(self.health.text())       # every refresh: a silent node turns STALE on its own
        self.view.refresh()


def _close(node: ViewNode) -> None:
    node.view.close()


def main(args=None) -> int:
    return run_node(ViewNode, VIEW_NODE, args, on_close=_close)


if __name__ == '__main__':
    raise SystemExit(main())
