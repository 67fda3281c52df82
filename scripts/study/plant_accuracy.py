#!/usr/bin/python3
"""The simulated plant's integration step against a finer one: runs the 500 Hz scenarios with
qarm-sim at their shipped plant.substeps and at a reference count (10, the plant's former
default), with the encoder's quantisation off so that the telemetry shows the true angles, and
prints the largest difference of each joint's q, dq and tau over the run.

Usage: scripts/study/plant_accuracy.py [--build build/release] [--duration 20] [--reference 10]
"""
import argparse
import csv
import pathlib
import re
import subprocess
import tempfile

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import qarm_scripts  # noqa: E402

ROOT = qarm_scripts.ROOT
SCENARIOS = ["qarm_sim_500hz", "qarm_hw"]


def run(tmp, build, scenario, substeps, duration):
    text = (ROOT / f"config/scenarios/{scenario}.yaml").read_text()
    text = text.replace("../", str(ROOT / "config") + "/")
    text = re.sub(r"duration_s: [0-9.]+", f"duration_s: {duration}", text)
    text = re.sub(r"substeps: [0-9]+", f"substeps: {substeps}", text)
    text = text.replace("encoder_quantisation: true", "encoder_quantisation: false")
    path = tmp / f"{scenario}_{substeps}.yaml"
    path.write_text(text)
    out = tmp / f"{scenario}_{substeps}"
    subprocess.run([str(build / "daemon/qarm-sim"), str(path), "--out", str(out), "--quiet"], check=True)
    with open(out / "telemetry.csv", newline="") as f:
        return list(csv.DictReader(f))


def shipped_substeps(scenario):
    text = (ROOT / f"config/scenarios/{scenario}.yaml").read_text()
    return int(re.search(r"substeps: ([0-9]+)", text).group(1))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", default=str(ROOT / "build/release"))
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--reference", type=int, default=10)
    args = parser.parse_args()
    build = pathlib.Path(args.build)
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = pathlib.Path(tmpdir)
        print(f"| scenario ({args.duration:g} s) | substeps | max abs q diff [rad] | max abs dq diff [rad/s] | max abs tau diff [N m] |")
        print("|---|---|---|---|---|")
        for scenario in SCENARIOS:
            steps = shipped_substeps(scenario)
            ref = run(tmp, build, scenario, args.reference, args.duration)
            new = run(tmp, build, scenario, steps, args.duration)
            cells = []
            for prefix in ("q_", "dq_", "tau_"):
                worst = [max(abs(float(a[f"{prefix}{j}"]) - float(b[f"{prefix}{j}"])) for a, b in zip(ref, new))
                         for j in range(1, 5)]
                cells.append(" / ".join(f"{w:.1e}" for w in worst))
            print(f"| {scenario} | {steps} against {args.reference} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
