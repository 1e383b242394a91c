#!/usr/bin/env python3
"""Robustness sweep of the continuum stage on the split-bottom cell.

Every case is scenes/split_bottom.prm with only --set changes:
Rheology/Model x Geometry/Fill height x Driving/Angular velocity, the
default (iterative) linear solver, no intruders (the continuum stage only;
the shipped release points lie above a 0.01 m fill). One granflow at a time,
one rank, a time-out per case.

Outputs in OUT (default benchmarks/split_bottom/results_sweep):
  sweep.csv   one row per case. Columns: scene, model, fill_height_m, omega_rad_s,
              status (ok | failed | timeout), wall_s (whole process),
              newton_total, newton_max_per_stage, outer_max (largest number
              of FGMRES iterations of one Newton step), outer_mean, n_dofs
              (final mesh), surface_status (band_fits.csv status at z/H = 1),
              message (granflow's last error line when it failed)
  sweep.md    the same as a table
  sweep.png   wall time and outer iterations per case
Run: /usr/bin/python3 benchmarks/split_bottom/robustness_sweep.py [--quick]
"""
import argparse, csv, os, shutil, subprocess, sys, tempfile, time
import os
# This script regenerates its results into the same folders on purpose:
# granflow refuses a folder holding a finished run unless told so.
os.environ.setdefault("GRANFLOW_OVERWRITE", "1")

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.dirname(HERE))
from granflow_outputs import read_csv  # noqa: E402  (granflow's CSVs, by column)
MODELS = ["mu_I", "mu_e", "mu_f", "nonlocal"]
HEIGHTS = [0.01, 0.02, 0.03, 0.04, 0.06, 0.08]
OMEGAS = [0.001, 0.01, 0.1]


def run_case(binary, scene, out, model, height, omega, timeout):
    name = f"{model}_H{height:g}_W{omega:g}"
    d = os.path.join(out, "runs", name)
    shutil.rmtree(d, ignore_errors=True)
    cmd = [binary, scene, "--set", f"Rheology/Model={model}",
           "--set", f"Geometry/Fill height={height:g}",
           "--set", f"Driving/Angular velocity={omega:g}",
           "--set", "Intruders/Release points=",
           "--set", f"Output/Directory={d}", "--set", "Output/VTU=false"]
    t0 = time.time()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        status = "ok" if p.returncode == 0 else "failed"
        err = [l for l in p.stderr.splitlines() if l.strip()]
        message = err[-1][:300] if (err and status != "ok") else ""
    except subprocess.TimeoutExpired:
        status, message = "timeout", f"no result within {timeout} s"
    wall = time.time() - t0
    row = dict(scene=os.path.basename(scene), model=model, fill_height_m=height, omega_rad_s=omega, status=status,
               wall_s=round(wall, 2), newton_total="", newton_max_per_stage="",
               outer_max="", outer_mean="", n_dofs="", surface_status="", message=message)
    hist = os.path.join(d, "newton_history.csv")
    if os.path.exists(hist):
        h = read_csv(hist)
        # A row per Newton iteration; the linear solve of a step is logged on
        # the row of the iterate it started from (the last row of a stage has 0).
        outer = np.asarray(h["linear_iterations"], dtype=float)
        step = outer > 0
        stages = np.asarray(h["stage"], dtype=float)[step]
        row["newton_total"] = int(step.sum())
        row["newton_max_per_stage"] = (int(np.unique(stages, return_counts=True)[1].max())
                                       if stages.size else 0)
        if step.any():
            row["outer_max"] = int(outer[step].max())
            row["outer_mean"] = round(float(outer[step].mean()), 1)
    conv = os.path.join(d, "mesh_convergence.csv")
    if os.path.exists(conv):
        n_dofs = read_csv(conv)["n_dofs"]
        if len(n_dofs):
            row["n_dofs"] = int(n_dofs[-1])
    fits = os.path.join(d, "band_fits.csv")
    if os.path.exists(fits):
        f = read_csv(fits)
        top = [k for k, z in enumerate(f["z_over_H"]) if abs(float(z) - 1.) < 1e-9]
        if top and "status" in f:
            row["surface_status"] = f["status"][top[-1]]
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--granflow", default=os.environ.get("GRANFLOW",
                                                         os.path.join(ROOT, "build", "granflow")))
    ap.add_argument("--scene", default=os.path.join(ROOT, "scenes", "split_bottom.prm"))
    ap.add_argument("--out", default=os.path.join(HERE, "results_sweep"))
    ap.add_argument("--timeout", type=float, default=180.)
    ap.add_argument("--models", default=",".join(MODELS))
    ap.add_argument("--heights", default=",".join(f"{h:g}" for h in HEIGHTS))
    ap.add_argument("--omegas", default=",".join(f"{w:g}" for w in OMEGAS))
    ap.add_argument("--quick", action="store_true", help="H = 0.02 and 0.06, Omega = 0.01 only")
    ap.add_argument("--report-only", action="store_true", help="redo sweep.md/png from sweep.csv")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    table = os.path.join(a.out, "sweep.csv")
    if not a.report_only:
        models = a.models.split(",")
        heights = [0.02, 0.06] if a.quick else [float(h) for h in a.heights.split(",")]
        omegas = [0.01] if a.quick else [float(w) for w in a.omegas.split(",")]
        # A copy of the binary: a rebuild during the sweep cannot mix versions.
        tmp = tempfile.mkdtemp(prefix="granflow_sweep_")
        binary = os.path.join(tmp, "granflow")
        shutil.copy2(a.granflow, binary)
        rows = []
        for model in models:
            for h in heights:
                for w in omegas:
                    r = run_case(binary, a.scene, a.out, model, h, w, a.timeout)
                    rows.append(r)
                    print(f"{model:9s} H = {h:<5g} Omega = {w:<6g} {r['status']:8s} "
                          f"{r['wall_s']:7.1f} s  Newton {r['newton_total']}  outer max "
                          f"{r['outer_max']}  {r['surface_status']} {r['message'][:80]}",
                          flush=True)
                    with open(table, "w", newline="") as f:
                        wr = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
                        wr.writeheader()
                        wr.writerows(rows)
        shutil.rmtree(tmp, ignore_errors=True)
    with open(table, newline="") as f:
        rows = list(csv.DictReader(f))
    ok = sum(r["status"] == "ok" for r in rows)
    fast = sum(r["status"] == "ok" and float(r["wall_s"]) <= 60. for r in rows)
    with open(os.path.join(a.out, "sweep.md"), "w") as f:
        f.write(f"{ok}/{len(rows)} cases converge, {fast} of them within 60 s.\n\n")
        f.write("| scene | model | H [m] | Omega [rad/s] | status | wall [s] | Newton | max/stage "
                "| outer max | outer mean | DoFs | surface band | message |\n")
        f.write("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n")
        for r in rows:
            f.write("| " + " | ".join(str(r.get(k, "")) for k in
                    ["scene", "model", "fill_height_m", "omega_rad_s", "status", "wall_s", "newton_total",
                     "newton_max_per_stage", "outer_max", "outer_mean", "n_dofs",
                     "surface_status", "message"]) + " |\n")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: no sweep.png (use Debian's /usr/bin/python3)")
        return 0
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    markers = {"mu_I": "o", "mu_e": "s", "mu_f": "^", "nonlocal": "D"}
    colours = {0.001: "C0", 0.01: "C1", 0.1: "C2"}
    for r in rows:
        h, w = float(r["fill_height_m"]), float(r["omega_rad_s"])
        m, c = markers.get(r["model"], "x"), colours.get(w, "k")
        face = c if r["status"] == "ok" else "none"
        ax[0].scatter(h, float(r["wall_s"]), marker=m, edgecolors=c, facecolors=face)
        if r["outer_max"]:
            ax[1].scatter(h, float(r["outer_max"]), marker=m, edgecolors=c, facecolors=face)
    for name, m in markers.items():
        ax[0].scatter([], [], marker=m, color="k", label=name)
    for w, c in colours.items():
        ax[0].scatter([], [], marker="o", color=c, label=f"Omega = {w:g}")
    ax[0].axhline(60., color="r", lw=0.8, ls="--")
    ax[0].set(xlabel="fill height H [m]", ylabel="wall time [s]", yscale="log",
              title="split-bottom sweep (open: failed / time-out)")
    ax[0].legend(fontsize=7, ncol=2)
    ax[1].axhline(150., color="r", lw=0.8, ls="--")
    ax[1].set(xlabel="fill height H [m]", ylabel="FGMRES iterations, worst Newton step",
              yscale="log", title="outer linear iterations (target <= 150)")
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "sweep.png"), dpi=120)
    print(f"{ok}/{len(rows)} converge, {fast} within 60 s: {a.out}/sweep.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
