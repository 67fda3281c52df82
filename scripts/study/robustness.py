#!/usr/bin/python3
"""Regenerates docs/robustness.md and docs/figures/robustness_*.png: every plant perturbation a
real QArm adds (the scenario `plant:` options), alone at two or three levels and then combined,
for each configuration, over starts that move all four joints, most of them near the joint
limits. Each run is qarm-sweep with the supervisor enforced, as qarmd runs; a start the envelope
cannot carry is refused before any torque and counted apart.

Usage: scripts/study/robustness.py [--build build/release] [--jobs N] [--duration S] [--reuse]
Takes about 10 minutes on two cores (about 2600 runs of 20 s, most refused at once or ended by a fault).
"""
import argparse
import csv
import json
import pathlib
import subprocess
import sys

from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import qarm_scripts  # noqa: E402

ROOT = qarm_scripts.ROOT
OUT = ROOT / "out" / "robustness"
FIGURES = ROOT / "docs" / "figures"

# Starts: every joint moved, three of the four near a limit in most of them (Q1 +-170, Q2 +-85,
# Q3 -95/+75, Q4 +-160 deg; the values are 3-10 deg inside).
NEAR_LIMITS = ["--grid", "q1=-2.8,2.8", "--grid", "q2=-1.3,0.3,1.3", "--grid", "q3=-1.5,0.3,1.2", "--grid", "q4=0,2.6"]
# ... and moderate starts, every joint moved, around the paper's (q2, q3 within 0.4 rad of 0).
MODERATE = ["--grid", "q1=-0.3,0.3", "--grid", "q2=-0.4,0.4", "--grid", "q3=-0.4,0.4", "--grid", "q4=-0.3,0.3"]
START_SETS = [("near the limits", NEAR_LIMITS, 36), ("moderate", MODERATE, 16)]

# (label, [plant options]); each alone, then the combined worst case.
PERTURBATIONS = [
    ("nominal", []),
    ("payload 0.1 kg", ["payload_kg=0.1"]),
    ("payload 0.2 kg", ["payload_kg=0.2"]),
    ("payload 0.35 kg", ["payload_kg=0.35"]),
    ("friction 0.5x", ["friction_scale=0.5"]),
    ("friction 1.5x", ["friction_scale=1.5"]),
    ("friction 2.0x", ["friction_scale=2.0"]),
    ("stiction 0.1 N m", ["stiction_nm=0.1"]),
    ("stiction 0.2 N m", ["stiction_nm=0.2"]),
    ("speed resolution 0.024 rad/s", ["velocity_resolution_rad_s=0.024"]),
    ("read delay 1 cycle", ["read_delay_cycles=1"]),
    ("read delay 2 cycles", ["read_delay_cycles=2"]),
    ("current loop 1 ms", ["current_lag_s=0.001"]),
    ("current loop 2 ms", ["current_lag_s=0.002"]),
    ("torque constant 0.8x", ["torque_constant_scale=0.8"]),
    ("torque constant 0.85x", ["torque_constant_scale=0.85"]),
    ("torque constant 1.15x", ["torque_constant_scale=1.15"]),
    ("sensing combined: delay 2, current loop 2 ms, speed resolution", ["read_delay_cycles=2", "current_lag_s=0.002",
                                                                       "velocity_resolution_rad_s=0.024"]),
    ("stiction 0.2 N m with read delay 2 cycles", ["stiction_nm=0.2", "read_delay_cycles=2"]),
    ("combined: delay 2, current loop 3 ms, friction 1.3x, Kt 0.9x",
     ["read_delay_cycles=2", "current_lag_s=0.003", "friction_scale=1.3", "torque_constant_scale=0.9"]),
    ("combined: sensing, friction 1.5x, stiction 0.1 N m, Kt 0.85x",
     ["read_delay_cycles=2", "current_lag_s=0.002", "velocity_resolution_rad_s=0.024", "friction_scale=1.5",
      "stiction_nm=0.1", "torque_constant_scale=0.85"]),
    ("combined: sensing, friction 0.5x, Kt 1.15x",
     ["read_delay_cycles=2", "current_lag_s=0.002", "velocity_resolution_rad_s=0.024", "friction_scale=0.5",
      "torque_constant_scale=1.15"]),
    ("combined, payload 0.1 kg", ["payload_kg=0.1", "friction_scale=1.5", "stiction_nm=0.2",
                                  "velocity_resolution_rad_s=0.024", "read_delay_cycles=2", "current_lag_s=0.002",
                                  "torque_constant_scale=0.85"]),
]

# The baselines are measured on these only.
BASELINE_PERTURBATIONS = ["nominal", "payload 0.2 kg", "friction 1.5x", "read delay 2 cycles",
                          "combined: sensing, friction 1.5x, stiction 0.1 N m, Kt 0.85x",
                          "combined, payload 0.1 kg"]

# (label, scenario, gains or None for the scenario's own)
CONFIGS = [
    ("qarm_hw (adaptive PPC)", "config/scenarios/qarm_hw.yaml", None),
    ("qarm_sim_500hz (adaptive PPC)", "config/scenarios/qarm_sim_500hz.yaml", None),
    ("qarm_sim_500hz, lambda_inf 0.05 rad", "config/scenarios/qarm_sim_500hz.yaml", "lambda_inf=0.05"),
    ("qarm_hw, PD + gravity", "config/scenarios/qarm_hw.yaml", "config/gains/baseline_pd_gravity.yaml"),
    ("qarm_hw, computed torque", "config/scenarios/qarm_hw.yaml", "config/gains/baseline_computed_torque.yaml"),
    ("qarm_hw, classic PPC", "config/scenarios/qarm_hw.yaml", "config/gains/baseline_classic_ppc.yaml"),
]


def slug(text):
    return "".join(c if c.isalnum() else "_" for c in text).strip("_").lower()


def judged_like_qarm_hw(gains):
    """A baseline's gain file with qarm_hw's performance section, so that the same envelope plans
    its start and judges its run."""
    hw = (ROOT / "config/gains/qarm_hw.yaml").read_text()
    block = hw[hw.index("performance:"):hw.index("adaptive_ppc:")]
    text = (ROOT / gains).read_text()
    start = text.index("performance:")
    lines = text[start:].split("\n")
    kept = 1
    while kept < len(lines) and (lines[kept].startswith(" ") or not lines[kept].strip()):
        kept += 1
    end = start + len("\n".join(lines[:kept]))
    out = OUT / "gains" / pathlib.Path(gains).name
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text[:start] + block.rstrip() + "\n" + text[end:])
    return out


def widened(lambda_inf):
    """The 500 Hz gains with lambda_inf widened to `lambda_inf` rad (the price of robustness)."""
    text = (ROOT / "config/gains/qarm_sim_500hz.yaml").read_text()
    out = OUT / "gains" / f"qarm_sim_500hz_lambda_inf_{lambda_inf}.yaml"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text.replace("lambda_inf_rad: 0.005", f"lambda_inf_rad: {lambda_inf}", 1))
    return out


def gains_file(gains):
    if gains.startswith("lambda_inf="):
        return widened(gains.split("=")[1])
    return judged_like_qarm_hw(gains) if "baseline" in gains else ROOT / gains


def sweep(args, scenario, gains, options, starts, out):
    if args.reuse and (out / "summary.json").exists():
        return
    extra = ["--duration", str(args.duration), *starts]
    if args.jobs:
        extra += ["--jobs", str(args.jobs)]
    if gains:
        extra += ["--gains", gains_file(gains)]
    for o in options:
        extra += ["--grid", "plant." + o]
    qarm_scripts.sweep(args.build, ROOT / scenario, out, *extra)


def tally(out):
    rows = list(csv.DictReader(open(out / "runs.csv")))
    s = json.loads((out / "summary.json").read_text())
    faults = {}
    for r in rows:
        if r["fault_reason"]:
            key = f"{r['fault_reason']} Q{r['fault_joint']}"
            faults[key] = faults.get(key, 0) + 1
    violated = sum(1 for r in rows if not r["fault_reason"] and not r["start_refused"] and r["passed"] == "0")
    return {
        "runs": len(rows),
        "held": sum(1 for r in rows if r["passed"] == "1"),
        "refused": sum(1 for r in rows if r["start_refused"]),
        "faulted": sum(1 for r in rows if r["fault_reason"]),
        "violated": violated,
        "faults": faults,
        "worst_ratio": max(s["worst_max_error_ratio_after_tp"]),
    }


def heatmap(results, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    labels = [p[0] for p in PERTURBATIONS]
    configs = [c[0] for c in CONFIGS]
    share = np.zeros((len(labels), len(configs)))
    text = [["" for _ in configs] for _ in labels]
    for i, p in enumerate(labels):
        for j, c in enumerate(configs):
            t = results[c].get(p)
            if t is None:
                share[i, j] = np.nan
                text[i][j] = "not run"
                continue
            accepted = t["runs"] - t["refused"]
            share[i, j] = t["held"] / accepted if accepted else np.nan
            text[i][j] = f"{t['held']}/{accepted}" + (f"\n{t['refused']} refused" if t["refused"] else "")
    fig, ax = plt.subplots(figsize=(2.0 + 2.1 * len(configs), 0.9 + 0.42 * len(labels)))
    im = ax.imshow(share, cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto")
    for i in range(len(labels)):
        for j in range(len(configs)):
            ax.text(j, i, text[i][j], ha="center", va="center", fontsize=7)
    ax.set_xticks(range(len(configs)), [c.replace(" (", "\n(").replace(", ", ",\n") for c in configs], fontsize=8)
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    ax.set_title(f"Accepted starts held, {title} (supervisor enforced)", fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.03, label="held / accepted")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def ratio_plot(results, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    labels = [p[0] for p in PERTURBATIONS]
    fig, ax = plt.subplots(figsize=(10, 4.2))
    width = 0.8 / len(CONFIGS)
    for j, (c, _, _) in enumerate(CONFIGS):
        values = [results[c][p]["worst_ratio"] if p in results[c] else 0.0 for p in labels]
        ax.bar(np.arange(len(labels)) + j * width, values, width, label=c)
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_yscale("log")
    ax.set_ylabel("worst max |e| / lambda after T_p")
    ax.set_xticks(np.arange(len(labels)) + 0.4 - width / 2, labels, rotation=40, ha="right", fontsize=8)
    ax.legend(fontsize=7)
    ax.set_title("Worst tracking error against the envelope (1 = its edge), moderate starts, all runs of each cell",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


EXAMPLE_START = "2.8,-1.3,1.2,2.6"
EXAMPLE_PLANT = {"read_delay_cycles": 2, "current_lag_s": 0.002, "velocity_resolution_rad_s": 0.024,
                 "friction_scale": 1.5, "stiction_nm": 0.1, "torque_constant_scale": 0.85}


def example(args):
    """One run of qarm_hw from near the limits in the combined case with more friction (2 cycles
    of delay, a 2 ms current loop, 0.024 rad/s speed steps, friction 1.5x, stiction 0.1 N m,
    torque constant 0.85x): every joint's error inside its barrier and its velocity against c_2."""
    out = OUT / "example"
    if not (args.reuse and (out / "telemetry.csv").exists()):
        text = (ROOT / "config/scenarios/qarm_hw.yaml").read_text()
        text = text.replace("../robots/", str(ROOT / "config/robots") + "/").replace(
            "../gains/", str(ROOT / "config/gains") + "/")
        extra = "".join(f"  {k}: {v}\n" for k, v in EXAMPLE_PLANT.items())
        text = text.replace("plant:\n", "plant:\n" + extra, 1).replace("duration_s: 60", f"duration_s: {args.duration}", 1)
        out.mkdir(parents=True, exist_ok=True)
        (out / "scenario.yaml").write_text(text)
        cmd = [args.build / "daemon/qarm-sim", out / "scenario.yaml", "--out", out, "--quiet",
               "--initial-q=" + EXAMPLE_START]
        subprocess.run([str(c) for c in cmd], check=False)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(csv.DictReader(open(out / "telemetry.csv")))
    t = [float(r["t"]) for r in rows]
    fig, axes = plt.subplots(2, 4, figsize=(14, 6), sharex=True)
    for j in range(1, 5):
        e = [float(r[f"e_{j}"]) for r in rows]
        bound = [float(r[f"bound_{j}"]) for r in rows]
        dq = [float(r[f"dq_{j}"]) for r in rows]
        c2 = float(rows[0][f"dq_bound_{j}"])
        ax = axes[0][j - 1]
        ax.plot(t, e, lw=1, label="e")
        ax.plot(t, bound, "k:", lw=1, label=r"$\pm h_1\lambda$")
        ax.plot(t, [-b for b in bound], "k:", lw=1)
        ax.set_yscale("symlog", linthresh=0.01)
        ax.set_title(f"Q{j} error inside its barrier", fontsize=9)
        ax = axes[1][j - 1]
        ax.plot(t, dq, lw=1, color="tab:orange", label="dq")
        ax.axhline(c2, color="k", ls=":", lw=1, label=r"$\pm c_2$")
        ax.axhline(-c2, color="k", ls=":", lw=1)
        ax.set_title(f"Q{j} velocity against c_2", fontsize=9)
        ax.set_xlabel("t [s]")
    axes[0][0].set_ylabel("rad (symmetric log)")
    axes[1][0].set_ylabel("rad/s")
    axes[0][0].legend(fontsize=7)
    axes[1][0].legend(fontsize=7)
    fig.suptitle(f"qarm_hw from q(0) = ({EXAMPLE_START}) with "
                 + ", ".join(f"{k} {v}" for k, v in EXAMPLE_PLANT.items()), fontsize=9)
    fig.tight_layout()
    fig.savefig(FIGURES / "robustness_example.png", dpi=110)
    plt.close(fig)
    return json.loads((out / "summary.json").read_text())


HOLD_PAYLOAD_KG = 0.35
HOLD_SECONDS = 120


def hold_heat(args):
    """qarm_hw holding the home pose for 120 s with an unmodelled 0.35 kg: each motor's modelled
    winding temperature (telemetry heat_j: 25 C + heat x 25 C), against the warning and the limit
    at which the arm would slow to rest and hold."""
    out = OUT / "hold_heat"
    if not (args.reuse and (out / "telemetry.csv").exists()):
        text = (ROOT / "config/scenarios/qarm_hw.yaml").read_text()
        text = text.replace("../robots/", str(ROOT / "config/robots") + "/").replace(
            "../gains/", str(ROOT / "config/gains") + "/")
        text = text.replace("plant:\n", f"plant:\n  payload_kg: {HOLD_PAYLOAD_KG}\n", 1)
        text = text.replace("duration_s: 60", f"duration_s: {HOLD_SECONDS}", 1)
        text = text[:text.index("initial_state:")] + "initial_state:\n  q_rad: [0.0, 0.0, 0.0, 0.0]\ntrajectory:\n" + \
            "".join("  - {type: constant, value_rad: 0.0}\n" for _ in range(4))
        out.mkdir(parents=True, exist_ok=True)
        (out / "scenario.yaml").write_text(text)
        cmd = [args.build / "daemon/qarm-sim", out / "scenario.yaml", "--out", out, "--quiet"]
        subprocess.run([str(c) for c in cmd], check=False)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(csv.DictReader(open(out / "telemetry.csv")))
    t = [float(r["t"]) for r in rows]
    fig, ax = plt.subplots(figsize=(8, 4))
    peak = {}
    for j in range(1, 5):
        heat = [float(r[f"heat_{j}"]) for r in rows]
        peak[j] = max(heat)
        ax.plot(t, [25.0 + 25.0 * h for h in heat], lw=1.2, label=f"Q{j}")
    ax.axhline(25.0 + 25.0 * 0.9, color="tab:orange", ls=":", lw=1, label="warning (90 %)")
    ax.axhline(50.0, color="tab:red", ls="--", lw=1, label="limit: slow to rest and hold")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("modelled winding temperature [C]")
    ax.set_title(f"qarm_hw holding home with an unmodelled {HOLD_PAYLOAD_KG} kg for {HOLD_SECONDS} s "
                 "(started at 50 %, 37.5 C)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(FIGURES / "robustness_hold_heat.png", dpi=110)
    plt.close(fig)
    summary = json.loads((out / "summary.json").read_text())
    return {"fault": summary["fault"], "peak_heat": peak,
            "rms_torque_q3": (sum(float(r["tau_3"]) ** 2 for r in rows) / len(rows)) ** 0.5}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--build", type=pathlib.Path, default=ROOT / "build" / "release")
    parser.add_argument("--jobs", type=int, default=0)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--reuse", action="store_true", help="keep sweeps already in out/robustness")
    args = parser.parse_args()
    every = {}
    for set_label, starts, count in START_SETS:
        results = {}
        for label, scenario, gains in CONFIGS:
            results[label] = {}
            for p_label, options in PERTURBATIONS:
                if gains and "baseline" in gains and p_label not in BASELINE_PERTURBATIONS:
                    continue
                out = OUT / slug(set_label) / slug(label) / slug(p_label)
                sweep(args, scenario, gains, options, starts, out)
                results[label][p_label] = tally(out)
        every[set_label] = results
        FIGURES.mkdir(parents=True, exist_ok=True)
        heatmap(results, FIGURES / f"robustness_{slug(set_label)}.png", f"{count} starts {set_label}")
        print_tables(results, f"{count} starts {set_label}")
    (OUT / "results.json").write_text(json.dumps(every, indent=1))
    ratio_plot(every["moderate"], FIGURES / "robustness_error_ratio.png")
    summary = example(args)
    print(f"\nexample run: fault {summary['fault']}, envelope start {summary.get('envelope_start')}")
    print(f"\nhold at home with {HOLD_PAYLOAD_KG} kg for {HOLD_SECONDS} s: {hold_heat(args)}")


def print_tables(results, title):
    print(f"\n## {title}")
    for label, _, _ in CONFIGS:
        print(f"\n{label}\n")
        print("| perturbation | held | refused | faulted | held but a bound crossed | faults | worst max\\|e\\|/lambda |")
        print("|---|---|---|---|---|---|---|")
        for p_label, _ in PERTURBATIONS:
            t = results[label].get(p_label)
            if t is None:
                continue
            faults = ", ".join(f"{k}: {v}" for k, v in sorted(t["faults"].items())) or "-"
            print(f"| {p_label} | {t['held']} | {t['refused']} | {t['faulted']} | {t['violated']} | {faults} | "
                  f"{t['worst_ratio']:.3f} |")


if __name__ == "__main__":
    main()
