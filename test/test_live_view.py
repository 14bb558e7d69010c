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
