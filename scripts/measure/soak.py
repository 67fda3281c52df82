#!/usr/bin/python3
"""Soak: qarmd in real time on the simulated plant for a long run, idle and under load.

For each load (none, then stress-ng --cpu 2 --io 1 --vm 1), runs
`qarmd --config config/qarmd.yaml --duration S` in real time, asks its command socket for
`status` once a second meanwhile (the socket is exercised, not just open), samples its
resident set size (VmRSS, /proc) every 5 s, and at the end reads summary.json: missed
deadlines (overruns, missed periods), wake-up latency percentiles, samples written and
dropped, the fault if any. Writes out/soak/results.json and docs/figures/soak.png (RSS and
latency over the run), prints a Markdown table for docs/reliability.md, and exits 1 if a run
faulted, dropped telemetry, or grew its RSS by more than --rss-growth-kib after warm-up.

    scripts/measure/soak.py                   # 10 min each, idle and stress-ng
    scripts/measure/soak.py --minutes 2 --loads none
    scripts/measure/soak.py --overruns count  # the whole run on a machine that misses deadlines

--overruns policy (the default) keeps config/qarmd.yaml's overrun limits with the robot's action (fault), so a machine that
cannot hold the 2 ms period ends the run with the overrun fault, as on the robot. --overruns
count raises loop.overruns to the loosest values the configuration allows (100000 in a row,
1024 in a window of 1024), so the run goes its whole length and the missed deadlines are
counted instead; a fault of any other kind still fails the soak.

Not part of the default test run. Needs root (or LimitRTPRIO) for SCHED_FIFO; installs
stress-ng if missing.
"""

import argparse
import json
import os
import platform
import socket
import subprocess
import sys
import time
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import qarm_scripts  # noqa: E402

ROOT = qarm_scripts.ROOT
QARMD = qarm_scripts.QARMD
STRESS = ["stress-ng", "--cpu", "2", "--io", "1", "--vm", "1", "--vm-bytes", "128M", "--quiet"]


def ensure_stress_ng():
    qarm_scripts.ensure_packages([("stress-ng", "stress-ng")])


def rss_kib(pid):
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except FileNotFoundError:
        return None
    return None


def ask(path, request):
    """One request on qarmd's socket; the reply, or None."""
    try:
        with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
            s.settimeout(2.0)
            s.connect(str(path))
            s.sendall((json.dumps(request) + "\n").encode())
            data = b""
            while not data.endswith(b"\n"):
                chunk = s.recv(65536)
                if not chunk:
                    break
                data += chunk
            return json.loads(data) if data else None
    except (OSError, ValueError):
        return None


SHIPPED_OVERRUNS = "overruns: {max_consecutive: 3, max_in_window: 10, window_cycles: 500, action: count}"
# Both modes fault as on the robot (action: fault): a stall is then a stall, not a pause.
POLICY_OVERRUNS = "overruns: {max_consecutive: 3, max_in_window: 10, window_cycles: 500, action: fault}"
COUNTING_OVERRUNS = "overruns: {max_consecutive: 100000, max_in_window: 1024, window_cycles: 1024, action: fault}"


def soak_config(out, overruns):
    """config/qarmd.yaml with the robot's overrun policy, or the loosest, in `out` (its files named absolutely)."""
    text = (ROOT / "config/qarmd.yaml").read_text()
    for old, new in ((SHIPPED_OVERRUNS, POLICY_OVERRUNS if overruns == "policy" else COUNTING_OVERRUNS),
                     ("\nrobot: robots/", f"\nrobot: {ROOT}/config/robots/"),
                     ("\ngains: gains/", f"\ngains: {ROOT}/config/gains/")):
        if old not in text:
            sys.exit(f"config/qarmd.yaml no longer has '{old.strip()}': update scripts/measure/soak.py")
        text = text.replace(old, new)
    path = out / "qarmd-soak.yaml"
    path.write_text(text)
    return path


def soak(load, seconds, out_dir, overruns):
    out = out_dir / load
    out.mkdir(parents=True, exist_ok=True)
    config = soak_config(out, overruns)
    sock = out / "qarmd.sock"
    stress = subprocess.Popen(STRESS + ["--timeout", str(int(seconds) + 30)]) if load == "stress" else None
    if stress:
        time.sleep(2)
    log = open(out / "qarmd.log", "w")
    proc = subprocess.Popen([str(QARMD), "--config", str(config), "--duration", str(seconds),
                             "--telemetry", str(out), "--socket", str(sock), "--stream-socket", ""], stdout=log, stderr=subprocess.STDOUT)
    start = time.monotonic()
    rss, latency, answered, asked = [], [], 0, 0
    next_rss = 0.0
    while proc.poll() is None:
        elapsed = time.monotonic() - start
        if elapsed >= next_rss:
            value = rss_kib(proc.pid)
            if value is not None:
                rss.append((round(elapsed, 1), value))
            next_rss += 5.0
        if elapsed > 2.0:
            asked += 1
            reply = ask(sock, {"cmd": "status"})
            if reply and reply.get("ok"):
                answered += 1
                wake = reply["status"]["latency_us"]["wake"]
                latency.append((round(elapsed, 1), wake["p99"], wake["max"]))
        time.sleep(1.0)
    wall = time.monotonic() - start
    if stress:
        stress.terminate()
        stress.wait()
    log.close()
    summary = json.loads((out / "summary.json").read_text())
    # RSS after warm-up (the first sample past 10 s) against the last one.
    warm = [v for t, v in rss if t >= 10.0] or [v for _, v in rss]
    wake = summary["timing_us"]["wake_latency"]
    return {
        "load": load,
        "overruns_mode": overruns,
        "seconds": seconds,
        "wall_seconds": round(wall, 1),
        "exit_status": proc.returncode,
        "fault": summary["fault"],
        "cycles": summary["cycles"],
        "overruns": summary["overruns"]["count"],
        "missed_periods": summary["overruns"]["missed_periods"],
        "wake_latency_us": {k: wake[k] for k in ("p50", "p99", "p99_9", "max")},
        "samples_written": summary["telemetry"]["samples_written"],
        "samples_dropped": summary["telemetry"]["samples_dropped"],
        "rss_kib_start": warm[0] if warm else None,
        "rss_kib_end": warm[-1] if warm else None,
        "rss_samples": rss,
        "status_answered": answered,
        "status_asked": asked,
        "status_latency": latency,
        "realtime": summary["realtime"],
    }


def plot(results, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for r in results:
        t = [x[0] / 60 for x in r["rss_samples"]]
        a.plot(t, [x[1] / 1024 for x in r["rss_samples"]], label=r["load"])
        t = [x[0] / 60 for x in r["status_latency"]]
        b.plot(t, [x[1] for x in r["status_latency"]], label=f"{r['load']}: p99 so far")
        b.plot(t, [x[2] for x in r["status_latency"]], "--", label=f"{r['load']}: max so far")
    a.set_ylabel("qarmd RSS [MiB]")
    a.legend()
    a.grid(alpha=0.3)
    b.set_ylabel("wake-up latency [us]")
    b.set_xlabel("time [min]")
    b.set_yscale("log")
    b.legend(fontsize=8)
    b.grid(alpha=0.3)
    fig.suptitle(f"qarmd soak, 500 Hz real time on the simulated plant ({platform.node()})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--loads", default="none,stress", help="comma-separated: none, stress")
    parser.add_argument("--out", type=Path, default=ROOT / "out/soak")
    parser.add_argument("--figure", type=Path, default=ROOT / "docs/figures/soak.png")
    parser.add_argument("--rss-growth-kib", type=int, default=1024)
    parser.add_argument("--overruns", choices=("policy", "count"), default="policy",
                        help="policy: the shipped overrun policy ends a late run; count: run it whole, count the misses")
    args = parser.parse_args()
    loads = [x.strip() for x in args.loads.split(",") if x.strip()]
    if "stress" in loads:
        ensure_stress_ng()
    if not QARMD.exists():
        sys.exit(f"{QARMD} is missing: ./scripts/dev.sh build first")
    results = [soak(load, args.minutes * 60.0, args.out, args.overruns) for load in loads]
    args.out.mkdir(parents=True, exist_ok=True)
    machine = {"node": platform.node(), "kernel": platform.release(), "cpus": os.cpu_count()}
    (args.out / "results.json").write_text(json.dumps({"machine": machine, "runs": results}, indent=2) + "\n")
    plot(results, args.figure)

    print(f"machine: {machine['node']}, Linux {machine['kernel']}, {machine['cpus']} CPUs; overruns: {args.overruns}")
    print("| load | run | cycles | overruns (missed periods) | wake p50 / p99 / p99.9 / max [us] | "
          "samples written / dropped | RSS after warm-up, start -> end [KiB] | status answered | fault |")
    print("|---|---|---|---|---|---|---|---|---|")
    failed = False
    for r in results:
        w = r["wake_latency_us"]
        growth = (r["rss_kib_end"] or 0) - (r["rss_kib_start"] or 0)
        bad = r["fault"] is not None or r["samples_dropped"] != 0 or growth > args.rss_growth_kib or r["exit_status"] != 0
        failed |= bad
        print(f"| {r['load']} | {r['seconds'] / 60:g} min | {r['cycles']} | {r['overruns']} ({r['missed_periods']}) | "
              f"{w['p50']:.0f} / {w['p99']:.0f} / {w['p99_9']:.0f} / {w['max']:.0f} | "
              f"{r['samples_written']} / {r['samples_dropped']} | {r['rss_kib_start']} -> {r['rss_kib_end']} | "
              f"{r['status_answered']} / {r['status_asked']} | {r['fault'] or 'none'} |")
    print(f"results: {args.out / 'results.json'}, figure: {args.figure}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
