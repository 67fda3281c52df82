"""What the scripts share: where the project and its Release build are, the Debian packages a
script installs for itself, how a number is printed in a table, and a qarm-sweep run whose exit
status 1 (a run did not pass) is a result rather than an error.

A script in a folder under scripts/ imports it with

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    import qarm_scripts
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BUILD = ROOT / "build/release"
QARMD = BUILD / "daemon/qarmd"


def ensure_packages(tools):
    """Installs the Debian package of each (tool, package) whose tool is not on PATH, as root or
    through sudo."""
    missing = sorted({package for tool, package in tools if shutil.which(tool) is None})
    if not missing:
        return
    sudo = [] if os.geteuid() == 0 else ["sudo"]
    env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
    subprocess.run(sudo + ["apt-get", "update"], check=True, env=env)
    subprocess.run(sudo + ["apt-get", "install", "-y", "--no-install-recommends"] + missing, check=True, env=env)


def fmt(value, digits=3):
    """`value` with `digits` decimals, or "-" for none."""
    return "-" if value is None else f"{value:.{digits}f}"


def run(cmd):
    """Runs `cmd` (shown on stderr first), its output discarded; its exit status."""
    print("+", " ".join(str(c) for c in cmd), file=sys.stderr, flush=True)
    return subprocess.run([str(c) for c in cmd], check=False, stdout=subprocess.DEVNULL).returncode


def sweep(build, scenario, out, *args):
    """qarm-sweep of `scenario` into `out` with `args`; exits if it wrote no summary."""
    run([Path(build) / "daemon/qarm-sweep", scenario, "--out", out, *args])
    if not (Path(out) / "summary.json").exists():
        sys.exit(f"qarm-sweep wrote no summary in {out}")
