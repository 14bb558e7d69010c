"""Bringup as the stack's lifecycle manager: transitions, the start that waits for every match,
and the count of what a recording must hold.

Each node of the stack serves ``~/get_endpoints`` (delta_node_common.managed): its
publishers and subscriptions with the peers each has matched *now* (the middleware's
own matching, not discovery: a subscriber that is in the graph may not yet receive) and
the messages each has sent or taken. A run is activated only when, for every topic
with endpoints in the group, every publisher has matched every subscription and every
subscription every publisher; after the run the recorder's taken counts are compared
with the publishers' sent counts.
"""
from __future__ import annotations

from typing import Callable, Iterable

from delta_description.names import ENDPOINTS_SERVICE

from .graph import HANG_TIMEOUT_S, GraphTimeout, spin_until

# ROS 2 lifecycle transitions by label (lifecycle_msgs/msg/Transition)
TRANSITIONS = ('configure', 'activate', 'deactivate', 'cleanup', 'shutdown')


class TransitionRefused(RuntimeError):
    """A node answered a transition with success = false."""


class Supervisor:
    """Lifecycle and endpoint clients for the nodes of one bringup (its own ``node`` spins them)."""

    def __init__(self, node, managed: Iterable[str], reporting: Iterable[str],
                 abort: Callable[[], str | None] | None = None):
        from delta_msgs.srv import GetEndpoints
        from lifecycle_msgs.srv import ChangeState, GetState
        self.node, self.abort = node, abort
        self.managed = list(managed)
        self.reporting = list(reporting)
        self._change = {n: node.create_client(ChangeState, f'/{n}/change_state') for n in self.managed}
        self._get_state = {n: node.create_client(GetState, f'/{n}/get_state') for n in self.managed}
        self._endpoints = {n: node.create_client(GetEndpoints, f'/{n}/{ENDPOINTS_SERVICE[2:]}') for n in reporting}

    def _call(self, client, request, what: str, timeout: float = HANG_TIMEOUT_S):
        spin_until(self.node, client.service_is_ready, timeout, lambda: f'{what}: service not available', self.abort)
        future = client.call_async(request)
        spin_until(self.node, future.done, timeout, lambda: f'{what}: no answer', self.abort)
        if future.exception() is not None:
            raise GraphTimeout(f'{what}: {future.exception()}')
        return future.result()

    def state(self, name: str) -> str:
        from lifecycle_msgs.srv import GetState
        return self._call(self._get_state[name], GetState.Request(), f'{name} get_state').current_state.label

    def transition(self, name: str, label: str) -> None:
        """Ask ``name`` for a lifecycle transition; TransitionRefused if it answers failure."""
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState
        ids = {'configure': Transition.TRANSITION_CONFIGURE, 'activate': Transition.TRANSITION_ACTIVATE,
               'deactivate': Transition.TRANSITION_DEACTIVATE, 'cleanup': Transition.TRANSITION_CLEANUP}
        request = ChangeState.Request(transition=Transition(id=ids[label]))
        if not self._call(self._change[name], request, f'{name} {label}').success:
            raise TransitionRefused(f'{name} refused to {label}')

    def endpoints(self, name: str) -> list[tuple[str, bool, int, int]]:
        """(topic, is_publisher, matched, messages) of every endpoint of ``name``."""
        from delta_msgs.srv import GetEndpoints
        r = self._call(self._endpoints[name], GetEndpoints.Request(), f'{name} get_endpoints')
        return list(zip(r.topics, r.is_publisher, r.matched, r.messages))

    def all_endpoints(self) -> dict[str, list]:
        return {name: self.endpoints(name) for name in self._endpoints}

    def wait_until_matched(self, own: list[tuple[str, bool, int, int]] | Callable[[], list] = (),
                           timeout: float = HANG_TIMEOUT_S) -> None:
        """Block until every endpoint of the group (and bringup's ``own``) has matched all its peers."""
        missing: list[str] = []

        def matched() -> bool:
            rows = self.all_endpoints()
            rows['bringup'] = own() if callable(own) else list(own)
            missing[:] = unmatched(rows)
            return not missing
        spin_until(self.node, matched, timeout, lambda: 'not matched: ' + '; '.join(missing[:6]), self.abort)


def unmatched(rows: dict[str, list[tuple[str, bool, int, int]]]) -> list[str]:
    """Which endpoints have matched fewer peers than the group holds (empty: all matched).

    ``rows``: {node: [(topic, is_publisher, matched, messages)]}. A publisher must have matched
    every subscription of its topic in the group, a subscription every publisher.
    """
    pubs: dict[str, int] = {}
    subs: dict[str, int] = {}
    for endpoints in rows.values():
        for topic, is_pub, _m, _n in endpoints:
            (pubs if is_pub else subs)[topic] = (pubs if is_pub else subs).get(topic, 0) + 1
    short = []
    for node, endpoints in rows.items():
        for topic, is_pub, matched, _n in endpoints:
            peers = subs.get(topic, 0) if is_pub else pubs.get(topic, 0)
            if matched < peers:
                short.append(f'{node} {"publisher" if is_pub else "subscription"} {topic}: {matched} of {peers}')
    return short


def published_counts(rows: dict[str, list[tuple[str, bool, int, int]]]) -> dict[str, int]:
    """Messages sent per topic by the publishers that count them (a -1 count is left out)."""
    sent: dict[str, int] = {}
    for endpoints in rows.values():
        for topic, is_pub, _m, messages in endpoints:
            if is_pub and messages >= 0:
                sent[topic] = sent.get(topic, 0) + messages
    return sent


def shortfall(sent: dict[str, int], recorded: dict[str, int]) -> dict[str, tuple[int, int]]:
    """{topic: (recorded, sent)} for every recorded topic that holds fewer messages than were sent."""
    return {t: (recorded.get(t, 0), n) for t, n in sent.items() if t in recorded and recorded[t] < n}
