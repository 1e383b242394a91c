#!/usr/bin/python3
"""Cost growth with N on one core: the 22-degree chute (6000 flowing particles,
t = 20 state) tiled NX x NY times in the periodic x-y plane, STEPS steps
each, with the depth-profile coarse graining every CG_EVERY steps and one
full power-Voronoi tessellation every VORONOI_EVERY steps. Fits
T_step = a N^b (log-log least squares) and the same for the CG and the
Voronoi cost per snapshot; the dissertation measured b = 1.17 for the step
(docs/physics.md 6). Writes results/scaling.csv, results/scaling.png and prints the
table for benchmarks/dpm/README.md.

Usage: benchmarks/dpm/run_scaling.py [STEPS=2000] [TILINGS=1x1,2x1,2x2,4x2]
Needs build/dem/granflow_dem_cg_chute.
"""
import csv
import math
import os
import subprocess
import sys
import tempfile
import os
# This script regenerates its results into the same folders on purpose:
# granflow refuses a folder holding a finished run unless told so.
os.environ.setdefault("GRANFLOW_OVERWRITE", "1")

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from granflow_outputs import read_summary  # noqa: E402

here = os.path.dirname(os.path.abspath(__file__))
root = os.path.abspath(os.path.join(here, "..", ".."))
exe = os.path.join(root, "build", "dem", "granflow_dem_cg_chute")
data = os.environ.get("STATE", os.path.join(root, "data", "chute_t20.data"))
steps = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
tilings = (sys.argv[2] if len(sys.argv) > 2 else "1x1,2x1,2x2,4x2").split(",")
cg_every = 100
voronoi_every = 1000


def fit(n, t):
    b, loga = np.polyfit(np.log(n), np.log(t), 1)
    return math.exp(loga), b


rows = []
with tempfile.TemporaryDirectory() as tmp:
    for tl in tilings:
        nx, ny = tl.split("x")
        prefix = os.path.join(tmp, "s" + tl)
        cmd = [exe, data, str(steps), "--every", str(cg_every), "--voronoi-every", str(voronoi_every),
               "--sample-every", str(steps), "--replicate", f"{nx},{ny}", "--out", prefix]
        subprocess.run(cmd, check=True, stderr=subprocess.DEVNULL)
        s = read_summary(prefix + "_summary.txt")
        rows.append({
            "tiling": tl,
            "n_flowing": int(s["n_flowing"]),
            "seconds_per_step": s["seconds_per_step"],
            "flowing_particle_steps_per_second": s["flowing_particle_steps_per_second"],
            "cg_seconds_per_snapshot": s["cg_profile_contacts_seconds_per_snapshot"] + s["cg_profile_grid_seconds_per_snapshot"],
            "voronoi_seconds_per_snapshot": s.get("voronoi_seconds_per_snapshot", float("nan")),
        })
        print(rows[-1], flush=True)

os.makedirs(os.path.join(here, "results"), exist_ok=True)
with open(os.path.join(here, "results", "scaling.csv"), "w") as f:
    w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
    w.writeheader()
    w.writerows(rows)

n = np.array([r["n_flowing"] for r in rows], float)
fits = {}
for key in ("seconds_per_step", "cg_seconds_per_snapshot", "voronoi_seconds_per_snapshot"):
    t = np.array([r[key] for r in rows])
    fits[key] = fit(n, t)

print("\n| N flowing | tiling | ms/step | flowing-particle-steps/s | CG ms/snapshot | Voronoi s/snapshot |")
print("|---|---|---|---|---|---|")
for r in rows:
    print(f"| {r['n_flowing']} | {r['tiling']} | {r['seconds_per_step']*1e3:.3f} | "
          f"{r['flowing_particle_steps_per_second']:.3e} | {r['cg_seconds_per_snapshot']*1e3:.2f} | "
          f"{r['voronoi_seconds_per_snapshot']:.3f} |")
for k, (a, b) in fits.items():
    print(f"fit {k}: a = {a:.3e}, b = {b:.3f}")

fig, ax = plt.subplots(figsize=(6, 4.5))
for key, label in (("seconds_per_step", "DPM step"), ("cg_seconds_per_snapshot", "CG depth profile / snapshot"),
                   ("voronoi_seconds_per_snapshot", "power Voronoi / snapshot")):
    t = np.array([r[key] for r in rows])
    a, b = fits[key]
    ax.loglog(n, t, "o", label=f"{label}: b = {b:.2f}")
    ax.loglog(n, a * n ** b, "--", color=ax.lines[-1].get_color())
ax.loglog(n, fits["seconds_per_step"][0] * n[0] ** fits["seconds_per_step"][1] * (n / n[0]) ** 1.17, ":",
          color="k", label="N^1.17 (dissertation)")
ax.set_xlabel("flowing particles N")
ax.set_ylabel("seconds")
ax.set_title(f"cost growth, 1 core, {steps} steps per N")
ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig(os.path.join(here, "results", "scaling.png"), dpi=110)
