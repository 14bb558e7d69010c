"""The live view in the browser: scene geometry, the port rule, the node in a real headless
chromium (the page loads, the robot is drawn and moves, the controller shown follows the
controller state, the page outlives the plant) and ``bringup.py --view`` on a machine with no
display.

The browser tests need Debian's chromium (``make test`` installs it as root with apt); without
it they are reported skipped with the reason, never passed.
"""
import os
import pathlib
import signal
import socket
import subprocess
import sys

import numpy as np
import pytest

from conftest import REPO
from delta_description import ikine, load_robot
from delta_description.markers import PARTS, robot_segments
from delta_viz.browser import robot_pixels, shot_until, wait_for_text

ROBOT = load_robot()
REASON_FILE = REPO / '.venv' / 'chromium-unavailable'
# the 3D part of the page (the GUI panel is on the right)
SCENE_CLIP = {'x': 0, 'y': 160, 'width': 660, 'height': 520}
# robot pixels (upper arms and platform) of a drawn robot (about 1,300 in this view), and how many
# change between the two poses of the test (about 1,000)
DRAWN, MOVED = 400, 300
BROWSER_TIMEOUT_MS = 120_000     # bounds a hang only; every wait is for a condition on the page


@pytest.fixture(scope='module')
def browser():
    playwright = pytest.importorskip('playwright.sync_api')
    from delta_viz.browser import chromium_path, launch
    if chromium_path() is None:
        reason = REASON_FILE.read_text().strip() if REASON_FILE.exists() else 'chromium is not on PATH'
        pytest.skip(f'no headless browser: {reason}')
    with playwright.sync_playwright() as pw:
        b = launch(pw, BROWSER_TIMEOUT_MS)
        yield b
        b.close()


# --- without a browser ------------------------------------------------------------------------

def test_a_port_in_use_is_refused_with_one_line_and_0_means_any_free_port():
    from delta_viz.live_view import PortInUse, check_port
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(PortInUse, match=f'port {port} on 127.0.0.1 is in use'):
            check_port('127.0.0.1', port)
    check_port('127.0.0.1', 0)


def test_the_scene_draws_the_kinematics_segments_and_the_paths():
    from delta_viz.live_view import LiveView
    view = LiveView(ROBOT, port=0)
    try:
        assert view.url.startswith('http://127.0.0.1:') and not view.url.endswith(':0/')
        p = np.array([0.03, -0.02, -0.3])
        q = ikine(ROBOT, p)
        view.show_pose(1.25, q, p)
        expected = robot_segments(ROBOT, q, p)
        for name in PARTS:
            assert np.allclose(view.parts[name].points, expected[name], atol=1e-6)   # float32 on the wire
        view.add_travelled([[0, 0, -0.3], [0.01, 0, -0.3], [0.02, 0, -0.3]])
        view.show_pose(1.3, q, p)
        assert view.paths['travelled'].points.shape == (2, 2, 3)
        for k in range(20):
            view.add_sample(0.5 * k, [k, 0, 0], [0, k, 0])
        view.refresh()
        t, e1 = view.error_plot.data[:2]
        assert t[-1] == 9.5 and t[0] >= 9.5 - 5.0           # the plot keeps the last window (5 s)
        assert e1[-1] == 19e3 and view.torque_plot.data[2][-1] == 19    # errors shown in mrad, torques in N m
    finally:
        view.close()


# --- the node in a real browser -----------------------------------------------------------------

def _truth_chunk(t_ns: int, q, p):
    from delta_description.chunks import TRUTH_LAYOUT, encode
    from delta_msgs.msg import PlantGroundTruthChunk
    fields = {name: np.zeros((1, width)) for name, width in TRUTH_LAYOUT.items()}
    fields['joint_position'][0], fields['ee_position'][0] = q, p
    return encode(PlantGroundTruthChunk(), t_ns, 1_000_000, fields, TRUTH_LAYOUT)


@pytest.mark.ros
def test_the_page_draws_the_robot_moving_follows_the_controller_and_outlives_the_plant(ros_graph, browser, tmp_path):
    from delta_msgs.msg import ControllerState
    from delta_msgs.msg import PlantGroundTruthChunk
    from delta_node_common.qos import stack_qos
    from rosutil import spin_until
    url_file = tmp_path / 'url'
    ros_graph.start_module('view', 'delta_viz.view_node', '--ros-args', '-p', 'port:=0', '-p', f'url_file:={url_file}',
                           '-p', 'refresh_rate:=20.0', '-p', 'plot_every:=1')
    node = ros_graph.node
    truth = node.create_publisher(PlantGroundTruthChunk, '/delta/ground_truth', stack_qos(topic='/delta/ground_truth'))
    state = node.create_publisher(ControllerState, '/delta/controller_state', stack_qos(topic='/delta/controller_state'))
    spin_until(ros_graph, lambda: url_file.exists() and truth.get_subscription_count() and state.get_subscription_count(),
               what="the view's page and its subscriptions")
    page = browser.new_page(viewport={'width': 1000, 'height': 700})
    page.goto(url_file.read_text().strip(), timeout=BROWSER_TIMEOUT_MS)

    def publish(t_s: float, p, controller: str):
        q = ikine(ROBOT, p)
        truth.publish(_truth_chunk(int(round(t_s * 1e9)), q, p))
        msg = ControllerState(controller_type=controller, error=[1e-3, -2e-3, 5e-4], effort=[0.1, -0.2, 0.3])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(round(t_s * 1e9)), 1_000_000_000)
        state.publish(msg)

    publish(1.0, [0.0, 0.0, -0.27], 'fosmc')
    wait_for_text(page, 'sim time: 1.00 s')
    wait_for_text(page, 'fosmc')
    wait_for_text(page, 'running')
    first = shot_until(page, SCENE_CLIP, lambda shot: shot.sum() > DRAWN, 'the robot')
    publish(2.0, [0.08, -0.06, -0.33], 'smc')          # another pose, and the controller switched
    wait_for_text(page, 'sim time: 2.00 s')
    wait_for_text(page, 'smc')
    second = shot_until(page, SCENE_CLIP, lambda shot: shot.sum() > DRAWN and (shot != first).sum() > MOVED, 'the robot moved')
    # the plant leaves the graph: the page stays, with the last state, and says so
    node.destroy_publisher(truth)
    wait_for_text(page, 'run ended')
    assert (robot_pixels(page.screenshot(clip=SCENE_CLIP)) != second).sum() < 0.1 * second.sum()
    assert ros_graph.group.children[0].alive()
    page.close()


@pytest.mark.ros
def test_bringup_view_serves_the_page_headless_and_keeps_it_after_the_run(browser, tmp_path):
    env = {k: v for k, v in os.environ.items() if k != 'DISPLAY'}      # no display: nothing may open a window
    proc = subprocess.Popen([sys.executable, str(REPO / 'scripts' / 'bringup.py'), '--duration', '0.5', '--view',
                             '--view-port', '0', '--log-dir', str(tmp_path / 'logs')],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    try:
        from delta_bringup.bringup import announced_view
        url = announced_view(proc.stderr)
        assert url, 'bringup never announced the live view'
        page = browser.new_page(viewport={'width': 1000, 'height': 700})
        page.goto(url, timeout=BROWSER_TIMEOUT_MS)
        wait_for_text(page, 'run ended')
        wait_for_text(page, 'sim time: 0.50 s')
        shot_until(page, SCENE_CLIP, lambda shot: shot.sum() > DRAWN, 'the robot after the run')
        page.close()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, err
        assert 'global norm' in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.ros
def test_a_view_port_in_use_ends_the_node_with_one_line(ros_graph):
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        child = ros_graph.start_module('view', 'delta_viz.view_node', '--ros-args', '-p', f'port:={port}')
        child.popen.wait(timeout=120)
    assert child.popen.returncode == 3
    line = pathlib.Path(child.log_path).read_text().strip().splitlines()[-1]
    assert line.startswith(f'delta_view: bad parameter: port = {port} is not allowed: port {port} on 127.0.0.1 is in use')


# --- the stack's health from /diagnostics (no ROS) ------------------------------------------------

def _status(name, level, message='', **values):
    """A plain stand-in for diagnostic_msgs/DiagnosticStatus (values: key=value, spaces as _)."""
    from types import SimpleNamespace
    kvs = [SimpleNamespace(key=k.replace('_', ' '), value=v) for k, v in values.items()]
    return SimpleNamespace(name=name, level=level, message=message, values=kvs)


class _Clock:
    """Wall time the test sets, s."""

    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_health_keeps_the_latest_status_per_name_and_shows_the_worst_level():
    from delta_viz.health import ERROR, OK, WARN, Health
    health = Health(clock=_Clock())
    assert health.worst() == (None, []) and 'no diagnostics yet' in health.text()
    health.update([_status('delta_plant: plant', b'\x00', 'running'),
                   _status('delta_controller: controller', 1, 'deadline missed 3 times')])
    assert health.worst() == (WARN, [('delta_controller: controller', 'deadline missed 3 times')])
    assert 'WARN' in health.text() and 'deadline missed 3 times' in health.text() and 'running' not in health.text()
    # bytes (as rclpy gives the level) and int levels alike; the latest status of a name replaces its last one
    health.update([_status('delta_trajectory: trajectory', b'\x02', 'reference lost')])
    health.update([_status('delta_controller: controller', b'\x00', 'ok')])
    assert health.worst() == (ERROR, [('delta_trajectory: trajectory', 'reference lost')])
    health.update([_status('delta_trajectory: trajectory', 0, 'ok')])
    level, at = health.worst()
    assert level == OK and [name for name, _ in at] == ['delta_controller: controller', 'delta_plant: plant',
                                                         'delta_trajectory: trajectory']
    assert health.text().startswith('**health:** OK')


def test_health_lists_a_few_short_messages_escaped_and_counts_the_rest():
    from delta_viz.health import MESSAGE_CHARS, NAMES_SHOWN, Health, level_of
    health = Health(clock=_Clock())
    health.update([_status(f'node{k}: part', b'\x02', 'x' * 200) for k in range(NAMES_SHOWN + 2)])
    text = health.text()
    assert text.count('x' * (MESSAGE_CHARS - 1) + '…') == NAMES_SHOWN and '(+2 more)' in text
    health = Health(clock=_Clock())
    health.update([_status('delta_plant: plant', b'\x01', 'torque *limit* <hit>')])
    assert r'torque \*limit\* \<hit\>' in health.text()      # a node's message is not read as Markdown
    assert level_of(b'\x07') == level_of(9) == level_of(b'') == 2      # undefined levels read as ERROR


def test_health_turns_a_silent_name_stale_after_3_s_of_wall_time():
    from delta_viz.health import OK, STALE, STALE_AFTER_S, Health
    clock = _Clock()
    health = Health(clock=clock)
    health.update([_status('delta_plant: plant', b'\x00', 'running'), _status('delta_recorder: recorder', b'\x00', 'ok')])
    clock.t += STALE_AFTER_S - 0.5
    health.update([_status('delta_plant: plant', b'\x00', 'running')])       # the recorder stays silent
    assert health.worst()[0] == OK
    clock.t += 1.0
    assert health.worst() == (STALE, [('delta_recorder: recorder', 'no status for 3.5 s')])
    assert health.text().startswith('**health:** STALE') and 'delta\\_recorder: recorder' in health.text()
    health.update([_status('delta_recorder: recorder', b'\x00', 'ok')])        # heard again: fresh
    assert health.worst()[0] == OK
    health.update([_status('delta_plant: plant', b'\x03', 'engine not stepping')])  # STALE as the node says it
    assert health.worst() == (STALE, [('delta_plant: plant', 'engine not stepping')])


def test_a_latched_safe_stop_is_shown_first_and_goes_when_released():
    from delta_description.names import SAFE_STOP_KEY, SAFE_STOP_LATCHED, SAFE_STOP_RELEASED
    from delta_viz.health import Health
    assert SAFE_STOP_KEY == 'safe stop'                  # _status spells the key with an underscore
    clock = _Clock()
    health = Health(clock=clock)
    health.update([_status('delta_plant: plant', b'\x00', 'running', safe_stop=SAFE_STOP_RELEASED)])
    assert 'SAFE STOP' not in health.text()
    health.update([_status('delta_plant: plant', b'\x02', 'safe stop latched (button)', safe_stop=SAFE_STOP_LATCHED)])
    text = health.text()
    assert text.startswith('### SAFE STOP latched\n\n**health:** ERROR') and 'safe stop latched (button)' in text
    clock.t += 10.0                                      # the plant went silent: the last state stays on the page
    assert health.text().startswith('### SAFE STOP latched\n\n**health:** STALE')
    health.update([_status('delta_plant: plant', b'\x00', 'running', safe_stop=SAFE_STOP_RELEASED)])
    assert 'SAFE STOP' not in health.text()


def test_the_header_shows_the_health_above_the_rest():
    from delta_viz.live_view import LiveView
    view = LiveView(ROBOT, port=0)
    try:
        view.refresh()
        assert view.header.content.startswith('**controller:**')          # no health given: none shown
        view.set_health('### SAFE STOP latched\n\n**health:** ERROR')
        view.refresh()
        assert view.header.content.startswith('### SAFE STOP latched\n\n**health:** ERROR\n\n**controller:**')
    finally:
        view.close()


@pytest.mark.ros
def test_the_page_shows_the_worst_health_the_safe_stop_and_a_silent_node_as_stale(ros_graph, browser, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    from delta_description.names import DIAGNOSTICS, SAFE_STOP_KEY, SAFE_STOP_LATCHED
    from rosutil import spin_until
    url_file = tmp_path / 'url'
    ros_graph.start_module('view', 'delta_viz.view_node', '--ros-args', '-p', 'port:=0', '-p', f'url_file:={url_file}')
    diagnostics = ros_graph.node.create_publisher(
        DiagnosticArray, DIAGNOSTICS,
        QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE))
    spin_until(ros_graph, lambda: url_file.exists() and diagnostics.get_subscription_count(),
               what="the view's page and its /diagnostics subscription")
    page = browser.new_page(viewport={'width': 1000, 'height': 700})
    page.goto(url_file.read_text().strip(), timeout=BROWSER_TIMEOUT_MS)
    # the view reports its own health on /diagnostics too: OK, named after it
    wait_for_text(page, 'health: OK')
    wait_for_text(page, 'view: serving')
    diagnostics.publish(DiagnosticArray(status=[
        DiagnosticStatus(level=DiagnosticStatus.ERROR, name='delta_plant: plant', message='stop button pressed',
                         values=[KeyValue(key=SAFE_STOP_KEY, value=SAFE_STOP_LATCHED)]),
        DiagnosticStatus(level=DiagnosticStatus.WARN, name='delta_controller: controller', message='slow')]))
    wait_for_text(page, 'SAFE STOP latched')
    wait_for_text(page, 'ERROR')
    wait_for_text(page, 'delta_plant: plant: stop button pressed')
    assert 'slow' not in page.evaluate('document.body.innerText')      # only the worst level is listed
    wait_for_text(page, 'STALE')       # nothing more is published: after 3 s of wall time both are stale
    page.close()
