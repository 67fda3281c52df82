#!/usr/bin/python3
"""A live view of qarmd: per joint the tracking error inside its envelope and the velocity
against c_2, scrolling, with the state shaded and faults marked.

Reads qarmd's command socket (`tail`, up to 50 Hz, the same lines `qarmctl tail --json` prints),
so it can watch while a program drives the arm through the setpoint stream (which has one
client, the one that drives).

    scripts/live_plot.py --socket out/qarmd/qarmd.sock            # a window, until closed
    scripts/live_plot.py --socket S --frames out/live --count 10  # headless: PNG frames (Agg)

Debian's python3-matplotlib; standard library otherwise.
"""

import argparse
import collections
import json
import socket
import sys
import time
from pathlib import Path

import matplotlib

STATE_COLOURS = {"running": None, "holding": "#dde8f7", "stopping": "#f7ecd5", "ready": "#eeeeee",
                 "fault": "#f7d5d5", "initialising": "#eeeeee"}


class Tail:
    """qarmd's tail stream on its command socket: one JSON object per line."""

    def __init__(self, path, rate_hz):
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        self.sock.connect(path)
        self.buffer = b""
        self.status = self.request({"cmd": "status"})["status"]
        reply = self.request({"cmd": "tail", "rate_hz": rate_hz})
        if not reply.get("ok"):
            sys.exit("qarmd refused the tail: " + reply.get("error", "?"))
        self.sock.setblocking(False)

    def request(self, body):
        self.sock.sendall((json.dumps(body) + "\n").encode())
        while b"\n" not in self.buffer:
            chunk = self.sock.recv(65536)
            if not chunk:
                sys.exit("qarmd closed the connection")
            self.buffer += chunk
        line, self.buffer = self.buffer.split(b"\n", 1)
        return json.loads(line)

    def lines(self):
        """Every whole line waiting, without blocking."""
        try:
            while True:
                chunk = self.sock.recv(65536)
                if not chunk:
                    raise ConnectionError("qarmd closed the connection")
                self.buffer += chunk
        except BlockingIOError:
            pass
        *whole, self.buffer = self.buffer.split(b"\n")
        return [json.loads(w) for w in whole if w.strip()]


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--socket", default="/run/qarmd/qarmd.sock")
    p.add_argument("--rate", type=float, default=50.0, help="lines per second (0.1 to 50)")
    p.add_argument("--window", type=float, default=10.0, help="seconds shown")
    p.add_argument("--frames", help="headless: write PNG frames into this directory")
    p.add_argument("--count", type=int, default=10, help="headless: this many frames")
    p.add_argument("--fps", type=float, default=5.0, help="headless: frames per second")
    a = p.parse_args()
    if a.frames:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: E402 (after the backend is chosen)

    tail = Tail(a.socket, a.rate)
    joints = len(tail.status["joints"])
    # The x axis is the loop's own time (cycle x period): the run time t stops with the torque off
    # and starts at 0 with each run.
    period = tail.status.get("period_s", 0.002)
    c2 = [j.get("dq_bound") for j in tail.status["joints"]]
    keep = int(a.window * a.rate) + 1
    history = collections.deque(maxlen=keep)
    faults = collections.deque(maxlen=64)

    fig, axes = plt.subplots(2, joints, figsize=(3.2 * joints, 5.2), sharex=True, squeeze=False)
    fig.suptitle("qarmd " + a.socket)
    lines = []
    for i in range(joints):
        err, env_hi, env_lo = axes[0][i].plot([], [], "C0", [], [], "k--", [], [], "k--", lw=1)
        vel, = axes[1][i].plot([], [], "C1", lw=1)
        axes[0][i].set_title(f"Q{i + 1}")
        axes[0][i].set_ylabel("e, +-bound [rad]" if i == 0 else "")
        axes[1][i].set_ylabel("dq [rad/s]" if i == 0 else "")
        axes[1][i].set_xlabel("loop time [s]")
        if c2[i] is not None:
            for sign in (1, -1):
                axes[1][i].axhline(sign * c2[i], color="r", lw=0.8, ls=":")
        lines.append((err, env_hi, env_lo, vel))
    status_text = fig.text(0.01, 0.01, "", fontsize=8)
    fig.tight_layout(rect=(0, 0.03, 1, 0.95))

    def draw():
        if not history:
            return
        t = [h["cycle"] * period for h in history]
        for ax_row in axes:
            for ax in ax_row:
                for patch in list(ax.patches):
                    patch.remove()
        # The state shaded behind both rows, the faults as red lines.
        start = 0
        for k in range(1, len(history) + 1):
            if k == len(history) or history[k]["state"] != history[start]["state"]:
                colour = STATE_COLOURS.get(history[start]["state"])
                if colour:
                    for ax_row in axes:
                        for ax in ax_row:
                            ax.axvspan(t[start], t[k - 1], color=colour, lw=0)
                start = k
        for i, (err, env_hi, env_lo, vel) in enumerate(lines):
            err.set_data(t, [h["e"][i] for h in history])
            env_hi.set_data(t, [h["bound"][i] for h in history])
            env_lo.set_data(t, [-h["bound"][i] for h in history])
            vel.set_data(t, [h["dq"][i] for h in history])
            for row in (0, 1):
                ax = axes[row][i]
                ax.relim()
                ax.autoscale_view()
                ax.set_xlim(max(t[-1] - a.window, t[0]), max(t[-1], t[0] + 1e-3))
                for line in list(ax.lines):
                    if line.get_gid() == "fault":
                        line.remove()
                for when in faults:
                    ax.axvline(when, color="r", lw=1.5, gid="fault")
        last = history[-1]
        status_text.set_text(f"run time t {last['t']:.2f} s  {last['state']}  cycle {last['cycle']}"
                             + (f"  FAULT at {faults[-1]:.2f} s of loop time" if faults else ""))

    def take():
        for line in tail.lines():
            if line.get("state") == "fault" and (not history or history[-1]["state"] != "fault"):
                faults.append(line["cycle"] * period)
            history.append(line)

    if a.frames:
        out = Path(a.frames)
        out.mkdir(parents=True, exist_ok=True)
        frame = 0
        while frame < a.count:
            time.sleep(1.0 / a.fps)
            take()
            draw()
            fig.savefig(out / f"frame-{frame:04d}.png", dpi=80)
            frame += 1
        print(f"{frame} frames in {out}, {len(history)} lines in the last {a.window:g} s")
        return
    plt.ion()
    plt.show()
    while plt.fignum_exists(fig.number):
        take()
        draw()
        plt.pause(0.1)


if __name__ == "__main__":
    main()
