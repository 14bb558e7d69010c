"""Wait for the ROS graph by discovery (never by sleeping a fixed time)."""
from __future__ import annotations

import time
from typing import Callable, Iterable

import rclpy
from rclpy.node import Node


# What is awaited here is an event (a node or an endpoint joining); the timeout only bounds a hang,
# so it is generous: a loaded machine starts processes slowly.
HANG_TIMEOUT_S = 180.0


class GraphTimeout(TimeoutError):
    """What was awaited did not appear in the graph in time; the message says what is missing."""


def spin_until(node: Node, done: Callable[[], bool], timeout: float, describe: Callable[[], str],
                abort: Callable[[], str | None] | None = None) -> None:
    deadline = time.monotonic() + timeout
    executor = rclpy.executors.SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    try:
        while not done():
            if abort is not None:
                reason = abort()
                if reason:
                    raise GraphTimeout(reason)
            if time.monotonic() > deadline:
                raise GraphTimeout(f'after {timeout:.1f} s: {describe()}')
            # graph events wake the executor; the short timeout bounds the wait for a poll
            executor.spin_once(timeout_sec=0.05)
    finally:
        executor.remove_node(node)


def wait_for_nodes(node: Node, names: Iterable[str], timeout: float = HANG_TIMEOUT_S,
                   abort: Callable[[], str | None] | None = None) -> None:
    """Block until every node name (without namespace) is discovered.

    ``abort`` is polled and may return a reason to give up early (e.g. a child died).
    """
    wanted = set(names)

    def missing() -> set[str]:
        return wanted - {n for n, _ in node.get_node_names_and_namespaces()}

    spin_until(node, lambda: not missing(), timeout,
                lambda: f'nodes not discovered: {sorted(missing())}', abort)


def wait_for_topic(node: Node, topic: str, publishers: int = 1, subscribers: int = 0,
                   timeout: float = HANG_TIMEOUT_S) -> None:
    """Block until ``topic`` has at least this many publishers and subscribers."""
    def ok() -> bool:
        return (node.count_publishers(topic) >= publishers
                and node.count_subscribers(topic) >= subscribers)

    spin_until(node, ok, timeout,
                lambda: (f'topic {topic}: {node.count_publishers(topic)} publisher(s), '
                         f'{node.count_subscribers(topic)} subscriber(s); wanted '
                         f'{publishers} and {subscribers}'))
