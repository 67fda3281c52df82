#!/usr/bin/python3
"""Figures like the paper's Figs. 3-5 from qarm-sim telemetry, and a grid map from qarm-sweep.

  scripts/study/plot_figures.py runs  --out PREFIX  LABEL=DIR [LABEL=DIR ...]
      PREFIX_tracking.png (Fig. 3: x_d and q, and e inside +-bound, for Q2 and Q3),
      PREFIX_velocity.png (Fig. 4: dq against +-c2), PREFIX_uncertainty.png (Fig. 5: d and
      d_hat for the first run, and d - d_hat), from DIR/telemetry.csv of each run.
  scripts/study/plot_figures.py compare  --out FILE.png  LABEL=DIR [LABEL=DIR ...]
      |e| of Q2 and Q3 on a log scale against lambda(t), one line per run (one per controller).
  scripts/study/plot_figures.py grid  --out FILE.png  SWEEP_DIR [TITLE]
      worst |e|/lambda after T_p of Q2 and Q3 over the initial positions, faults marked.
"""
import argparse
import csv
import math
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.colors  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402

JOINTS = (2, 3)


def load(directory):
    with open(pathlib.Path(directory) / "telemetry.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    return {key: [float(r[key]) for r in rows] for key in rows[0]}


def runs(args):
    data = [(label, load(d)) for label, d in (item.split("=", 1) for item in args.runs)]
    colours = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple"]

    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True)
    for col, j in enumerate(JOINTS):
        ax_q, ax_e = axes[0][col], axes[1][col]
        ax_q.plot(data[0][1]["t"], data[0][1][f"xd_{j}"], "k--", lw=1.2, label="$x_d$")
        for (label, d), c in zip(data, colours):
            ax_q.plot(d["t"], d[f"q_{j}"], color=c, lw=1, label=label)
            ax_e.plot(d["t"], d[f"e_{j}"], color=c, lw=1, label=label)
        d0 = data[0][1]
        ax_e.plot(d0["t"], d0[f"bound_{j}"], "k:", lw=1, label=r"$\pm h_1\lambda$")
        ax_e.plot(d0["t"], [-b for b in d0[f"bound_{j}"]], "k:", lw=1)
        ax_q.set_title(f"Q{j} tracking")
        ax_q.set_ylabel("rad")
        ax_e.set_title(f"Q{j} error inside the envelope")
        ax_e.set_ylabel("rad")
        ax_e.set_xlabel("t [s]")
        ax_q.legend(fontsize=8, loc="upper right")
    # The envelope is the interesting part: zoom the error axes onto it after the first second.
    for col, j in enumerate(JOINTS):
        late = [abs(b) for t, b in zip(data[0][1]["t"], data[0][1][f"bound_{j}"]) if t >= 1.0]
        if late:
            axes[1][col].set_ylim(-3 * max(late), 3 * max(late))
    fig.tight_layout()
    fig.savefig(f"{args.out}_tracking.png", dpi=110)
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharex=True)
    for col, j in enumerate(JOINTS):
        ax = axes[col]
        for (label, d), c in zip(data, colours):
            ax.plot(d["t"], d[f"dq_{j}"], color=c, lw=1, label=label)
        bound = data[0][1][f"dq_bound_{j}"][0]
        if math.isfinite(bound):
            ax.axhline(bound, color="k", ls=":", lw=1, label=r"$\pm c_2$")
            ax.axhline(-bound, color="k", ls=":", lw=1)
        ax.set_title(f"Q{j} velocity against its bound")
        ax.set_ylabel("rad/s")
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    fig.savefig(f"{args.out}_velocity.png", dpi=110)
    plt.close(fig)

    label, d = data[0]
    fig, axes = plt.subplots(2, 2, figsize=(11, 6), sharex=True)
    for col, j in enumerate(JOINTS):
        axes[0][col].plot(d["t"], d[f"d_{j}"], color="tab:gray", lw=1, label="$d$")
        axes[0][col].plot(d["t"], d[f"dhat_{j}"], color="tab:blue", lw=1, label=r"$\hat d$")
        axes[0][col].set_title(f"Q{j} lumped uncertainty and its estimate ({label})")
        axes[0][col].set_ylabel("rad/s$^2$")
        axes[0][col].legend(fontsize=8, loc="upper right")
        axes[1][col].plot(d["t"], [a - b for a, b in zip(d[f"d_{j}"], d[f"dhat_{j}"])], color="tab:red", lw=1)
        axes[1][col].set_title(rf"Q{j} estimation error $d - \hat d$")
        axes[1][col].set_ylabel("rad/s$^2$")
        axes[1][col].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(f"{args.out}_uncertainty.png", dpi=110)
    plt.close(fig)


def compare(args):
    data = [(label, load(d)) for label, d in (item.split("=", 1) for item in args.runs)]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for col, j in enumerate(JOINTS):
        ax = axes[col]
        for label, d in data:
            ax.semilogy(d["t"], [max(abs(e), 1e-6) for e in d[f"e_{j}"]], lw=0.8, label=label)
        d0 = data[0][1]
        ax.semilogy(d0["t"], d0[f"bound_{j}"], "k--", lw=1.2, label=r"$h_1\lambda$ (envelope)")
        ax.set_title(f"Q{j} |error| against the envelope")
        ax.set_xlabel("t [s]")
        ax.set_ylim(1e-5, 1.0)
    axes[0].set_ylabel("rad")
    axes[1].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    plt.close(fig)


def grid(args):
    with open(pathlib.Path(args.sweep) / "runs.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    q2 = sorted({float(r["q0_2"]) for r in rows})
    q3 = sorted({float(r["q0_3"]) for r in rows})
    worst = [[math.nan] * len(q2) for _ in q3]
    faults = []
    for r in rows:
        i, k = q3.index(float(r["q0_3"])), q2.index(float(r["q0_2"]))
        if r["fault_reason"]:
            faults.append((float(r["q0_2"]), float(r["q0_3"])))
            continue
        worst[i][k] = max(float(r["max_error_ratio_2"]), float(r["max_error_ratio_3"]))
    fig, ax = plt.subplots(figsize=(6, 5))
    step2 = (q2[1] - q2[0]) if len(q2) > 1 else 1
    step3 = (q3[1] - q3[0]) if len(q3) > 1 else 1
    # Log colours around 1: below 1 the run stayed inside the envelope, above it did not.
    norm = matplotlib.colors.LogNorm(vmin=0.05, vmax=20)
    image = ax.imshow([[max(v, 0.05) if v == v else v for v in row] for row in worst], origin="lower",
                      norm=norm, cmap="RdYlGn_r",
                      extent=(q2[0] - step2 / 2, q2[-1] + step2 / 2, q3[0] - step3 / 2, q3[-1] + step3 / 2))
    bar = fig.colorbar(image, ax=ax, label=r"worst $|e|/\lambda$ after $T_p$ (Q2, Q3); > 1 left the envelope")
    bar.ax.axhline(1.0, color="k", lw=1)
    if faults:
        ax.scatter([a for a, _ in faults], [b for _, b in faults], marker="x", color="red", label="fault")
        ax.legend(loc="upper right", fontsize=8)
    ax.set_xlabel("initial q2 [rad]")
    ax.set_ylabel("initial q3 [rad]")
    ax.set_title(args.title or pathlib.Path(args.sweep).name, fontsize=10)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("runs")
    p.add_argument("--out", required=True)
    p.add_argument("runs", nargs="+")
    c = sub.add_parser("compare")
    c.add_argument("--out", required=True)
    c.add_argument("runs", nargs="+")
    g = sub.add_parser("grid")
    g.add_argument("--out", required=True)
    g.add_argument("sweep")
    g.add_argument("title", nargs="?")
    args = parser.parse_args()
    {"runs": runs, "compare": compare, "grid": grid}[args.command](args)


if __name__ == "__main__":
    main()
