"""The loop's log lines go through a thread of their own: in order, none lost silently, and the
loop's side touches no file (delta_node_common.log_relay)."""
import sys
import threading

from rclpy.logging import LoggingSeverity

from delta_node_common.log_relay import LogRelay


class FakeLogger:
    name = 'delta_test'

    def __init__(self, level=LoggingSeverity.INFO):
        self.level = level

    def is_enabled_for(self, severity):
        return severity >= self.level


class Gate:
    """An emit that blocks until opened, recording every line it is given."""

    def __init__(self):
        self.lines, self.open, self.entered = [], threading.Event(), threading.Event()

    def __call__(self, severity, name, text, function, path, line):
        self.entered.set()
        self.open.wait()
        self.lines.append((severity, name, text, function, path, line))


def test_lines_arrive_in_order_with_their_call_site_and_close_drains_them():
    gate = Gate()
    gate.open.set()
    relay = LogRelay(FakeLogger(), emit=gate)
    for i in range(50):
        relay.warn(f'line {i}')
    relay.info('last')
    relay.close()
    assert [t for _s, _n, t, *_ in gate.lines] == [f'line {i}' for i in range(50)] + ['last']
    severity, name, _t, function, path, line = gate.lines[0]
    assert (severity, name) == (LoggingSeverity.WARN, 'delta_test')
    assert function == 'test_lines_arrive_in_order_with_their_call_site_and_close_drains_them'
    assert path == __file__ and line > 0
    relay.error('after close')              # written by the caller: nothing is lost after close
    assert gate.lines[-1][2] == 'after close'


def test_a_full_queue_counts_what_it_dropped_and_says_so():
    gate = Gate()
    relay = LogRelay(FakeLogger(), capacity=10, emit=gate)
    relay.warn('first')
    assert gate.entered.wait(60)            # the relay's thread holds 'first' at the closed gate
    for i in range(25):
        relay.warn(f'burst {i}')
    assert relay.dropped == 25 - 9          # 'first' and 9 more fill the 10 places
    gate.open.set()
    relay.close()
    texts = [t for _s, _n, t, *_ in gate.lines]
    # the count is said as soon as the line being written when they were dropped is out
    assert texts == ['first', '16 log line(s) dropped: more than 10 waiting'] + [f'burst {i}' for i in range(9)]


def test_a_disabled_severity_is_not_emitted():
    gate = Gate()
    gate.open.set()
    relay = LogRelay(FakeLogger(level=LoggingSeverity.WARN), emit=gate)
    relay.info('quiet')
    relay.warn('loud')
    relay.close()
    assert [t for _s, _n, t, *_ in gate.lines] == ['loud']


def test_the_callers_side_opens_no_file():
    seen = []
    me = threading.get_ident()

    def hook(event, args):
        if event in ('open', 'import') and threading.get_ident() == me and armed:
            seen.append((event, args[0] if args else None))
    armed = False
    sys.addaudithook(hook)
    gate = Gate()
    gate.open.set()
    relay = LogRelay(FakeLogger(), emit=gate)
    armed = True
    for i in range(100):
        relay.warn(f'line {i}')
    armed = False
    relay.close()
    assert seen == []
    assert len(gate.lines) == 100
