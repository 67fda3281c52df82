#!/usr/bin/python3
"""Runs the paper's simulation S1-S3 with each alphadot method, at the fine reproduction step
(0.2 ms) and sampled at 500 Hz, and prints one table row per run from qarm-sim's summary. The
law as it is: qarmd's supervisor only observes (--supervisor observe).

Usage: scripts/study/alphadot_comparison.py [--build build/release] [--duration 60]
"""
import argparse
import json
import pathlib
import subprocess
import tempfile

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import qarm_scripts  # noqa: E402

ROOT = qarm_scripts.ROOT
METHODS = ["consistent_prediction", "model_prediction", "backward_difference"]
STEPS = {"0.2 ms": ("period_s: 0.0002", "substeps: 1 "), "2 ms": ("period_s: 0.002", "substeps: 10 ")}


def variant(tmp, scenario, method, step, duration):
    gains = (ROOT / "config/gains/paper_sim.yaml").read_text()
    gains = gains.replace("alphadot: consistent_prediction", f"alphadot: {method}")
    gains_path = tmp / f"gains_{method}.yaml"
    gains_path.write_text(gains)
    text = (ROOT / f"config/scenarios/{scenario}.yaml").read_text()
    text = text.replace("../robots/qarm.yaml", str(ROOT / "config/robots/qarm.yaml"))
    text = text.replace("../gains/paper_sim.yaml", str(gains_path))
    text = text.replace("duration_s: 60", f"duration_s: {duration}")
    period, substeps = STEPS[step]
    text = text.replace("period_s: 0.0002", period).replace("substeps: 1 ", substeps)
    path = tmp / f"{scenario}_{method}_{step.replace(' ', '')}.yaml"
    path.write_text(text)
    return path


def fmt(value):
    return qarm_scripts.fmt(value, 4)


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--build", default=str(ROOT / "build/release"))
    parser.add_argument("--duration", default="60")
    args = parser.parse_args()
    sim = pathlib.Path(args.build) / "daemon/qarm-sim"
    print("| scenario | alphadot | step | fault | peak dq2 | peak dq3 | peak tau2 | peak tau3 | mean d-dhat Q2 | Q3 |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = pathlib.Path(tmpdir)
        for scenario in ["paper_sim_s1", "paper_sim_s2", "paper_sim_s3"]:
            for method in METHODS:
                for step in STEPS:
                    path = variant(tmp, scenario, method, step, args.duration)
                    out = tmp / path.stem
                    subprocess.run([str(sim), str(path), "--out", str(out), "--quiet", "--supervisor", "observe"],
                                   check=False)
                    s = json.loads((out / "summary.json").read_text())
                    j = s["joints"]
                    fault = "none" if s["fault"] is None else f"{s['fault']['reason']} Q{s['fault']['joint']} at {s['fault']['time']:.3f} s"
                    print(f"| {scenario} | {method} | {step} | {fault} | {j[1]['peak_abs_velocity']:.3f} | "
                          f"{j[2]['peak_abs_velocity']:.3f} | {j[1]['peak_abs_torque']:.1f} | {j[2]['peak_abs_torque']:.1f} | "
                          f"{fmt(j[1]['mean_abs_uncertainty_error'])} | {fmt(j[2]['mean_abs_uncertainty_error'])} |", flush=True)


if __name__ == "__main__":
    main()
