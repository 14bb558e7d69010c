"""A CAN bus between the processes of one host: a hub on a Unix socket, and its python-can interface.

Why not python-can's own: ``virtual`` connects buses inside one process only, and
``udp_multicast`` binds every network interface and, measured on these machines, delivered 902 of
1,000 frames sent in a burst. There is no SocketCAN here (no ``vcan`` module). The hub is a
``SOCK_SEQPACKET`` Unix socket: reliable, ordered, one datagram per frame, and nothing leaves the
host (the socket is a file in a private folder). Every frame a client sends goes to every other
client, as on a CAN bus; a client that reads slowly holds the sender (the socket's buffer fills and
``send`` blocks), so no frame is dropped: lost frames would be a bug, and both ends count theirs.

The client is a python-can interface plugin (entry point ``can.interface``: ``delta_hub``), so the
CANopen code is the same on this bus and on a real one::

    can.Bus(interface='delta_hub', channel='/path/to/bus.sock')

The hub runs as a process of its own (``python -m delta_hardware.bus PATH``) so that no physics or
ROS work in another process holds its forwarding under the GIL. No ROS import.
"""
from __future__ import annotations

import argparse
import os
import select
import signal
import socket
import struct
import sys
import threading
import time

import can

INTERFACE = 'delta_hub'         # the python-can interface name (setup.py's entry point)
FRAME = struct.Struct('<IB3x8s')    # id and flags, dlc, data: one datagram per frame
EXTENDED, REMOTE, ERROR_FRAME = 1 << 29, 1 << 30, 1 << 31
ID_MASK = (1 << 29) - 1
READY = 'bus: listening on '    # the hub's start line on stderr, followed by the socket's path


def encode(msg: can.Message) -> bytes:
    word = msg.arbitration_id & ID_MASK
    word |= (EXTENDED if msg.is_extended_id else 0) | (REMOTE if msg.is_remote_frame else 0) \
        | (ERROR_FRAME if msg.is_error_frame else 0)
    return FRAME.pack(word, msg.dlc, bytes(msg.data))


def decode(datagram: bytes, timestamp: float) -> can.Message:
    word, dlc, data = FRAME.unpack(datagram)
    return can.Message(timestamp=timestamp, arbitration_id=word & ID_MASK, is_extended_id=bool(word & EXTENDED),
                       is_remote_frame=bool(word & REMOTE), is_error_frame=bool(word & ERROR_FRAME), dlc=dlc,
                       data=data[:dlc] if not word & REMOTE else None)


class HubBus(can.BusABC):
    """python-can bus on the hub at ``channel`` (the socket's path). Counts ``sent`` and ``received``."""

    def __init__(self, channel: str, can_filters=None, connect_timeout: float = 5.0, **kwargs):
        self.channel_info = f'delta hub at {channel}'
        self.sent = self.received = 0
        self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        deadline = time.monotonic() + connect_timeout
        while True:
            try:
                self._sock.connect(channel)
                break
            except (FileNotFoundError, ConnectionRefusedError) as exc:
                if time.monotonic() > deadline:
                    self._sock.close()
                    raise can.CanInitializationError(f'no CAN hub at {channel}: {exc.strerror}') from None
                # the hub process is starting: its socket appears when it listens
                select.select([], [], [], 0.01)
        self._send_lock = threading.Lock()
        super().__init__(channel=channel, can_filters=can_filters, **kwargs)

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        """Send one frame; wait up to ``timeout`` s (None: for ever) while the hub's buffer is full."""
        datagram = encode(msg)
        with self._send_lock:
            if timeout is not None:
                _, ready, _ = select.select([], [self._sock], [], timeout)
                if not ready:
                    raise can.CanOperationError(f'the CAN hub took no frame for {timeout} s')
            try:
                self._sock.send(datagram)
            except OSError as exc:
                raise can.CanOperationError(f'the CAN hub is gone: {exc}') from None
            self.sent += 1

    def _recv_internal(self, timeout: float | None):
        ready, _, _ = select.select([self._sock], [], [], timeout)
        if not ready:
            return None, False
        try:
            datagram = self._sock.recv(FRAME.size)
        except OSError as exc:
            raise can.CanOperationError(f'the CAN hub is gone: {exc}') from None
        if not datagram:
            raise can.CanOperationError('the CAN hub closed the bus')
        self.received += 1
        return decode(datagram, time.time()), False

    def fileno(self) -> int:
        return self._sock.fileno()

    def shutdown(self) -> None:
        super().shutdown()
        self._sock.close()


class Hub:
    """Forwards every frame a client sends to every other client. ``frames``: frames received."""

    def __init__(self, path: str):
        self.path = path
        self.frames = 0
        self._clients: list[socket.socket] = []
        self._locks: dict[int, threading.Lock] = {}
        self._mutex = threading.Lock()
        self._server = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        self._server.bind(path)
        os.chmod(path, 0o600)
        self._server.listen(16)
        self._closed = False

    def serve_forever(self) -> None:
        while not self._closed:
            try:
                client, _ = self._server.accept()
            except OSError:
                return
            with self._mutex:
                self._clients.append(client)
                self._locks[client.fileno()] = threading.Lock()
            threading.Thread(target=self._forward, args=(client,), name='delta_can_hub', daemon=True).start()

    def _forward(self, client: socket.socket) -> None:
        while True:
            try:
                datagram = client.recv(FRAME.size)
            except OSError:
                datagram = b''
            if not datagram:
                break
            self.frames += 1
            with self._mutex:
                others = [(c, self._locks[c.fileno()]) for c in self._clients if c is not client]
            for other, lock in others:
                with lock:
                    try:
                        other.send(datagram)
                    except OSError:
                        pass            # that client left; its own reader removes it
        with self._mutex:
            if client in self._clients:
                self._clients.remove(client)
        client.close()

    def close(self) -> None:
        self._closed = True
        self._server.close()
        with self._mutex:
            for c in self._clients:
                c.close()
        try:
            os.unlink(self.path)
        except FileNotFoundError:
            pass


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description='The CAN hub: a bus between processes of this host on a Unix socket.')
    ap.add_argument('path', help='the socket file to create (its folder should be private)')
    ap.add_argument('--rt-priority', type=int, default=0, help='SCHED_FIFO priority of the hub (0: off): it is '
                                                               'in the loop, between the master and the drives')
    args = ap.parse_args(argv)
    try:
        hub = Hub(args.path)
    except OSError as exc:
        print(f'bus: cannot listen on {args.path}: {exc.strerror}', file=sys.stderr)
        return 1
    signal.signal(signal.SIGTERM, lambda *_: hub.close())
    signal.signal(signal.SIGINT, lambda *_: hub.close())
    if args.rt_priority:
        from delta_node_common.realtime import enable_realtime      # the forwarding threads inherit it
        print(f'bus: {enable_realtime(args.rt_priority)[1]}', file=sys.stderr)
    print(f'{READY}{args.path}', file=sys.stderr, flush=True)
    thread = threading.Thread(target=hub.serve_forever, daemon=True)
    thread.start()
    while not hub._closed:
        signal.pause() if hasattr(signal, 'pause') else time.sleep(1)
    print(f'bus: closed after {hub.frames} frames', file=sys.stderr, flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
