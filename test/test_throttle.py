"""ThrottledLogger: rclpy is asked only for the lines that are printed."""
import math

from delta_node_common.throttle import ThrottledLogger


class Recorder:
    def __init__(self):
        self.lines = []

    def warn(self, text):
        self.lines.append(('warn', text))

    def info(self, text):
        self.lines.append(('info', text))


def test_a_line_prints_at_once_then_at_most_once_per_period_and_once_lines_once():
    now = [100.0]
    logger = Recorder()
    say = ThrottledLogger(logger, clock=lambda: now[0])
    for k in range(2500):                 # 2.5 s of a 1 kHz loop warning on every tick
        now[0] = 100.0 + k * 1e-3
        say.warn('watchdog', f'tick {k}')
        say.info('first', 'waiting', math.inf)
    assert logger.lines == [('warn', 'tick 0'), ('info', 'waiting'), ('warn', 'tick 1000'), ('warn', 'tick 2000')]


def test_lines_are_throttled_by_key_not_by_text():
    now = [0.0]
    logger = Recorder()
    say = ThrottledLogger(logger, clock=lambda: now[0])
    say.warn('a', 'one')
    say.warn('b', 'two')                  # another line: its own period
    say.warn('a', 'three')                # the same line, within its period
    now[0] = 5.0
    say.warn('a', 'four', every_s=10.0)
    now[0] = 10.0
    say.warn('a', 'five', every_s=10.0)
    assert [text for _, text in logger.lines] == ['one', 'two', 'four']
