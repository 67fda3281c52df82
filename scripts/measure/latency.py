#!/usr/bin/python3
"""Loop latency against the machine's own limit.

Runs cyclictest (Debian rt-tests) at qarmd's priority, CPU and 2 ms interval, then qarmd on the
simulated plant in real time, idle and under stress-ng load, one after the other. Prints both
wake-up latency distributions and their ratio, writes out/latency/results.json and the figure
docs/figures/latency.png.

    scripts/measure/latency.py                 # 30 s each, idle and stress
    scripts/measure/latency.py --seconds 120 --loads idle

Needs root (or LimitRTPRIO) for SCHED_FIFO; installs rt-tests and stress-ng if missing.
"""

import argparse
import json
import os
import platform
import subprocess
import sys
from pathlib import Path


sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import qarm_scripts  # noqa: E402

ROOT = qarm_scripts.ROOT
QARMD = qarm_scripts.QARMD
POINTS = [("p50", 0.50), ("p90", 0.90), ("p99", 0.99), ("p99_9", 0.999), ("p99_99", 0.9999)]


def ensure_tools():
    qarm_scripts.ensure_packages([("cyclictest", "rt-tests"), ("stress-ng", "stress-ng")])


def qarmd_settings(config):
    out = subprocess.run([str(QARMD), "--config", str(config), "--check-config"], check=True,
                         capture_output=True, text=True).stdout
    loop = json.loads(out)["loop"]
    return loop["priority"], loop["cpu"], loop["period_ns"] // 1000


def histogram_percentiles(counts, overflow, maximum):
    """Percentiles [us] from cyclictest's 1 us histogram (the overflow bin counted at max)."""
    total = sum(counts) + overflow
    result = {}
    for name, q in POINTS:
        rank, seen = max(1, int(-(-q * total // 1))), 0
        value = maximum
        for us, n in enumerate(counts):
            seen += n
            if seen >= rank:
                value = us
                break
        result[name] = float(value)
    result["max"] = float(maximum)
    result["count"] = total
    return result


def run_cyclictest(seconds, priority, cpu, interval_us, out_dir):
    hist = out_dir / "cyclictest_hist.txt"
    cmd = ["cyclictest", "-m", "-p", str(priority), "-i", str(interval_us), "-t", "1", "-D", f"{seconds}s",
           "-q", "--histogram=20000", f"--histfile={hist}"]
    if cpu >= 0:
        cmd += ["-a", str(cpu)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    counts, overflow, maximum = [0] * 20000, 0, 0
    for line in hist.read_text().splitlines():
        if line.startswith("# Max Latencies:"):
            maximum = int(line.split(":")[1].split()[0])
        elif line.startswith("# Histogram Overflows:"):
            overflow = int(line.split(":")[1].split()[0])
        elif line and not line.startswith("#"):
            us, n = line.split()[:2]
            counts[int(us)] = int(n)
    return {"command": " ".join(cmd), "wake_latency_us": histogram_percentiles(counts, overflow, maximum)}


def run_qarmd(seconds, config, out_dir):
    tel = out_dir / "qarmd"
    cmd = [str(QARMD), "--config", str(config), "--clock", "real", "--duration", str(seconds), "--telemetry", str(tel)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    summary = json.loads((tel / "summary.json").read_text())
    if done.returncode != 0:
        print(done.stdout + done.stderr, file=sys.stderr)
    return {"command": " ".join(cmd), "exit_status": done.returncode, "fault": summary["fault"],
            "overruns": summary["overruns"]["count"], "realtime": summary["realtime"],
            "wake_latency_us": summary["timing_us"]["wake_latency"],
            "compute_us": summary["timing_us"]["compute"], "hal_io_us": summary["timing_us"]["hal_io"]}


def stress(seconds):
    return subprocess.Popen(["stress-ng", "--cpu", str(os.cpu_count()), "--io", "1", "--vm", "1",
                             "--vm-bytes", "256M", "--timeout", f"{seconds}s", "--quiet"])


def plot(results, figure):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    loads = list(results["loads"])
    fig, axes = plt.subplots(1, len(loads), figsize=(5.5 * len(loads), 4), squeeze=False, sharey=True)
    labels = ["p50", "p90", "p99", "p99.9", "p99.99", "max"]
    keys = [k for k, _ in POINTS] + ["max"]
    for ax, load in zip(axes[0], loads):
        for tool, style in (("cyclictest", "o-"), ("qarmd", "s-")):
            lat = results["loads"][load][tool]["wake_latency_us"]
            ax.plot(labels, [max(lat[k], 0.5) for k in keys], style, label=tool)
        ax.set_yscale("log")
        ax.set_title(f"{load}: wake-up latency at 2 ms, SCHED_FIFO {results['priority']}")
        ax.set_xlabel("percentile")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    axes[0][0].set_ylabel("latency [us] (log)")
    fig.suptitle(f"{results['machine']}", fontsize=9)
    fig.tight_layout()
    figure.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(figure, dpi=110)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=int, default=30)
    parser.add_argument("--loads", default="idle,stress")
    parser.add_argument("--config", default=str(ROOT / "config/qarmd.yaml"))
    parser.add_argument("--out", default=str(ROOT / "out/latency"))
    parser.add_argument("--figure", default=str(ROOT / "docs/figures/latency.png"))
    args = parser.parse_args()
    if not QARMD.exists():
        sys.exit(f"{QARMD} is not built: run scripts/dev.sh build first")
    ensure_tools()
    priority, cpu, interval_us = qarmd_settings(args.config)
    cpu_model = next((l.split(":", 1)[1].strip() for l in Path("/proc/cpuinfo").read_text().splitlines()
                      if l.startswith("model name")), platform.processor())
    results = {"machine": f"{cpu_model}, {os.cpu_count()} CPUs, Linux {platform.release()}",
               "priority": priority, "cpu": cpu, "interval_us": interval_us, "seconds": args.seconds, "loads": {}}
    for load in args.loads.split(","):
        out_dir = Path(args.out) / load
        out_dir.mkdir(parents=True, exist_ok=True)
        load_proc = stress(2 * args.seconds + 60) if load == "stress" else None
        try:
            entry = {"cyclictest": run_cyclictest(args.seconds, priority, cpu, interval_us, out_dir),
                     "qarmd": run_qarmd(args.seconds, args.config, out_dir)}
        finally:
            if load_proc:
                load_proc.terminate()
                load_proc.wait()
        results["loads"][load] = entry
    Path(args.out, "results.json").write_text(json.dumps(results, indent=2) + "\n")
    print(results["machine"])
    print(f"{'load':8} {'tool':11} " + " ".join(f"{k:>8}" for k in ["p50", "p99", "p99.9", "max"]) + "   [us]")
    for load, entry in results["loads"].items():
        rows = {t: entry[t]["wake_latency_us"] for t in ("cyclictest", "qarmd")}
        for tool, lat in rows.items():
            print(f"{load:8} {tool:11} " + " ".join(f"{lat[k]:8.1f}" for k in ["p50", "p99", "p99_9", "max"]))
        ratio = [rows["qarmd"][k] / max(rows["cyclictest"][k], 1.0) for k in ["p50", "p99", "p99_9", "max"]]
        print(f"{load:8} {'ratio':11} " + " ".join(f"{r:8.2f}" for r in ratio) + "   (qarmd / cyclictest)")
        q = entry["qarmd"]
        print(f"{load:8} qarmd: overruns {q['overruns']}, fault {q['fault']}, compute p99 "
              f"{q['compute_us']['p99']:.1f} us, HAL I/O (simulated plant) p99 {q['hal_io_us']['p99']:.1f} us")
    plot(results, Path(args.figure))
    print(f"results: {Path(args.out) / 'results.json'}, figure: {args.figure}")


if __name__ == "__main__":
    main()
