#!/usr/bin/python3
"""What each change of config/gains/qarm_sim_500hz.yaml buys: the shipped gains, then each
change taken back one at a time, on the 5 x 5 grid q2, q3 in {-0.5, -0.25, 0, 0.25, 0.5} rad of
config/scenarios/qarm_sim_500hz.yaml for 16 s (one period of Q3's reference and two of Q2's).
Prints a markdown table. The laws as they are: qarmd's supervisor only observes
(--supervisor observe).

Usage: scripts/study/ablation.py [--build build/release] [--duration 16]
"""
import argparse
import collections
import json
import pathlib
import re
import tempfile

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import qarm_scripts  # noqa: E402

ROOT = qarm_scripts.ROOT
SHIPPED = (ROOT / "config/gains/qarm_sim_500hz.yaml").read_text()

VARIANTS = [
    ("shipped", []),
    ("velocity_step: secant instead of the paper's tangent", [(r"velocity_step: \w+", "velocity_step: secant")]),
    ("no velocity demand cap", [(r"velocity_demand_limit: [\d.]+", "velocity_demand_limit: 0")]),
    ("no torque clipping in the law (plant saturates)",
     [(r"clip_at_torque_limits: \w+", "clip_at_torque_limits: false"), (r"anti_windup: \w+", "anti_windup: none")]),
    ("no anti-windup", [(r"anti_windup: \w+", "anti_windup: none")]),
    ("no friction compensation", [(r"friction_compensation: \w+", "friction_compensation: false")]),
    ("h_u = 3 (paper)", [(r"h_u: [\d.]+", "h_u: 3.0")]),
    ("K2 = paper [1, 19, 21, 1]", [(r"K2: \[[^\]]*\]", "K2: [1, 19, 21, 1]")]),
    ("Kd = [1, 2000, 2000, 1]", [(r"Kd: \[[^\]]*\]", "Kd: [1, 2000, 2000, 1]")]),
]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", type=pathlib.Path, default=ROOT / "build/release")
    parser.add_argument("--duration", default="16")
    args = parser.parse_args()
    print("| variant | passed of 25 | faults (reason: count) | runs with envelope violations | worst max \\|e\\|/lambda Q2 / Q3 | worst peak \\|dq\\| Q2 / Q3 |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for label, edits in VARIANTS:
            text = SHIPPED
            for pattern, replacement in edits:
                text, count = re.subn(pattern, replacement, text)
                assert count == 1, (label, pattern)
            gains = pathlib.Path(tmp) / "gains.yaml"
            gains.write_text(text)
            out = pathlib.Path(tmp) / "out"
            qarm_scripts.sweep(args.build, ROOT / "config/scenarios/qarm_sim_500hz.yaml", out, "--gains", gains,
                               "--grid", "q2=-0.5:0.5:0.25", "--grid", "q3=-0.5:0.5:0.25", "--duration", args.duration,
                               "--supervisor", "observe")
            s = json.loads((out / "summary.json").read_text())
            reasons = collections.Counter(f["fault"]["reason"] for f in s["failures"] if f["fault"])
            faults = ", ".join(f"{r}: {n}" for r, n in sorted(reasons.items())) or "none"
            r, v = s["worst_max_error_ratio_after_tp"], s["worst_peak_abs_velocity"]
            print(f"| {label} | {s['passed']} | {faults} | {s['with_envelope_violations']} | "
                  f"{r[1]:.2f} / {r[2]:.2f} | {v[1]:.2f} / {v[2]:.2f} |", flush=True)


if __name__ == "__main__":
    main()
