#!/usr/bin/python3
"""The setpoint stream's latency: from a setpoint's send to the cycle that takes it.

Runs qarmd on the simulated arm in real time (config/qarmd.yaml, loop.mode service), starts a
stream with `qarmctl start --stream`, streams the example circle at 500 Hz for --seconds with
daemon/protocol/examples/stream_circle.py, and prints qarmd's own figures from `qarmctl stats`:
the latency percentiles, every setpoint's verdict, and the worst tracking error.

    scripts/measure/stream_latency.py               # 20 s
    scripts/measure/stream_latency.py --seconds 60
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import qarm_scripts  # noqa: E402

ROOT = qarm_scripts.ROOT
QARMD = qarm_scripts.QARMD
QARMCTL = ROOT / "build/release/daemon/qarmctl"
EXAMPLE = ROOT / "daemon/protocol/examples/stream_circle.py"


def qarmctl(socket, *args):
    out = subprocess.run([str(QARMCTL), "--socket", socket, "--json", *args], check=True, capture_output=True,
                         text=True)
    return json.loads(out.stdout.splitlines()[0])


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=20.0)
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        socket = os.path.join(tmp, "qarmd.sock")
        stream = os.path.join(tmp, "stream.sock")
        daemon = subprocess.Popen([str(QARMD), "--config", str(ROOT / "config/qarmd.yaml"), "--mode", "service",
                                   "--socket", socket, "--stream-socket", stream, "--telemetry", tmp],
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            for _ in range(100):
                if os.path.exists(socket) and os.path.exists(stream):
                    break
                time.sleep(0.05)
            qarmctl(socket, "start", "--stream")
            env = {**os.environ, "PYTHONPATH": str(ROOT / "daemon/protocol/python")}
            example = subprocess.run([sys.executable, str(EXAMPLE), "--socket", stream, "--seconds", str(a.seconds)],
                                     capture_output=True, text=True, env=env)
            stats = qarmctl(socket, "stats")["stats"]
            qarmctl(socket, "stop")
        finally:
            daemon.terminate()
            daemon.wait(timeout=30)
    if example.returncode != 0:
        sys.exit("the example failed: " + example.stdout + example.stderr)
    s = stats["stream"]
    lat = s["latency_us"]
    print(f"machine: {platform.node()} ({os.cpu_count()} CPUs, {platform.release()})")
    print(f"{s['setpoints']['accepted']} setpoints taken over {a.seconds:g} s; verdicts {json.dumps(s['setpoints'])}")
    print(f"send to the cycle that took it [us]: p50 {lat['p50']:.0f}  p99 {lat['p99']:.0f}  p99.9 {lat['p99_9']:.0f}"
          f"  max {lat['max']:.0f}  ({lat['count']} samples)")
    print(f"states sent {s['states_sent']}, unsent {s['states_unsent']}; timeouts {s['timeouts']}")
    print(example.stdout.strip().splitlines()[-1])


if __name__ == "__main__":
    main()
