#!/usr/bin/python3
"""The full 3D split-bottom ring against the axisymmetric cell.

Runs the target cell (mu_e, H/R_s = 0.24) three ways: the 3D ring
(Geometry/Dimension = 3) on 1 and on 2 MPI ranks, the axisymmetric cell on
the same (r, z) mesh, and the mesh-converged axisymmetric cell of
scenes/split_bottom.prm. Writes results_3d/omega_3d_vs_axisymmetric.png,
results_3d/band_fits_3d.csv and results_3d/summary.md (R_c, W per height,
differences, DoFs, wall times, the 1-vs-2-rank speed-up and the load average
during the runs, since the machine may be shared).

usage: compare_3d.py [--granflow PATH] [--out DIR] [--radial N] [--axial N]
                     [--azimuthal N] [--ranks 1,2]
"""
import argparse, csv, os, subprocess, time
import os
# This script regenerates its results into the same folders on purpose:
# granflow refuses a folder holding a finished run unless told so.
os.environ.setdefault("GRANFLOW_OVERWRITE", "1")

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
repo = os.path.abspath(os.path.join(here, "..", ".."))
SCENE = os.path.join(repo, "scenes", "split_bottom.prm")
HEIGHTS = "0.25, 0.5, 0.75, 1"


def run(granflow, out, name, sets, ranks=1):
    d = os.path.join(out, "runs", name)
    os.makedirs(d, exist_ok=True)
    cmd = [granflow, SCENE]
    if ranks > 1:
        cmd = ["mpirun", "-np", str(ranks), "--bind-to", "none"] + cmd
    for s in sets + [f"Output/Directory={d}", "Output/Verbose=false",
                     f"Output/Profile heights={HEIGHTS}", "Intruders/Release points="]:
        cmd += ["--set", s]
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_mpi_yield_when_idle="1")
    load0 = os.getloadavg()[0]
    t0 = time.time()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.time() - t0
    if p.returncode:
        raise SystemExit(f"{name} failed:\n{p.stdout[-2000:]}\n{p.stderr[-2000:]}")
    with open(os.path.join(d, "band_fits.csv")) as f:
        fits = list(csv.DictReader(f))
    with open(os.path.join(d, "omega_profiles.csv")) as f:
        rows = list(csv.DictReader(f))
    dofs = next((l.split(",")[2] for l in open(os.path.join(d, "mesh_convergence.csv")).read().splitlines()[-1:]), "?")
    prof = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    print(f"{name}: {wall:.1f} s, {dofs} DoFs, load {load0:.1f}->{os.getloadavg()[0]:.1f}", flush=True)
    return {"name": name, "wall": wall, "fits": fits, "prof": prof, "dofs": dofs,
            "ranks": ranks, "load": 0.5 * (load0 + os.getloadavg()[0])}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--granflow", default=os.path.join(repo, "build", "granflow"))
    ap.add_argument("--out", default=os.path.join(here, "results_3d"))
    ap.add_argument("--radial", type=int, default=12)
    ap.add_argument("--axial", type=int, default=3)
    ap.add_argument("--azimuthal", type=int, default=48)
    ap.add_argument("--ranks", default="1,2")
    a = ap.parse_args()
    mesh = [f"Geometry/Radial cells={a.radial}", f"Geometry/Axial cells={a.axial}",
            f"Geometry/Azimuthal cells={a.azimuthal}", "Geometry/Split refinements=0",
            "Solver/Global refinements=0", "Solver/Adaptive cycles=0"]
    runs = []
    for ranks in [int(x) for x in a.ranks.split(",")]:
        runs.append(run(a.granflow, a.out, f"3d_{ranks}rank", mesh + ["Geometry/Dimension=3",
                        "Output/VTU=true"], ranks))
    same = run(a.granflow, a.out, "axisymmetric_same_mesh", mesh + ["Output/VTU=false"])
    conv = run(a.granflow, a.out, "axisymmetric_converged", ["Output/VTU=false"])
    three = runs[0]

    with open(os.path.join(a.out, "band_fits_3d.csv"), "w") as f:
        f.write("run,ranks,dofs,wall_s,z_over_H,R_c,W,residual_symmetric\n")
        for r in runs + [same, conv]:
            for fit in r["fits"]:
                f.write(f"{r['name']},{r['ranks']},{r['dofs']},{r['wall']:.2f},{fit['z_over_H']},"
                        f"{fit['R_c']},{fit['W']},{fit['residual_symmetric']}\n")

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, key, title in [(axes[0], "omega_z1", "top, z/H = 1"), (axes[1], "omega_z0.5", "z/H = 0.5")]:
        ax.plot(conv["prof"]["r"], conv["prof"][key], "k-", lw=2.5, alpha=0.35,
                label=f"axisymmetric, converged ({conv['dofs']} DoFs)")
        ax.plot(same["prof"]["r"], same["prof"][key], "b-", label=f"axisymmetric, same (r, z) mesh ({same['dofs']} DoFs)")
        ax.plot(three["prof"]["r"], three["prof"][key], "r--", label=f"3D ring ({three['dofs']} DoFs)")
        ax.set_xlabel("r [m]"); ax.set_ylabel("omega = u_theta / (r Omega)"); ax.set_title(title)
        ax.axvline(0.085, color="gray", lw=0.8, ls=":")
        ax.legend(fontsize=7)
    fig.suptitle("Split-bottom cell, mu_e, H/R_s = 0.24: full 3D ring vs axisymmetric")
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "omega_3d_vs_axisymmetric.png"), dpi=120)

    lines = ["# Full 3D ring vs axisymmetric cell (mu_e, H/R_s = 0.24)", "",
             f"3D mesh: {a.radial} radial x {a.azimuthal} azimuthal x {a.axial} axial coarse cells, "
             "no refinement; the axisymmetric run on the same (r, z) mesh isolates the 3D "
             "discretisation, the converged axisymmetric run shows the mesh error of both.", "",
             "| z/H | R_c 3D [m] | R_c axisym. same mesh | R_c converged | W 3D [m] | W axisym. same mesh | W converged | |dR_c|/W (3D vs same) | |dW|/W |",
             "|---|---|---|---|---|---|---|---|---|"]
    for f3, fs, fc in zip(three["fits"], same["fits"], conv["fits"]):
        W = float(fs["W"])
        lines.append(f"| {f3['z_over_H']} | {float(f3['R_c']):.6f} | {float(fs['R_c']):.6f} | {float(fc['R_c']):.6f} | "
                     f"{float(f3['W']):.6f} | {W:.6f} | {float(fc['W']):.6f} | "
                     f"{abs(float(f3['R_c']) - float(fs['R_c'])) / W:.2e} | {abs(float(f3['W']) - W) / W:.2e} |")
    lines += ["", "| run | ranks | DoFs | wall [s] | load average |", "|---|---|---|---|---|"]
    for r in runs + [same, conv]:
        lines.append(f"| {r['name']} | {r['ranks']} | {r['dofs']} | {r['wall']:.1f} | {r['load']:.1f} |")
    if len(runs) > 1:
        lines += ["", f"3D speed-up 1 -> {runs[1]['ranks']} ranks: {runs[0]['wall'] / runs[1]['wall']:.2f}x "
                  "(wall time of the whole run, including start-up and output)."]
    open(os.path.join(a.out, "summary.md"), "w").write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
