"""A spin loop for one node whose hot path is a subscription or a timer at 1 kHz.

Why: rclpy's SingleThreadedExecutor rebuilds its wait set in Python on every
``spin_once`` (walks every entity of the node: ~10 parameter and type services,
QoS event waitables, timers, subscriptions). Measured on this machine that costs
more CPU per lockstep step than the plant's or the controller's own callback.

This loop keeps one ``WaitSet`` (the C++ object rclpy's executor and
``rclpy.wait_for_message`` use), refills it with the node's subscriptions,
timers, services and clients each turn (a few pybind calls), and:

- runs ready subscriptions, then ready timers, itself, with the same callbacks
  the executor would call;
- hands anything else that is ready (a parameter service request, a client
  response) to a SingleThreadedExecutor for one ``spin_once``;
- lets that executor look at everything once every ``housekeeping_s`` anyway,
  for the entities the loop does not wait on (QoS event waitables).

So ``ros2 param set`` and every other service behave as with ``rclpy.spin``.
A ready subscription is drained (up to ``MAX_TAKE`` messages per turn), so a
burst costs one wake-up. Nodes with guard conditions or coroutine callbacks
are spun with ``rclpy.spin`` instead (the loop would not know how to run them).
"""
from __future__ import annotations

import inspect
import time
from contextlib import ExitStack

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.signals import SignalHandlerGuardCondition
from rclpy.subscription import Subscription


MAX_TAKE = 64


def _plain(callback) -> bool:
    return not inspect.iscoroutinefunction(callback)


def supported(node) -> bool:
    """Whether :class:`FastSpinner` can run this node (else use ``rclpy.spin``)."""
    if list(node.guards):
        return False
    return all(_plain(s.callback) for s in node.subscriptions) and all(_plain(t.callback) for t in node.timers)


def _entities(node):
    return list(node.subscriptions), list(node.timers), list(node.services), list(node.clients)


class FastSpinner:
    """``spin_once`` for one node, through one reused wait set (see the module docstring).

    Use as a context manager; it holds the node's handles while open.
    """

    def __init__(self, node, housekeeping_s: float = 0.1, max_take: int = MAX_TAKE):
        if not supported(node):
            raise ValueError(f'node {node.get_name()} has guard conditions or coroutine callbacks: use rclpy.spin')
        self.node = node
        self.context = node.context
        self.housekeeping_s = housekeeping_s
        self.max_take = max_take
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(node)
        self._sigint = SignalHandlerGuardCondition(context=node.context)
        self._stack = None
        self._next_housekeeping = time.monotonic() + housekeeping_s

    def __enter__(self):
        self._open()
        return self

    def __exit__(self, *exc):
        self._close()
        self._sigint.destroy()
        self._executor.shutdown(timeout_sec=0)
        return False

    def _open(self) -> None:
        self._entities = _entities(self.node)
        subs, timers, services, clients = self._entities
        self._stack = ExitStack()
        # hold every handle while open (the executor holds them per turn)
        for entity in subs + timers + services + clients + [self._sigint]:
            self._stack.enter_context(entity.handle)
        self._stack.enter_context(self.context.handle)
        self._wait_set = _rclpy.WaitSet(len(subs), 1, len(timers), len(clients), len(services), 0,
                                        self.context.handle)
        self._subs = [(s.handle.pointer, s.handle, s.msg_type, s.raw, s.callback,
                       s._callback_type is not Subscription.CallbackType.MessageOnly) for s in subs]
        self._timers = [(t.handle.pointer, t.handle, t.callback) for t in timers]

    def _close(self) -> None:
        if self._stack is not None:
            self._stack.close()
            self._stack = None

    def spin_once(self, timeout_sec: float) -> None:
        """Wait up to ``timeout_sec`` for work, do all that is ready; ExternalShutdownException at shutdown."""
        try:
            self._spin_once(timeout_sec)
        except (ExternalShutdownException, SystemExit, KeyboardInterrupt):
            raise
        except Exception:
            # a shutdown (SIGINT) that lands while the middleware is mid-call surfaces as whatever
            # the binding raises (seen: RuntimeError 'Unable to convert call argument'): it is a shutdown
            if not self.context.ok():
                raise ExternalShutdownException() from None
            raise

    def _spin_once(self, timeout_sec: float) -> None:
        context = self.context
        if not context.ok():
            raise ExternalShutdownException()
        subs, timers, services, clients = self._entities
        wait_set = self._wait_set
        wait_set.clear_entities()
        for _ptr, handle, *_ in self._subs:
            wait_set.add_subscription(handle)
        for _ptr, handle, _cb in self._timers:
            wait_set.add_timer(handle)
        for c in clients:
            wait_set.add_client(c.handle)
        for v in services:
            wait_set.add_service(v.handle)
        wait_set.add_guard_condition(self._sigint.handle)
        wait_set.wait(int(min(timeout_sec, self.housekeeping_s) * 1e9))
        if not context.ok():
            raise ExternalShutdownException()
        # messages before timers: a timer that comes due together with a message sees it (the
        # realtime plant's tick applies a command that arrived just before it, not the one before)
        ready = wait_set.get_ready_entities('subscription')
        for ptr, handle, msg_type, raw, callback, with_info in self._subs:
            if ptr in ready:
                for _ in range(self.max_take):
                    taken = handle.take_message(msg_type, raw)
                    if taken is None:
                        break
                    if with_info:
                        callback(*taken)
                    else:
                        callback(taken[0])
        if timers:
            ready = wait_set.get_ready_entities('timer')
            for ptr, handle, callback in self._timers:
                if ptr in ready and handle.is_timer_ready():
                    handle.call_timer()
                    callback()
        other_ready = (wait_set.get_ready_entities('service') if services else ()) or \
            (wait_set.get_ready_entities('client') if clients else ())
        now = time.monotonic()
        if other_ready or now >= self._next_housekeeping:
            self._executor.spin_once(timeout_sec=0)
            self._next_housekeeping = now + self.housekeeping_s
            if _entities(self.node) != self._entities:     # the node gained or lost an entity
                self._close()
                self._open()


def spin_fast(node, housekeeping_s: float = 0.1) -> None:
    """Spin ``node`` until its context shuts down (raises ExternalShutdownException then)."""
    if not supported(node):
        rclpy.spin(node)
        return
    with FastSpinner(node, housekeeping_s) as spinner:
        while True:
            spinner.spin_once(housekeeping_s)
