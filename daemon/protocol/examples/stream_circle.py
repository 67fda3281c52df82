#!/usr/bin/env python3
"""Streams a circle in joint space into qarmd and prints the tracking error.

Start qarmd with a stream socket and `qarmctl start --stream` (docs/streaming.md), then:

    stream_circle.py --socket out/qarmd/stream.sock --seconds 10

The shoulder and elbow trace a circle of radius 0.1 rad around where the arm holds, eased in
and out so the first setpoint starts at rest; one setpoint every 2 ms (500 Hz) on the clock
of this program, positions only: qarmd takes their velocity from them (send() also takes dq and
ddq, each checked in its turn).
"""

import argparse
import math
import sys
import time

import qarm_stream


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--socket", default="/run/qarmd/stream.sock")
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--radius", type=float, default=0.1, help="rad")
    p.add_argument("--period", type=float, default=5.0, help="s per turn")
    p.add_argument("--rate", type=float, default=500.0, help="setpoints per second")
    a = p.parse_args()
    with qarm_stream.Client(a.socket) as c:
        state = None
        deadline = time.monotonic() + 2.0
        while state is None and time.monotonic() < deadline:
            state = c.receive(0.1)
        if state is None:
            sys.exit("no state from qarmd on " + a.socket)
        if state.mode != "following":
            sys.exit("qarmd is not streaming (state %s, stream %s): qarmctl start --stream" % (state.state, state.mode))
        centre = list(state.q_ref)
        w = 2 * math.pi / a.period
        dt = 1.0 / a.rate
        n = int(a.seconds * a.rate)
        start = time.monotonic()
        worst = [0.0] * 4
        for k in range(1, n + 1):
            t = k * dt
            # An ease-in and ease-out of the radius over 1 s (smoothstep), so the stream starts
            # and ends at rest.
            ramp_in = min(1.0, t / 1.0)
            ramp_out = min(1.0, (a.seconds - t) / 1.0)
            s = max(0.0, min(ramp_in, ramp_out))
            r = a.radius * s * s * (3 - 2 * s)
            q = list(centre)
            q[1] = centre[1] + r * math.sin(w * t)
            q[2] = centre[2] + r * (1 - math.cos(w * t))
            c.send(sequence=k, t_s=t, q=q)
            st = c.latest()
            if st is not None:
                for i in range(4):
                    worst[i] = max(worst[i], abs(st.e[i]))
                if k % int(a.rate) == 0:
                    print("t %6.2f  %-9s %-9s |e| %s  bound %s  rejected %d" % (
                        t, st.state, st.mode, " ".join("%.4f" % abs(e) for e in st.e),
                        " ".join("%.4f" % b for b in st.bound), st.rejected), flush=True)
                if st.mode != "following":
                    sys.exit("the stream stopped following: %s, %s" % (st.state, st.mode))
            pause = start + t - time.monotonic()
            if pause > 0:
                time.sleep(pause)
        print("worst |e| [rad]: " + " ".join("%.5f" % e for e in worst))


if __name__ == "__main__":
    main()
