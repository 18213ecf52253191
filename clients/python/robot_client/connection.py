"""A blocking connection to robot-server: handshake, messages in and out, draining, frame age.

    from robot_client import Connection, Role
    with Connection.open("127.0.0.1", 7200, Role.OBSERVER) as c:
        frame = c.next_frame()
        print(frame.roll_rad)

One connection is one socket with a receive buffer of `RECV_BUFFER_BYTES`, so that a client
that pauses finds tens of frames queued rather than hundreds; `drain` then skips to the newest
(docs/protocol.md, "Slow readers and stale frames").
"""

import socket
import struct
import time

from . import wire
from .wire import Frame, Hello, Role, ServerState, Status, WireError

RECV_BUFFER_BYTES = 16 * 1024
HANDSHAKE_TIMEOUT_S = 5.0


class Closed(ConnectionError):
    """The server closed the connection (`last` holds its final message, if any)."""

    def __init__(self, why, last=None):
        super().__init__(why)
        self.last = last


class Refused(ConnectionError):
    """The server refused the hello."""

    def __init__(self, rejection):
        super().__init__(f"the robot-server (protocol version {rejection.version}) refused the connection: {rejection.reason.name}")
        self.rejection = rejection


class ServerError(RuntimeError):
    """The server reported an error for a request (`code`, `detail`)."""

    def __init__(self, error):
        super().__init__(f"{error.code.name}: {error.detail}")
        self.code = error.code
        self.detail = error.detail


class FrameAge:
    """How old frames are on arrival, from their `time_ns` and the local monotonic clock.

    The clock offset is the smallest seen, allowed to grow by `DRIFT` of elapsed time, as in
    the Rust client (`proto::client::FrameAge`). The first frame counts as fresh.
    """

    DRIFT = 1e-4

    def __init__(self):
        self.offset_ns = None
        self.last_local_ns = 0

    def observe(self, frame_time_ns, now_ns=None):
        """Records a frame received at `now_ns` (default: now); its age in seconds."""
        local = time.monotonic_ns() if now_ns is None else now_ns
        sample = local - frame_time_ns
        if self.offset_ns is None:
            allowed = sample
        else:
            allowed = self.offset_ns + int((local - self.last_local_ns) * self.DRIFT)
        self.offset_ns = min(allowed, sample)
        self.last_local_ns = local
        return (sample - self.offset_ns) / 1e9


def read_message(sock):
    """One whole server message from a plain blocking socket (None if it closed first): for
    tests and tools that speak the protocol without a `Connection`."""
    data = b""
    for need in (2, None):
        if need is None:
            (need,) = struct.unpack(">H", data)
            data = b""
        while len(data) < need:
            chunk = sock.recv(need - len(data))
            if not chunk:
                return None
            data += chunk
    return wire.decode_server(data)


class Connection:
    """An accepted connection. Use `Connection.open`."""

    def __init__(self, sock, welcome):
        self.sock = sock
        self.welcome = welcome
        self.ages = FrameAge()
        self.last_age_s = 0.0
        self._buf = bytearray()
        self._seq = 0

    # ---- setting up ----------------------------------------------------------------

    @classmethod
    def open(cls, host, port, role, token=None, timeout_s=HANDSHAKE_TIMEOUT_S):
        """Connects, sends the hello and waits for the answer (raises `Refused` if refused)."""
        sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECV_BUFFER_BYTES)
            sock.settimeout(timeout_s)
            sock.connect((host, port))
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.sendall(wire.encode(Hello(Role(role), token)))
            conn = cls(sock, None)
            reply = conn.recv(timeout_s)
        except BaseException:
            sock.close()
            raise
        if isinstance(reply, wire.Rejected):
            sock.close()
            raise Refused(reply)
        if not isinstance(reply, wire.Welcome):
            sock.close()
            raise WireError(f"expected the answer to the hello, got {type(reply).__name__}")
        conn.welcome = reply
        return conn

    def close(self):
        self.sock.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---- receiving -----------------------------------------------------------------

    def _frame_from_buffer(self):
        if len(self._buf) < 2:
            return None
        (n,) = struct.unpack(">H", self._buf[:2])
        if n > wire.MAX_FRAME_LEN:
            raise WireError(f"the server sent a frame of {n} bytes; at most {wire.MAX_FRAME_LEN}")
        if len(self._buf) < 2 + n:
            return None
        payload = bytes(self._buf[2 : 2 + n])
        del self._buf[: 2 + n]
        return wire.decode_server(payload)

    def _fill(self, timeout_s):
        self.sock.settimeout(timeout_s)
        try:
            data = self.sock.recv(65536)
        except socket.timeout:
            return False
        except ConnectionResetError as e:
            raise Closed(f"the connection was reset: {e}") from None
        if not data:
            raise Closed("the robot-server closed the connection")
        self._buf += data
        return True

    def recv(self, timeout_s=None):
        """The next message; None if `timeout_s` passes first (None: wait for ever)."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            msg = self._frame_from_buffer()
            if msg is not None:
                if isinstance(msg, Frame):
                    self.last_age_s = self.ages.observe(msg.time_ns)
                return msg
            left = None
            if deadline is not None:
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
            if not self._fill(left):
                return None

    def drain(self):
        """Reads everything already received, without waiting.

        Returns (newest frame or None, number of frames read, other messages in order): after
        a pause, act on the newest frame, never on the ones that queued behind it.
        """
        newest, frames, other = None, 0, []
        self.sock.setblocking(False)
        try:
            while True:
                try:
                    data = self.sock.recv(65536)
                except (BlockingIOError, InterruptedError):
                    break
                if not data:
                    raise Closed("the robot-server closed the connection")
                self._buf += data
        finally:
            self.sock.setblocking(True)
        while (msg := self._frame_from_buffer()) is not None:
            if isinstance(msg, Frame):
                newest, frames = msg, frames + 1
            else:
                other.append(msg)
        if newest is not None:
            self.last_age_s = self.ages.observe(newest.time_ns)
        return newest, frames, other

    def wait_for(self, predicate, timeout_s):
        """Reads until `predicate(msg)` is true and returns that message (TimeoutError if not)."""
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            msg = self.recv(left) if left > 0 else None
            if msg is None:
                raise TimeoutError(f"no matching message within {timeout_s} s")
            if predicate(msg):
                return msg

    def next_frame(self, timeout_s=1.0):
        """The next sensor frame, skipping other messages."""
        return self.wait_for(lambda m: isinstance(m, Frame), timeout_s)

    def fresh_frame(self, max_age_s=0.010, wait_s=0.020):
        """Drains, then waits up to `wait_s` for a frame younger than `max_age_s`.

        Returns (frame, age_s); the frame may still be older than `max_age_s` if none came.
        """
        frame, _, other = self.drain()
        for m in other:
            if isinstance(m, wire.Error):
                raise ServerError(m)
        age = self.last_age_s if frame is not None else float("inf")
        deadline = time.monotonic() + wait_s
        while age > max_age_s and time.monotonic() < deadline:
            msg = self.recv(max(0.0, deadline - time.monotonic()))
            if isinstance(msg, Frame):
                frame, age = msg, self.last_age_s
        return frame, age

    # ---- sending -------------------------------------------------------------------

    def send(self, msg):
        """Sends one message (WireError if it breaks the protocol's rules: nothing is sent)."""
        self.sock.sendall(wire.encode(msg))

    def arm(self):
        self.send(wire.Arm())

    def disarm(self):
        self.send(wire.Disarm())

    def ping(self, nonce):
        self.send(wire.Ping(nonce))

    def request_status(self, timeout_s=1.0):
        """Asks for the status and returns it."""
        self.send(wire.StatusRequest())
        return self.wait_for(lambda m: isinstance(m, Status), timeout_s)

    def command(self, target_rad, horizon_us=8000):
        """Sends the targets with the next sequence number (from 1); returns that number."""
        self._seq += 1
        self.send(wire.Command(self._seq, horizon_us, list(target_rad)))
        return self._seq

    def wait_state(self, state, timeout_s=5.0):
        """Waits for a frame in `state` and returns it."""
        return self.wait_for(lambda m: isinstance(m, Frame) and m.state == ServerState(state), timeout_s)
