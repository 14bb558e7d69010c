"""ROS 2 node ``delta_recorder``: records the stack's topics into a rosbag2 bag (rosbags).

Every topic of ``delta_description.names.TOPIC_TYPES`` (joint states,
commands, reference, controller state, ground truth, clock, the motions sent
and their status) is subscribed
raw and its CDR bytes go into the bag unchanged, with the message definitions
(the custom ones from delta_msgs' .msg files) stored alongside. Storage: MCAP
(default, Jazzy's default) or sqlite3. Timestamps: receive time on this
host's clock (ns), as ``ros2 bag record`` does.

SIGINT and SIGTERM end the recording: what the middleware still holds is
taken first, then the bag is closed properly (metadata written), so an
interrupted recording is complete and readable. Every CHECKPOINT_S the
messages so far are put on disk; after SIGKILL the folder lacks
metadata.yaml and ``scripts/recover_bag.py`` rebuilds a bag from it (at most
the last CHECKPOINT_S of messages lost). An output folder that
exists, cannot be created or becomes unwritable is a clear error and a
non-zero exit; what was written before stays readable where the storage
allows (MCAP chunks already flushed, sqlite3 committed rows).
"""
from __future__ import annotations

import delta_node_common  # noqa: F401 - first: an incomplete install then ends in one clear line

import pathlib
import shutil
import sys

import rclpy  # noqa: F401 - ROS node module
from rclpy.node import Node

from delta_node_common.main import run_node
from delta_node_common.managed import ERROR, OK, WARN, Diagnostics, serve_endpoints
from delta_node_common.messages import message_class
from delta_node_common.parameters import Param, ParameterError, declare
from delta_description import exit_codes
from delta_description.names import RECORDER_NODE, TOPIC_TYPES
from delta_node_common.qos import stack_qos

from .bags import STORAGES, BagWriter

EXIT_WRITE_FAILED = exit_codes.WRITE_FAILED
CHECKPOINT_S = 1.0          # how often what was recorded is put on disk (s)


# the recorder's parameters, written once (delta_node_common.parameters)
PARAMETERS = (
    Param('output', '', 'bag folder to create (required; must not exist)'),
    Param('storage', 'mcap', 'rosbag2 storage format', choices=tuple(STORAGES)),
    Param('topics', tuple(TOPIC_TYPES), "topics to record (any of the stack's)"),
    Param('diagnostics.free_disk_warn', 100e6, 'WARN when the bag\'s disk has less free space than this', 'bytes',
          settable=True, low=0.0),
)


class RecorderNode(Node):
    def __init__(self):
        super().__init__(RECORDER_NODE)
        values = declare(self, PARAMETERS)
        output = values['output']
        if not output:
            raise ParameterError('output = \'\' is not allowed: the bag folder to create is required')
        topics = list(values['topics'])
        unknown = [t for t in topics if t not in TOPIC_TYPES]
        if unknown:
            raise ParameterError(f'topics: cannot record {unknown}: known topics are {sorted(TOPIC_TYPES)}')
        self.writer = BagWriter(pathlib.Path(output), values['storage'])
        self.counts = {t: 0 for t in topics}
        self.bytes_written = 0
        self.output = pathlib.Path(output)
        self.failed = None
        self.stop_wall_ns = None            # set at SIGINT/SIGTERM: drain what was sent before
        self.taken_from_before_stop = 0
        for topic in topics:
            msgtype = TOPIC_TYPES[topic]
            self.writer.add_topic(topic, msgtype)
            self.create_subscription(message_class(msgtype), topic,
                                     lambda data, info, t=topic: self._write(t, data, info['source_timestamp']),
                                     stack_qos(topic), raw=True)
        # a killed recorder (SIGKILL, power loss) loses at most the last CHECKPOINT_S of messages:
        # scripts/recover_bag.py rebuilds a bag from what is on disk
        self.create_timer(CHECKPOINT_S, self._checkpoint)
        # bringup compares what this node took per topic with what the publishers sent
        serve_endpoints(self, taken=lambda topic: self.counts.get(topic, -1))
        Diagnostics(self, 'recorder', self._diagnostics)
        self.get_logger().info(f'recording {len(topics)} topics into {output} ({self.writer.storage})')

    def _checkpoint(self) -> None:
        if not self.failed:
            self._guarded(self.writer.checkpoint)

    def _write(self, topic: str, data: bytes, sent_ns: int) -> None:
        if self.failed:
            return
        self._guarded(self.writer.write, topic, self.get_clock().now().nanoseconds, data)
        self.counts[topic] += 1
        self.bytes_written += len(data)
        if self.stop_wall_ns is not None and sent_ns <= self.stop_wall_ns:
            self.taken_from_before_stop += 1
        if self.counts[topic] == 1:
            self.get_logger().info(f'first message on {topic}')

    def _guarded(self, write, *args) -> None:
        """Run a write to the bag; an OSError (disk full, folder gone) ends the node, exit 4."""
        try:
            write(*args)
        except OSError as exc:
            self.failed = f'cannot write to the bag: {exc}'
            self.get_logger().error(self.failed)
            raise SystemExit(EXIT_WRITE_FAILED) from exc

    def _diagnostics(self):
        free = shutil.disk_usage(self.output if self.output.exists() else self.output.parent).free
        values = {'bag': str(self.output), 'messages': sum(self.counts.values()), 'bytes written': self.bytes_written,
                  'free disk (bytes)': free, **{f'messages {t}': n for t, n in self.counts.items()}}
        if self.failed:
            return ERROR, self.failed, values
        if free < self.get_parameter('diagnostics.free_disk_warn').value:
            return WARN, f'only {free / 1e6:.0f} MB free on the bag\'s disk', values
        return OK, f'recording: {values["messages"]} messages', values

    def close(self) -> None:
        try:
            self.writer.close()
        except OSError as exc:
            print(f'{RECORDER_NODE}: closing the bag failed: {exc}', file=sys.stderr)
        total = sum(self.counts.values())
        print(f'{RECORDER_NODE}: wrote {total} messages: ' +
              ', '.join(f'{t} {n}' for t, n in self.counts.items()), file=sys.stderr)


def spin_until_signal_then_drain(node: RecorderNode, quiet_s: float = 0.3, max_drain_s: float = 10.0) -> None:
    """Spin until SIGINT/SIGTERM, then take every message sent before the signal.

    rclpy's own signal handling would shut the context down at once and drop what the
    middleware still holds for us (on a busy machine, hundreds of messages): so the
    signals only set a flag here, and the queues are drained before the bag is closed.
    The drain ends at the first turn that takes only messages sent after the signal
    (the publishers' source timestamps; the stack still runs), after ``quiet_s`` without
    any message, or after ``max_drain_s`` at most.
    """
    import signal as sig
    import time

    from delta_node_common.fast_spin import FastSpinner
    stop = {'flag': False}
    for s in (sig.SIGINT, sig.SIGTERM):
        sig.signal(s, lambda *_: stop.update(flag=True))
    with FastSpinner(node) as spinner:
        while not stop['flag'] and not node.failed:
            spinner.spin_once(0.1)
        node.stop_wall_ns = time.time_ns()
        started = last_message = time.monotonic()
        while not node.failed:
            before_total, before_old = sum(node.counts.values()), node.taken_from_before_stop
            spinner.spin_once(0.05)
            now = time.monotonic()
            took = sum(node.counts.values()) - before_total
            if took:
                last_message = now
                if node.taken_from_before_stop == before_old:
                    break                   # everything taken this turn was sent after the signal
            if now - last_message > quiet_s or now - started > max_drain_s:
                break
    if node.failed:
        raise SystemExit(EXIT_WRITE_FAILED)


def main(args=None) -> int:
    return run_node(RecorderNode, RECORDER_NODE, args, on_close=lambda n: n.close(),
                    spin=spin_until_signal_then_drain, own_signals=True)


if __name__ == '__main__':
    sys.exit(main())
