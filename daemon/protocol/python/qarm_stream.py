"""A client of qarmd's setpoint stream (docs/streaming.md), standard library only.

    import qarm_stream
    with qarm_stream.Client("/run/qarmd/stream.sock") as c:
        c.send(sequence=1, t_s=0.0, q=[0, 0.3, 0.3, 0])
        state = c.receive(timeout_s=0.01)
        if state: print(state.e)

The layout is version 1: a setpoint is 128 bytes, a state 232, little-endian; the same as
qarm/stream/stream_layout.hpp.
"""

import socket
import struct
import time
from collections import namedtuple

VERSION = 1
SETPOINT_TYPE = 1
STATE_TYPE = 2
JOINTS = 4
HAS_VELOCITY = 1
HAS_ACCELERATION = 2

_SETPOINT = struct.Struct("<HHIQdQ4d4d4d")
_STATE = struct.Struct("<HHIQQdII4d4d4d4d4d4d")
assert _SETPOINT.size == 128 and _STATE.size == 232

STATES = ("initialising", "ready", "running", "holding", "stopping", "fault", "reflex")
MODES = ("off", "following", "slowing", "held")

State = namedtuple("State", "state cycle sequence t_s mode rejected q dq q_ref e bound tau")


def encode_setpoint(sequence, t_s, q, dq=None, ddq=None, sent_ns=None):
    """One setpoint's 128 bytes; dq and ddq are optional (qarmd then takes them from the positions)."""
    flags = (HAS_VELOCITY if dq is not None else 0) | (HAS_ACCELERATION if ddq is not None else 0)
    zeros = [0.0] * JOINTS
    return _SETPOINT.pack(VERSION, SETPOINT_TYPE, flags, sequence, float(t_s),
                          time.monotonic_ns() if sent_ns is None else sent_ns,
                          *[float(v) for v in q], *[float(v) for v in (zeros if dq is None else dq)],
                          *[float(v) for v in (zeros if ddq is None else ddq)])


def decode_state(data):
    """A State from 232 bytes, or None if they are not a version 1 state."""
    if len(data) != _STATE.size:
        return None
    f = _STATE.unpack(data)
    if f[0] != VERSION or f[1] != STATE_TYPE:
        return None
    joints = [list(f[8 + 4 * k:12 + 4 * k]) for k in range(6)]
    state = STATES[f[2]] if f[2] < len(STATES) else str(f[2])
    mode = MODES[f[6]] if f[6] < len(MODES) else str(f[6])
    return State(state, f[3], f[4], f[5], mode, f[7], *joints)


class Client:
    """One connection to the stream socket (Unix SOCK_SEQPACKET)."""

    def __init__(self, path):
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        self.sock.connect(path)

    def send(self, sequence, t_s, q, dq=None, ddq=None):
        self.sock.send(encode_setpoint(sequence, t_s, q, dq, ddq))

    def receive(self, timeout_s=0.0):
        """The next state within timeout_s, or None; raises ConnectionError when qarmd closed it."""
        self.sock.settimeout(timeout_s if timeout_s > 0 else 0.0)
        try:
            data = self.sock.recv(512)
        except (BlockingIOError, socket.timeout):
            return None
        if not data:
            raise ConnectionError("qarmd closed the stream")
        return decode_state(data)

    def latest(self):
        """The newest state waiting, dropping older ones; None when none waits."""
        newest = None
        while True:
            s = self.receive(0.0)
            if s is None:
                return newest
            newest = s

    def close(self):
        self.sock.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
