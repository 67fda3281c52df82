#!/usr/bin/env python3
"""The arm meets a wall (docs/safety.md): config/scenarios/contact_q3_rigid.yaml's run with the
wall's stiffness, the move's speed, where the wall stands and the collision reflex varied, each
through qarm-sim. Prints the table of docs/safety.md and writes docs/figures/safety_contact.png:
the wall's torque on Q3 and the observer's estimate of it against time, with and without the
reflex, for the rigid and the foam wall. With --matrix, instead: qarm_hw's cells of the robustness
matrix (scripts/study/robustness.py's perturbations and starts) with the reflex on, nothing in
the way: the observer's peaks and the collisions it reported.

    scripts/study/contact.py [--build build/release] [--out DIR] [--matrix]
"""

import argparse
import csv
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import qarm_scripts  # noqa: E402

TEMPLATE = qarm_scripts.ROOT / "config/scenarios/contact_q3_rigid.yaml"
LEVER_M = 0.40  # Q3's axis to the tool point (lambda3): a force there normal to the forearm
PRESSING_N = 5.0  # "pressing": more than this at the tool
WALLS = {"rigid": (5000.0, 5.0), "soft": (1300.0, 3.0), "foam": (560.0, 2.0)}  # N m/rad, N m s/rad
# The tool's stiffness: k / lever^2 [N/mm]: 31, 8.1, 3.5.


def scenario_text(wall, move_s, wall_rad, reflex):
    """The template with its wall, its move's duration and the reflex set."""
    k, d = WALLS[wall]
    text = TEMPLATE.read_text()
    text = text.replace("{joint: 3, position_rad: 0.55, side: above, stiffness_nm_per_rad: 5000, "
                        "damping_nm_s_per_rad: 5}",
                        f"{{joint: 3, position_rad: {wall_rad}, side: above, stiffness_nm_per_rad: {k}, "
                        f"damping_nm_s_per_rad: {d}}}")
    text = text.replace("{t_s: 4.5, q_rad: [0.0, 0.25, 0.85, 0.0]}",
                        f"{{t_s: {1.5 + move_s}, q_rad: [0.0, 0.25, 0.85, 0.0]}}")
    text = text.replace("../robots/", str(qarm_scripts.ROOT / "config/robots") + "/")
    text = text.replace("../gains/", str(qarm_scripts.ROOT / "config/gains") + "/")
    if reflex == "off":  # the observer runs, its thresholds out of reach: it estimates, never acts
        text += "collision: {threshold_nm: 1e9}\n"
    elif reflex == "back_off":
        text += "collision: {reaction: back_off}\n"
    return text


def measure(directory):
    """The run's contact figures from its telemetry and summary."""
    summary = json.loads((directory / "summary.json").read_text())
    rows = list(csv.DictReader(open(directory / "telemetry.csv")))
    t = [float(r["t"]) for r in rows]
    contact = [abs(float(r["contact_3"])) for r in rows]
    estimate = [float(r["ext_3"]) for r in rows]
    fault = summary.get("fault")
    detected = fault["time"] if fault and fault["reason"] == "collision" else None
    if fault and fault["reason"] != "collision":
        # The torque went off there; the simulated arm then rests where it is (docs/safety.md):
        # what it would press after is the plant's rest, not the arm's, and is left out.
        keep = [k for k in range(len(t)) if t[k] <= fault["time"] + 1e-9]
        t, contact, estimate = [t[k] for k in keep], [contact[k] for k in keep], [estimate[k] for k in keep]
    first = next((t[k] for k, c in enumerate(contact) if c > 0.0), None)
    dt = t[1] - t[0]
    pressing_nm = PRESSING_N * LEVER_M
    after = None
    if detected is not None:
        k = min(range(len(t)), key=lambda i: abs(t[i] - (detected + 0.06)))
        after = contact[k] / LEVER_M
    return {
        "contact_s": first,
        "detected_s": detected,
        "fault": fault["reason"] if fault else "",
        "latency_ms": None if not fault or first is None else 1000.0 * (fault["time"] - first),
        "peak_n": max(contact) / LEVER_M,
        "impulse_ns": sum(contact) * dt / LEVER_M,
        "after_60ms_n": after,
        "pressing_s": sum(1 for c in contact if c > pressing_nm) * dt,
        "series": (t, contact, estimate),
    }


def matrix(build, out):
    """qarm_hw's robustness cells with the reflex on: per cell, the runs that reported a
    collision and the observer's peaks (whole run, and from T_p on) per joint."""
    import robustness  # noqa: E402  (scripts/study/robustness.py: its perturbations and starts)

    print("| perturbation | runs | collisions | peak \\|r\\| Q1-Q4, whole run [N m] | from T_p on [N m] |")
    print("|---|---|---|---|---|")
    for label, options in robustness.PERTURBATIONS:
        rows = []
        for starts_label, starts, _ in robustness.START_SETS:
            cell = out / f"{robustness.slug(label)}_{robustness.slug(starts_label)}"
            extra = ["--duration", "20", *starts]
            for o in options:
                extra += ["--grid", "plant." + o]
            qarm_scripts.sweep(build, qarm_scripts.ROOT / "config/scenarios/qarm_hw.yaml", cell, *extra)
            rows += list(csv.DictReader(open(cell / "runs.csv")))
        hits = sum(1 for r in rows if r["fault_reason"] == "collision")
        whole = [max(float(r[f"peak_abs_external_torque_{j}"] or 0) for r in rows) for j in range(1, 5)]
        after = [max(float(r[f"peak_abs_external_torque_after_tp_{j}"] or 0) for r in rows) for j in range(1, 5)]
        print(f"| {label} | {len(rows)} | {hits} | {', '.join(f'{v:.2f}' for v in whole)} | "
              f"{', '.join(f'{v:.2f}' for v in after)} |")

def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build", default=str(qarm_scripts.BUILD))
    parser.add_argument("--out", default=None, help="where the runs go (default: a temporary directory)")
    parser.add_argument("--matrix", action="store_true", help="qarm_hw's robustness cells with the reflex instead")
    args = parser.parse_args()
    sim = Path(args.build) / "daemon/qarm-sim"
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="qarm-contact-"))
    out.mkdir(parents=True, exist_ok=True)
    if args.matrix:
        return matrix(args.build, out)
    cases = []
    for wall in WALLS:
        for move_s, speed in ((3.0, "1x"), (2.5, "1.2x")):
            for wall_rad, where in ((0.55, "mid-move"), (0.846, "4 mrad short of the goal")):
                for reflex in ("off", "hold", "back_off"):
                    cases.append((wall, move_s, speed, wall_rad, where, reflex))
    results = {}
    for wall, move_s, speed, wall_rad, where, reflex in cases:
        name = f"{wall}_{speed}_{wall_rad}_{reflex}"
        scenario = out / f"{name}.yaml"
        scenario.write_text(scenario_text(wall, move_s, wall_rad, reflex))
        qarm_scripts.run([sim, scenario, "--out", out / name, "--quiet"])
        results[(wall, speed, where, reflex)] = measure(out / name)

    print("| wall | Q3's peak speed | wall at | reflex | first stop after contact | peak force [N] | "
          "impulse [N s] | force 60 ms after detection [N] | pressing > 5 N [s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    peak_speed = {"1x": 1.875 * 0.6 / 3.0, "1.2x": 1.875 * 0.6 / 2.5}
    for (wall, speed, where, reflex), r in results.items():
        stop = "-"
        if r["fault"]:
            stop = f"`{r['fault']}`"
            if r["latency_ms"] is not None:
                stop += f", {r['latency_ms']:.0f} ms"
        print(f"| {wall} | {peak_speed[speed]:.2f} rad/s | {where} | {reflex} | {stop} | {r['peak_n']:.1f} | "
              f"{r['impulse_ns']:.2f} | {qarm_scripts.fmt(r['after_60ms_n'], 1)} | {r['pressing_s']:.3f} |")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex="col")
    for col, wall in enumerate(("rigid", "foam")):
        for row, reflex in enumerate(("off", "hold")):
            r = results[(wall, "1x", "mid-move", reflex)]
            t, contact, estimate = r["series"]
            t0 = r["contact_s"] or 0.0
            window = [k for k in range(len(t)) if t0 - 0.05 <= t[k] <= t0 + 0.4]
            ax = axes[row][col]
            ax.plot([1000 * (t[k] - t0) for k in window], [contact[k] / LEVER_M for k in window],
                    label="wall's force at the tool [N]")
            ax.plot([1000 * (t[k] - t0) for k in window], [-estimate[k] / LEVER_M for k in window],
                    label="observer's estimate, as force [N]")
            ax.axhline(1.3 / LEVER_M, color="grey", linestyle=":", label="Q3's threshold (1.3 N m)")
            if r["detected_s"] is not None:
                ax.axvline(1000 * (r["detected_s"] - t0), color="red", linestyle="--", label="collision")
            ax.set_title(f"{wall} wall, reflex {reflex}: " + (r["fault"] or "no stop"))
            ax.set_ylabel("N")
            ax.grid(alpha=0.3)
            if row == 1:
                ax.set_xlabel("ms after first contact")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("Q3 meets a wall mid-move (contact_q3_rigid.yaml, qarm_hw's arm and gains)")
    fig.tight_layout()
    figure = qarm_scripts.ROOT / "docs/figures/safety_contact.png"
    fig.savefig(figure, dpi=110)
    print(f"\nwrote {figure.relative_to(qarm_scripts.ROOT)}; runs in {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
