#!/usr/bin/python3
"""The full 3D split-bottom ring on growing meshes: linear iterations per
Newton step against mesh size, cost per Newton step, memory.

Each case is scenes/split_bottom.prm with Geometry/Dimension = 3 and only
--set changes: the coarse mesh (Radial x Azimuthal x Axial cells, no split,
global or adaptive refinement, so the mesh is exactly the one named), the
rheology, the number of MPI ranks. Everything else (eps_hat continuation,
FGMRES with the block preconditioner, tolerances) is the scene's default.

Outputs in OUT (default benchmarks/split_bottom/results_ring):
  ring_scaling.csv  one row per run. Columns: model, ranks, radial, azimuthal,
                    axial, cells, dofs, status (ok | failed | timeout),
                    newton_total, outer_max and outer_mean (FGMRES iterations
                    per Newton step), cg_mean (inner velocity CG iterations
                    per FGMRES iteration), wall_s (solver), s_per_newton,
                    us_per_newton_dof_rank (s_per_newton x ranks / dofs, in
                    microseconds), peak_rss_mb (largest rank)
  ring_scaling.md   the same as a table
  ring_scaling.png  iterations per Newton step and cost per DoF against DoFs

usage: ring_scaling.py [--granflow PATH] [--out DIR] [--cases SPEC] [--report-only]
  SPEC: semicolon-separated model:ranks:radial:azimuthal:axial, e.g.
  "mu_e:1:12:48:3;mu_e:2:24:96:14" (the default is the measured set)
"""
import argparse, csv, os, re, shutil, subprocess, sys, tempfile, time
import os
# This script regenerates its results into the same folders on purpose:
# granflow refuses a folder holding a finished run unless told so.
os.environ.setdefault("GRANFLOW_OVERWRITE", "1")

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.dirname(HERE))
from granflow_outputs import read_csv  # noqa: E402

DEFAULT_CASES = ("mu_e:1:12:48:3;mu_e:1:18:72:6;mu_e:2:18:72:6;mu_e:2:24:96:16;"
                 "nonlocal:1:12:48:3")
FIELDS = ["model", "ranks", "radial", "azimuthal", "axial", "cells", "dofs", "status",
          "newton_total", "outer_max", "outer_mean", "cg_mean", "wall_s", "s_per_newton",
          "us_per_newton_dof_rank", "peak_rss_mb"]


def run_case(binary, out, model, ranks, radial, azimuthal, axial, timeout):
    name = f"{model}_{ranks}r_{radial}x{azimuthal}x{axial}"
    d = os.path.join(out, "runs", name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    cmd = ["/usr/bin/time", "-f", "peak_rss_kb %M"]
    if ranks > 1:
        cmd += ["mpirun", "-np", str(ranks), "--bind-to", "core"]
    cmd += [binary, os.path.join(ROOT, "scenes", "split_bottom.prm")]
    for s in ["Geometry/Dimension=3", f"Geometry/Radial cells={radial}",
              f"Geometry/Azimuthal cells={azimuthal}", f"Geometry/Axial cells={axial}",
              "Geometry/Split refinements=0", "Solver/Global refinements=0",
              "Solver/Adaptive cycles=0", f"Rheology/Model={model}",
              "Intruders/Release points=", "Output/VTU=false", f"Output/Directory={d}"]:
        cmd += ["--set", s]
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    row = dict(model=model, ranks=ranks, radial=radial, azimuthal=azimuthal, axial=axial)
    try:
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                           timeout=timeout, env=env)
        log = p.stdout
        row["status"] = "ok" if p.returncode == 0 else "failed"
    except subprocess.TimeoutExpired as e:
        log = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        row["status"] = "timeout"
    with open(os.path.join(d, "log.txt"), "w") as f:
        f.write(log)
    m = re.search(r"Mesh: (\d+) cells, (\d+) DoFs", log)
    if m:
        row["cells"], row["dofs"] = int(m.group(1)), int(m.group(2))
    m = re.search(r"Converged in \d+ stages, wall time ([0-9.eE+-]+) s", log)
    if m:
        row["wall_s"] = round(float(m.group(1)), 1)
    m = re.search(r"peak_rss_kb (\d+)", log)
    if m:
        row["peak_rss_mb"] = round(int(m.group(1)) / 1024.)
    steps = [(int(a), int(b)) for a, b in
             re.findall(r"linear its (\d+) \(velocity CG (\d+)\)", log)]
    hist = os.path.join(d, "newton_history.csv")
    if os.path.exists(hist):
        h = read_csv(hist)
        outer = [int(x) for x in h["linear_iterations"] if int(x) > 0]
        if outer:
            row["newton_total"] = len(outer)
            row["outer_max"] = max(outer)
            row["outer_mean"] = round(sum(outer) / len(outer), 1)
    if steps:
        row["cg_mean"] = round(sum(c for _, c in steps) / max(1, sum(o for o, _ in steps)), 1)
    if row.get("wall_s") and row.get("newton_total") and row.get("dofs"):
        spn = row["wall_s"] / row["newton_total"]
        row["s_per_newton"] = round(spn, 2)
        row["us_per_newton_dof_rank"] = round(1e6 * spn * ranks / row["dofs"], 1)
    return row


def report(out, rows):
    with open(os.path.join(out, "ring_scaling.md"), "w") as f:
        f.write("| " + " | ".join(FIELDS) + " |\n|" + "---|" * len(FIELDS) + "\n")
        for r in rows:
            f.write("| " + " | ".join(str(r.get(k, "")) for k in FIELDS) + " |\n")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib missing: no ring_scaling.png (use Debian's /usr/bin/python3)")
        return
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for model, marker in (("mu_e", "s"), ("nonlocal", "D")):
        for ranks, colour in ((1, "C0"), (2, "C1")):
            sel = [r for r in rows if r["model"] == model and int(r["ranks"]) == ranks
                   and r.get("outer_max") not in ("", None)]
            if not sel:
                continue
            x = [float(r["dofs"]) for r in sel]
            lab = f"{model}, {ranks} rank{'s' if ranks > 1 else ''}"
            ax[0].plot(x, [float(r["outer_max"]) for r in sel], marker=marker, color=colour,
                       ls="-", label=lab + " (max)")
            ax[0].plot(x, [float(r["outer_mean"]) for r in sel], marker=marker, color=colour,
                       ls=":", mfc="none", label=lab + " (mean)")
            ax[1].plot(x, [float(r["us_per_newton_dof_rank"]) for r in sel], marker=marker,
                       color=colour, label=lab)
    ax[0].set(xscale="log", yscale="log", xlabel="DoFs", ylabel="FGMRES iterations per Newton step",
              title="3D ring: outer iterations against mesh size")
    ax[1].set(xscale="log", xlabel="DoFs", ylabel="us per Newton step per DoF per rank",
              title="3D ring: cost of a Newton step")
    for a in ax:
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "ring_scaling.png"), dpi=120)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--granflow", default=os.environ.get("GRANFLOW",
                                                         os.path.join(ROOT, "build", "granflow")))
    ap.add_argument("--out", default=os.path.join(HERE, "results_ring"))
    ap.add_argument("--cases", default=DEFAULT_CASES)
    ap.add_argument("--timeout", type=float, default=3600.)
    ap.add_argument("--report-only", action="store_true")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    table = os.path.join(a.out, "ring_scaling.csv")
    rows = []
    if os.path.exists(table):
        with open(table, newline="") as f:
            rows = list(csv.DictReader(f))
    if not a.report_only:
        # A copy of the binary: a rebuild during the runs cannot mix versions.
        tmp = tempfile.mkdtemp(prefix="granflow_ring_")
        binary = os.path.join(tmp, "granflow")
        shutil.copy2(a.granflow, binary)
        for spec in a.cases.split(";"):
            model, ranks, radial, azimuthal, axial = spec.split(":")
            t0 = time.time()
            r = run_case(binary, a.out, model, int(ranks), int(radial), int(azimuthal),
                         int(axial), a.timeout)
            key = lambda x: (x["model"], str(x["ranks"]), str(x["radial"]),
                             str(x["azimuthal"]), str(x["axial"]))
            rows = [x for x in rows if key(x) != key(r)] + [r]
            print(f"{spec}: {r.get('status')} in {time.time() - t0:.0f} s, {r.get('dofs')} DoFs, "
                  f"outer max {r.get('outer_max')} mean {r.get('outer_mean')}, "
                  f"{r.get('s_per_newton')} s per Newton, {r.get('peak_rss_mb')} MB", flush=True)
            rows.sort(key=lambda x: (x["model"], int(x["ranks"]), int(x.get("dofs") or 0)))
            with open(table, "w", newline="") as f:
                w = csv.DictWriter(f, fieldnames=FIELDS)
                w.writeheader()
                w.writerows({k: x.get(k, "") for k in FIELDS} for x in rows)
        shutil.rmtree(tmp, ignore_errors=True)
    report(a.out, rows)
    print(f"{table}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
