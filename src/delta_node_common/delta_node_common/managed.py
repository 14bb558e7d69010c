"""What makes a node of the stack a managed component of a larger ROS system.

* :class:`ManagedNode`: a ROS 2 lifecycle node (unconfigured -> inactive -> active,
  ``ros2 lifecycle get/set``). Parameters are declared (and checked) in the constructor;
  ``configure`` reads them and the robot and
  creates the publishers, subscriptions and timers (destroyed again at cleanup);
  ``activate`` starts the loop; ``deactivate`` makes the output safe (it always
  succeeds: the publishers are disabled whatever its hook does). With the parameter
  ``autostart`` (default true) a node started alone goes to active by itself, as before
  lifecycle existed; bringup starts the nodes with ``autostart:=false`` and drives them.
* :func:`serve_endpoints`: every node's ``~/get_endpoints`` service
  (delta_msgs/srv/GetEndpoints): its publishers and subscriptions, how many peers each
  has matched now and how many messages each has sent or taken. Bringup activates a run
  only when every endpoint has matched, and checks a recording against the publishers'
  own counts.
* :class:`Diagnostics`: one ``diagnostic_msgs/DiagnosticStatus`` of the node on
  ``/diagnostics`` at 1 Hz of wall time (OK / WARN / ERROR with key values), in every
  lifecycle state, as rqt_robot_monitor and Foxglove's diagnostics panel expect.
"""
from __future__ import annotations

import gc
import time
from typing import Callable

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn
from rclpy.lifecycle.managed_entity import SimpleManagedEntity
from rclpy.publisher import Publisher

from delta_description.names import DIAGNOSTICS, ENDPOINTS_SERVICE

from delta_node_common.log_relay import LogRelay
from delta_node_common import loop_audit
from delta_node_common.parameters import Param, ParameterError, declare
from delta_node_common.realtime import ordinary_policy

# the ROS client library's own topics, which are no part of the stack's run
_INFRASTRUCTURE_TOPICS = ('/rosout', '/parameter_events')

AUTOSTART = Param('autostart', True, 'go through configure and activate by itself at start-up (false: wait '
                  'for a lifecycle manager, e.g. bringup or `ros2 lifecycle set`)')

# DiagnosticStatus levels (the message's byte constants, as plain ints)
OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: 'OK', WARN: 'WARN', ERROR: 'ERROR', STALE: 'STALE'}


class StackPublisher(SimpleManagedEntity, Publisher):
    """A lifecycle publisher that counts what it sent: publishes only while its node is active
    (a publish when inactive is dropped and counted in ``refused``, never sent)."""

    def __init__(self, *args, **kwargs):
        SimpleManagedEntity.__init__(self)
        Publisher.__init__(self, *args, **kwargs)
        self.published = 0
        self.refused = 0

    def publish(self, msg) -> None:
        if self._enabled:
            self.published += 1
            Publisher.publish(self, msg)
        else:
            self.refused += 1


class TransitionFailed(RuntimeError):
    """A lifecycle transition of a node failed; the message says which and why."""


class ManagedNode(LifecycleNode):
    """Base of the stack's lifecycle nodes (see the module docstring).

    Subclasses declare their parameters in ``__init__`` (after calling this one) and
    implement :meth:`configure`, :meth:`activate`, :meth:`deactivate` and, where they
    hold more than the entities made with :meth:`publisher` / :meth:`subscription` /
    :meth:`timer`, :meth:`cleanup`. An exception in a hook fails the transition with one
    error line naming it; the node stays in its previous state.
    """

    def __init__(self, name: str, **kwargs):
        super().__init__(name, **kwargs)
        self.autostart = declare(self, (AUTOSTART,))['autostart']
        self.active = False
        self.failure: BaseException | None = None     # why the last transition failed
        self._owned: list = []                          # made at configure, destroyed at cleanup
        # the loop's log lines: written by a thread of their own (no file I/O in the loop's thread)
        self.log = LogRelay(self.get_logger())
        self.loop_audit = loop_audit.from_environment(name, lambda: self.log.queued)     # DELTA_LOOP_AUDIT_DIR: a check's record
        self._looping = False                           # main() has started the spin loop
        serve_endpoints(self)

    # -- what a subclass implements ------------------------------------------------------
    def configure(self) -> None:
        """Read parameters and the robot; create publishers, subscriptions and timers."""

    def activate(self) -> None:
        """Start the loop (publishers are enabled before this runs)."""

    def deactivate(self) -> None:
        """Make the output safe (publishers are still enabled while this runs)."""

    def cleanup(self) -> None:
        """Release what configure made beyond the owned entities (those go automatically)."""

    # -- entities owned by the configured state --------------------------------------------
    def publisher(self, msg_type, topic: str, qos) -> StackPublisher:
        pub = self.create_publisher(msg_type, topic, qos, publisher_class=StackPublisher)
        self.add_managed_entity(pub)
        self._owned.append(pub)
        return pub

    def subscription(self, msg_type, topic: str, callback, qos, **kwargs):
        sub = self.create_subscription(msg_type, topic, callback, qos, **kwargs)
        self._owned.append(sub)
        return sub

    def timer(self, period_s: float, callback, autostart: bool = True):
        timer = self.create_timer(period_s, callback)
        if not autostart:
            timer.cancel()
        self._owned.append(timer)
        return timer

    def _release(self) -> None:
        for entity in reversed(self._owned):
            if isinstance(entity, Publisher):
                self._managed_entities.discard(entity)
                self.destroy_publisher(entity)
            elif hasattr(entity, 'timer_period_ns'):
                self.destroy_timer(entity)
            else:
                self.destroy_subscription(entity)
        self._owned.clear()

    # -- the lifecycle ------------------------------------------------------------------
    @property
    def state(self) -> str:
        """'unconfigured', 'inactive', 'active' or 'finalized' (or a transition's label)."""
        return self._state_machine.current_state[1]

    def _run(self, what: str, hook: Callable[[], None]) -> TransitionCallbackReturn:
        try:
            with ordinary_policy():         # transition work is not the loop's: not under FIFO
                hook()
        except (Exception, SystemExit) as exc:  # noqa: BLE001 - a failed transition, said in one line
            self.failure = exc
            self.get_logger().error(f'{what} failed: {type(exc).__name__}: {exc}')
            return TransitionCallbackReturn.FAILURE
        self.failure = None
        return TransitionCallbackReturn.SUCCESS

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        result = self._run('configure', self.configure)
        if result != TransitionCallbackReturn.SUCCESS:
            self._run_quietly('cleanup', self.cleanup)      # what configure made before it failed
            self._release()
        return result

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        super().on_activate(state)          # the publishers first: activate may publish
        result = self._run('activate', self.activate)
        if result == TransitionCallbackReturn.SUCCESS:
            self.active = True
            self.get_logger().info('active')
            # what configure and activate built lives until deactivate: out of the cyclic GC's
            # scans, so that a full collection in the 1 kHz loop stays short (main() does the same);
            # a full collection takes tens of ms: not under FIFO
            with ordinary_policy():
                gc.collect()
                gc.freeze()
            self._arm_audit()
        else:
            self._run_quietly('deactivate', self.deactivate)     # back to the safe output
            super().on_deactivate(state)
        return result

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Always succeeds: the publishers are disabled whatever the hook does (the safe output)."""
        if self.loop_audit is not None:
            self.loop_audit.disarm()
        self.active = False
        self._run_quietly('deactivate', self.deactivate)
        super().on_deactivate(state)
        self.get_logger().info('inactive')
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """Always succeeds: the endpoints are destroyed whatever the hook does."""
        self._run_quietly('cleanup', self.cleanup)
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        if state.label == 'active':
            self.on_deactivate(state)
        if state.label in ('active', 'inactive'):
            self.on_cleanup(state)
        return TransitionCallbackReturn.SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        if self.loop_audit is not None:
            self.loop_audit.disarm()
        self.active = False
        self._run_quietly('deactivate', self.deactivate)
        super().on_deactivate(state)
        self._run_quietly('cleanup', self.cleanup)
        self._release()
        return TransitionCallbackReturn.SUCCESS

    def _run_quietly(self, what: str, hook: Callable[[], None]) -> None:
        """A hook on a path that must go on (rollback, deactivate, cleanup): an error is one line."""
        try:
            with ordinary_policy():
                hook()
        except Exception as exc:  # noqa: BLE001 - said in one line; the transition goes on
            self.get_logger().error(f'{what} failed: {type(exc).__name__}: {exc}')

    def loop_started(self) -> None:
        """main() calls this in the loop's thread just before the spin loop: from now on an
        active node's thread is the loop's (the start-up's own work is over)."""
        self._looping = True
        self.log.ordinary_policy()          # main() may have put every thread under SCHED_FIFO
        self._arm_audit()

    def _arm_audit(self) -> None:
        if self.loop_audit is not None and self._looping and self.active:
            self.loop_audit.arm()

    def close_log(self) -> None:
        """At the end of the process: write the log lines still queued and the audit's record."""
        self.log.close()
        if self.loop_audit is not None:
            self.loop_audit.write()

    def bring_up(self) -> None:
        """configure, then activate (``autostart``); raises the hook's error if either fails
        (a ParameterError as itself, so that main() gives its exit status)."""
        for transition in (self.trigger_configure, self.trigger_activate):
            if transition() != TransitionCallbackReturn.SUCCESS:
                if isinstance(self.failure, (ParameterError, SystemExit)):
                    raise self.failure
                raise TransitionFailed(f'{transition.__name__[len("trigger_"):]} failed: {self.failure}')

    def shut_down(self) -> None:
        """At the end of the process: deactivate (the safe output) and shut down, from any state."""
        if self.state in ('unconfigured', 'inactive', 'active'):
            self.trigger_shutdown()


# -- the endpoint report -------------------------------------------------------------------
def endpoints(node, taken: Callable[[str], int] | None = None) -> list[tuple[str, bool, int, int]]:
    """(topic, is_publisher, matched peers, messages) of every endpoint of ``node`` but rclpy's own."""
    rows = []
    for pub in node.publishers:
        topic = pub.topic_name
        if topic not in _INFRASTRUCTURE_TOPICS:
            rows.append((topic, True, pub.get_subscription_count(), getattr(pub, 'published', -1)))
    for sub in node.subscriptions:
        topic = sub.topic_name
        rows.append((topic, False, sub.get_publisher_count(), taken(topic) if taken else -1))
    return rows


def serve_endpoints(node, taken: Callable[[str], int] | None = None):
    """Serve ``~/get_endpoints`` (delta_msgs/srv/GetEndpoints) on ``node``; ``taken(topic)``
    gives the messages a subscription took (the recorder counts them), else -1."""
    from delta_msgs.srv import GetEndpoints

    def answer(_request, response):
        rows = endpoints(node, taken)
        response.topics = [r[0] for r in rows]
        response.is_publisher = [r[1] for r in rows]
        response.matched = [r[2] for r in rows]
        response.messages = [r[3] for r in rows]
        return response
    return node.create_service(GetEndpoints, ENDPOINTS_SERVICE, answer)


# -- diagnostics ---------------------------------------------------------------------------
class Diagnostics:
    """Publish the node's health on ``/diagnostics`` every ``period_s`` of wall time.

    ``status()`` returns (level, message, {key: value}); the status is named
    ``'<node>: <what>'``. A status callback that raises is itself reported as ERROR.
    """

    def __init__(self, node, what: str, status: Callable[[], tuple[int, str, dict]], period_s: float = 1.0):
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        self._types = DiagnosticArray, DiagnosticStatus, KeyValue     # imported once, not in the loop
        self.node, self.status = node, status
        self.name = f'{node.get_name()}: {what}'
        self.pub = node.create_publisher(DiagnosticArray, DIAGNOSTICS,
                                         QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.timer = node.create_timer(period_s, self.publish)
        self.last_wall = time.monotonic()

    def publish(self) -> None:
        DiagnosticArray, DiagnosticStatus, KeyValue = self._types
        try:
            level, message, values = self.status()
        except Exception as exc:  # noqa: BLE001 - health reporting must not take the node down
            level, message, values = ERROR, f'status failed: {type(exc).__name__}: {exc}', {}
        if isinstance(self.node, ManagedNode):
            values = {'lifecycle state': self.node.state, **values}
        msg = DiagnosticArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.status = [DiagnosticStatus(level=bytes([level]), name=self.name, message=message,
                                       hardware_id='delta_robot',
                                       values=[KeyValue(key=k, value=_text(v)) for k, v in values.items()])]
        self.pub.publish(msg)
        self.last_wall = time.monotonic()


def _text(value) -> str:
    if isinstance(value, float):
        return f'{value:.6g}'
    return str(value)


def worst(*levels_and_reasons: tuple[int, str]) -> tuple[int, str]:
    """The highest level of (level, reason) pairs and the reasons at that level, joined ('ok' if none)."""
    top = max((lv for lv, _ in levels_and_reasons), default=OK)
    reasons = [r for lv, r in levels_and_reasons if lv == top and lv != OK]
    return top, '; '.join(reasons) if reasons else 'ok'


class Window:
    """Counters over the last diagnostics period: ``add(name, n)``, then ``take()`` returns and clears them."""

    def __init__(self):
        self.counts: dict[str, float] = {}

    def add(self, name: str, n: float = 1) -> None:
        self.counts[name] = self.counts.get(name, 0) + n

    def take(self) -> dict[str, float]:
        counts, self.counts = self.counts, {}
        return counts
