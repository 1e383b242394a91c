#!/usr/bin/python3
"""Plate-driven shear cells of chapter 5 with the DPM (scene dpm_plate_shear).

Runs granflow on the shipped scenes -- 3D with vertical gravity, 2D disks with
gravity along the flow ("horizontal") and 2D with vertical gravity -- and
writes, per run, the velocity profile and the plate's pressure/height history
as PNG, plus a table (summary.md) of the stress and momentum balances.

usage: benchmarks/dpm/run_plate_shear.py [--granflow build/granflow]
         [--out benchmarks/dpm/results/plate_shear] [--quick]
--quick: a tenth of the steps (a smoke run, not a steady state).
"""
import argparse
import csv
import os
import subprocess
import sys
import time
import os
# This script regenerates its results into the same folders on purpose:
# granflow refuses a folder holding a finished run unless told so.
os.environ.setdefault("GRANFLOW_OVERWRITE", "1")

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

RUNS = [
    ("3d_vertical", "scenes/dpm_plate_shear.prm", []),
    ("2d_horizontal", "scenes/dpm_plate_shear_2d.prm", []),
    ("2d_vertical", "scenes/dpm_plate_shear_2d.prm",
     ["Cell/Gravity angle=0", "Plates/Pressure=20", "Plates/Velocity=2"]),
]


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--granflow", default=os.path.join(ROOT, "build", "granflow"))
    ap.add_argument("--out", default=os.path.join(HERE, "results", "plate_shear"))
    ap.add_argument("--quick", action="store_true")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    rows = []
    for name, scene, sets in RUNS:
        out = os.path.join(a.out, "runs", name)
        cmd = [a.granflow, os.path.join(ROOT, scene), "--set", "Output/Directory=" + out,
               "--set", "Output/Snapshot every=0"]  # no particle VTUs: timed runs
        for s in sets:
            cmd += ["--set", s]
        if a.quick:
            cmd += ["--set", "Particles/Settling steps=20000", "--set", "Particles/Steps=20000",
                    "--set", "Measurements/Start step=10000"]
        print("run:", " ".join(cmd), flush=True)
        t0 = time.time()
        r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        with open(os.path.join(a.out, name + ".log"), "w") as f:
            f.write(r.stdout)
        if r.returncode != 0:
            print(r.stdout)
            sys.exit("granflow failed for " + name)
        wall = time.time() - t0
        summ = {q["quantity"]: q for q in read_csv(os.path.join(out, "summary.csv"))}
        prof = read_csv(os.path.join(out, "profile.csv"))
        ts = read_csv(os.path.join(out, "plate_timeseries.csv"))
        val = lambda k: float(summ[k]["mean"])
        ci = lambda k: float(summ[k]["ci95"]) if summ[k]["ci95"] else float("nan")
        P0, V, h = val("P0"), val("V"), val("plate_z")

        fig, ax = plt.subplots(1, 2, figsize=(10, 4))
        pz = [float(p["z"]) for p in prof if float(p["particles_per_sample"]) >= 1.0]
        pu = [float(p["u_x"]) / V for p in prof if float(p["particles_per_sample"]) >= 1.0]
        pe = [float(p["ci95"]) / V for p in prof if float(p["particles_per_sample"]) >= 1.0]
        ax[0].errorbar(pu, [z / h for z in pz], xerr=pe, fmt="o-", ms=3)
        ax[0].axvline(0, color="k", lw=0.5)
        ax[0].axvline(1, color="k", lw=0.5, ls="--")
        ax[0].set_xlabel("u_x / V")
        ax[0].set_ylabel("z / h (h: plate height)")
        ax[0].set_title(name + ": velocity profile")
        t = [float(x["time"]) for x in ts]
        ax[1].plot(t, [float(x["P_top"]) / P0 for x in ts], lw=0.3, label="P_top / P0")
        ax[1].plot(t, [float(x["plate_z"]) / h for x in ts], lw=1.0, label="plate z / <h>")
        ax[1].axhline(1, color="k", lw=0.5)
        ax[1].set_ylim(0, 2.5)
        ax[1].set_xlabel("time")
        ax[1].legend()
        ax[1].set_title("plate pressure and height")
        fig.tight_layout()
        fig.savefig(os.path.join(a.out, name + ".png"), dpi=120)
        plt.close(fig)

        tau_top = val("tau_top")
        rows.append((name, val("n_bulk"), wall, h, val("P_top") / P0, ci("P_top") / P0,
                     val("P_base") / P0, tau_top, ci("tau_top"), val("tau_base"),
                     ci("tau_base"), val("momentum_rate_x"), val("momentum_rate_z"),
                     val("momentum_residual"), tau_top / val("P_top")))
    hdr = ("| run | N | wall s | h | P_top/P0 | P_base/P0 | tau_top | tau_base | "
           "dP_x/dt/A | dP_z/dt/A | residual | tau_top/P_top |\n|" + "---|" * 12 + "\n")
    lines = [hdr]
    for r in rows:
        lines.append("| %s | %d | %.1f | %.2f | %.3f +- %.3f | %.3f | %.3f +- %.3f | "
                     "%.3f +- %.3f | %.3g | %.3g | %.1e | %.3f |\n" % r)
    with open(os.path.join(a.out, "summary.md"), "w") as f:
        f.write("Plate-shear runs (%s)\n\n" % ("quick" if a.quick else "full"))
        f.writelines(lines)
    sys.stdout.writelines(lines)


if __name__ == "__main__":
    main()
