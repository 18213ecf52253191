"""A Python client for robot-server, standard library only, written from docs/protocol.md.

`Connection.open(host, port, role, token)` hand-shakes as the controller or an observer;
then `recv`, `next_frame`, `drain`, `fresh_frame`, `request_status`, `ping`, `arm`, `disarm`
and `command`. `robot_client.wire` is the wire format itself, `robot_client.joints` the
joints and their limits.
"""

from .connection import Closed, Connection, FrameAge, Refused, ServerError
from .joints import JOINTS, NAMES, clamped, index
from .wire import (
    PROTOCOL_VERSION,
    BackendKind,
    ErrorCode,
    Fault,
    Frame,
    RejectReason,
    Role,
    ServerState,
    Status,
    WireError,
)

__all__ = [
    "BackendKind",
    "Closed",
    "Connection",
    "ErrorCode",
    "Fault",
    "Frame",
    "FrameAge",
    "JOINTS",
    "NAMES",
    "PROTOCOL_VERSION",
    "Refused",
    "RejectReason",
    "Role",
    "ServerError",
    "ServerState",
    "Status",
    "WireError",
    "clamped",
    "index",
]
