"""A live 3D view of the robot in the browser, for people without a ROS viewer (no ROS import).

Built on viser (https://viser.studio): a Python library that serves its own
three.js page over a websocket from the wheel, with scene primitives (line
segments) and GUI plots (uPlot), and no cloud service or separate viewer
binary. Why viser and not rerun or the Foxglove SDK: docs/viewing.md.

:class:`LiveView` draws what :mod:`delta_description.markers` computes (the
same kinematics as the plant and the controller): the base, upper arms,
parallelogram rods and platform, the reference path and the path travelled,
plus the joint errors and torques as time series, which controller is
active and the stack's health (:mod:`delta_viz.health`, from ``/diagnostics``). The ROS adapter is :mod:`delta_viz.view_node`; this module is driven
by plain arrays, so it is tested without a graph.
"""
from __future__ import annotations

import collections
import errno
import socket
import threading

import numpy as np

from delta_description.markers import PARTS, STYLE, robot_segments
from delta_description.robot import DeltaRobot

LOOPBACK = '127.0.0.1'
DEFAULT_PORT = 8080


class PortInUse(OSError):
    """The page's port is taken on that address."""


def check_port(host: str, port: int) -> None:
    """Raise :class:`PortInUse` when ``port`` cannot be bound on ``host`` (0: any free port, always fine).

    viser itself would silently move on to the next port; a user who asked for 8080 and got 8081
    would open the wrong page, so the view refuses instead.
    """
    if port == 0:
        return
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind((host, port))
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise PortInUse(f'port {port} on {host} is in use (another view?); choose another, '
                                'or 0 for any free port') from None
            raise


def _rgb255(name: str) -> tuple[int, int, int]:
    return tuple(int(round(255 * c)) for c in STYLE[name][0])


def _polyline(points: np.ndarray) -> np.ndarray:
    """(n, 3) points -> (n - 1, 2, 3) segments joining consecutive points (at least one segment)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(points) < 2:
        points = np.repeat(points[:1] if len(points) else np.zeros((1, 3)), 2, axis=0)
    return np.stack([points[:-1], points[1:]], axis=1)


class History:
    """The last ``window_s`` s of samples (t, 3 values), at most ``points`` of them, for one plot."""

    def __init__(self, window_s: float, points: int):
        self.window_s = window_s
        self.rows: collections.deque = collections.deque(maxlen=points)

    def add(self, t: float, values) -> None:
        self.rows.append((t, *np.asarray(values, dtype=float)))
        while self.rows and self.rows[0][0] < t - self.window_s:
            self.rows.popleft()

    def columns(self) -> tuple[np.ndarray, ...]:
        data = np.array(self.rows, dtype=float).reshape(-1, 4)
        return tuple(data[:, k].copy() for k in range(4))


class LiveView:
    """The page: call :meth:`LiveView.show_pose`, :meth:`LiveView.add_travelled`, :meth:`LiveView.add_sample`, :meth:`LiveView.set_reference_path`,
    :meth:`LiveView.set_controller`, :meth:`LiveView.set_status`, :meth:`LiveView.set_health` from any thread; :meth:`LiveView.refresh` pushes the plots; :meth:`LiveView.close` ends it."""

    def __init__(self, robot: DeltaRobot, host: str = LOOPBACK, port: int = DEFAULT_PORT,
                 window_s: float = 5.0, plot_points: int = 500, path_points: int = 2000):
        import viser       # here, so that the rest of the package imports without it

        check_port(host, port)
        self.robot = robot
        self.server = viser.ViserServer(host=host, port=port, verbose=False)
        self.lock = threading.Lock()
        self.path_points = path_points
        self.travelled: collections.deque = collections.deque(maxlen=path_points)
        self.errors = History(window_s, plot_points)
        self.torques = History(window_s, plot_points)
        self.controller = '?'
        self.status = 'waiting for the stack'
        self.health = ''            # Markdown from delta_viz.health, above the rest (empty: none)
        self.t = 0.0
        self._build_scene()

    @property
    def url(self) -> str:
        return f'http://{self.server.get_host()}:{self.server.get_port()}/'

    def _build_scene(self) -> None:
        scene, gui = self.server.scene, self.server.gui
        scene.set_up_direction('+z')                      # REP-103: z up in delta_base
        home = np.array(self.robot.home_position, dtype=float)
        reach = self.robot.upper_arm_length + self.robot.lower_arm_length
        self.server.initial_camera.look_at = tuple(0.5 * home)
        self.server.initial_camera.position = tuple(0.5 * home + reach * np.array([1.1, -1.1, 0.5]))
        scene.add_grid('/ground', width=reach, height=reach, cell_size=0.05,
                       position=(0.0, 0.0, float(home[2]) - 0.1))
        self.parts = {}
        for name, segments in robot_segments(self.robot, np.zeros(3)).items():
            self.parts[name] = scene.add_line_segments(f'/robot/{name}', segments, _rgb255(name),
                                                       thickness=STYLE[name][1])
        self.paths = {name: scene.add_line_segments(f'/path/{name}', _polyline(home), _rgb255(name),
                                                    thickness=STYLE[name][1])
                      for name in ('reference', 'travelled')}
        self.header = gui.add_markdown(self._header_text())
        self.error_plot = self._plot(gui, self.errors, 'joint error e = theta - theta_d, mrad (x: sim time, s)', 'e')
        self.torque_plot = self._plot(gui, self.torques, 'applied torque, N m (x: sim time, s)', 'tau')

    @staticmethod
    def _plot(gui, history: 'History', title: str, name: str):
        """A uPlot of one History: a line per joint against sim time."""
        colours = ('#d62728', '#2ca02c', '#1f77b4')
        return gui.add_uplot(
            data=history.columns(), title=title,
            series=({'label': 't, s'}, *({'label': f'{name}{i + 1}', 'stroke': c, 'width': 1.5} for i, c in enumerate(colours))),
            scales={'x': {'time': False, 'auto': True}}, axes=({}, {'size': 70}), aspect=2.0)

    def _header_text(self) -> str:
        return (f'{self.health}\n\n' if self.health else '') + (
                f'**controller:** `{self.controller}` &nbsp; **sim time:** {self.t:.2f} s  \n'
                f'**{self.robot.name}** &nbsp; {self.status}')

    def show_pose(self, t: float, q, p) -> None:
        """Draw the robot at joint angles q (rad) with the platform at p (m), sim time t (s)."""
        with self.lock:
            self.t = t
            segments = robot_segments(self.robot, q, p)
            with self.server.atomic():
                for name in PARTS:
                    self.parts[name].points = segments[name]
                self.paths['travelled'].points = _polyline(np.array(self.travelled))

    def add_travelled(self, points) -> None:
        """Append points (n, 3), m, to the path travelled (drawn at the next :meth:`LiveView.show_pose`)."""
        with self.lock:
            self.travelled.extend(np.asarray(points, dtype=float).reshape(-1, 3))

    def set_reference_path(self, points) -> None:
        """The reference path (n, 3), m."""
        with self.lock:
            self.paths['reference'].points = _polyline(np.asarray(points)[-self.path_points:])

    def add_sample(self, t: float, error, torque) -> None:
        """One sample of the joint errors (rad) and applied torques (N m) at sim time t (s)."""
        with self.lock:
            # shown in mrad: uPlot's default ticks round errors of 1e-4 rad to 0
            self.errors.add(t, 1e3 * np.asarray(error, dtype=float))
            self.torques.add(t, torque)

    def set_controller(self, name: str) -> None:
        with self.lock:
            self.controller = name

    def set_status(self, text: str) -> None:
        with self.lock:
            self.status = text

    def set_health(self, markdown: str) -> None:
        """The health lines (:meth:`delta_viz.health.Health.text`), shown first: a latched safe stop is
        why the robot does not move."""
        with self.lock:
            self.health = markdown

    def refresh(self) -> None:
        """Push the plots and the header (a few times per second is plenty for a person)."""
        with self.lock:
            self.error_plot.data = self.errors.columns()
            self.torque_plot.data = self.torques.columns()
            self.header.content = self._header_text()

    def close(self) -> None:
        self.server.stop()
