#!/usr/bin/env python3
"""Outer (FGMRES) iterations per Newton step against the viscosity contrast
and the mesh, for every rheology (issue 17's linear-solver measurement).

Each case is a shipped scene with only --set changes: the final eps_hat
(which sets the viscosity contrast of the creeping zones: eta ~ 1/eps there),
the number of global refinements of the scene's coarse mesh, no adaptive
cycles (so the mesh is exactly the one named), the iterative solver (FGMRES
with the block-triangular preconditioner), one rank.

Scenes and models:
  split_bottom.prm            mu_I, mu_e, mu_f  (axisymmetric with swirl)
  split_bottom_nonlocal.prm   nonlocal          (velocity / pressure / fluidity)
  couette.prm                 mu_I, planar annulus and axisymmetric strip

Outputs in OUT (default benchmarks/solver/results):
  linear_iterations.csv  one row per case. Columns: scene, formulation, model,
      eps_hat, global_refinements, status (ok | failed | timeout), wall_s,
      n_dofs, eta_min_Pa_s, eta_max_Pa_s, contrast (eta_max / eta_min at
      the quadrature points of the converged state), newton_steps,
      outer_max, outer_mean (FGMRES iterations of one Newton step, over all
      steps of the run), outer_max_last_stage (the same over the stage at
      the final eps_hat), message (granflow's last error line on failure)
  linear_iterations.md   the same as a table, with the largest outer count
                         per rheology
  linear_iterations.png  outer_max against contrast (left) and against
                         DoFs (right), one line per rheology and mesh / eps
Run: /usr/bin/python3 benchmarks/solver/linear_iterations.py [--quick] [--jobs 2]
"""
import argparse, concurrent.futures, csv, os, re, shutil, subprocess, sys, time

# Results are regenerated into the same folders on purpose.
os.environ.setdefault("GRANFLOW_OVERWRITE", "1")

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.dirname(HERE))
from granflow_outputs import read_csv  # noqa: E402

TARGET = 150  # issue 17: at most 150 outer iterations per Newton step
CONTRAST = re.compile(r"Viscosity at the quadrature points: (\S+) to (\S+) Pa s \(contrast (\S+)\)")


def cases(quick):
    eps = [1e-2, 1e-4] if quick else [1e-2, 1e-3, 1e-4]
    refs = [0, 1] if quick else [0, 1, 2]
    out = []
    for model in ["mu_I", "mu_e", "mu_f"]:
        for e in eps:
            for g in refs:
                out.append(("split_bottom.prm", "axisymmetric", model, e, g))
    for e in eps:
        for g in refs:
            out.append(("split_bottom_nonlocal.prm", "axisymmetric", "nonlocal", e, g))
    for form in ["planar", "axisymmetric"]:
        for e in eps:
            for g in refs:
                out.append(("couette.prm", form, "mu_I", e, g))
    return out


def run_case(binary, out, case, timeout):
    scene, form, model, eps, g = case
    name = f"{scene.split('.')[0]}_{form}_{model}_eps{eps:g}_g{g}"
    d = os.path.join(out, "runs", name)
    shutil.rmtree(d, ignore_errors=True)
    cmd = [binary, os.path.join(ROOT, "scenes", scene),
           "--set", f"Rheology/Model={model}",
           "--set", f"Regularisation/eps_hat={eps:g}",
           "--set", f"Solver/Global refinements={g}",
           "--set", "Solver/Adaptive cycles=0",
           "--set", "Solver/Linear solver/Type=iterative",
           "--set", f"Output/Directory={d}", "--set", "Output/VTU=false"]
    if scene.startswith("split_bottom"):
        cmd += ["--set", "Intruders/Release points="]
    else:
        cmd += ["--set", f"Geometry/Formulation={form}"]
    t0 = time.time()
    stdout, message = "", ""
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        status = "ok" if p.returncode == 0 else "failed"
        stdout = p.stdout
        err = [l for l in p.stderr.splitlines() if l.strip()]
        message = err[-1][:300] if (err and status != "ok") else ""
    except subprocess.TimeoutExpired as e:
        status, message = "timeout", f"no result within {timeout} s"
        stdout = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
    row = dict(scene=scene, formulation=form, model=model, eps_hat=eps, global_refinements=g,
               status=status, wall_s=round(time.time() - t0, 2), n_dofs="", eta_min_Pa_s="",
               eta_max_Pa_s="", contrast="", newton_steps="", outer_max="", outer_mean="",
               outer_max_last_stage="", message=message)
    m = re.search(r"Mesh: \d+ cells, (\d+) DoFs", stdout)
    if m:
        row["n_dofs"] = int(m.group(1))
    m = CONTRAST.search(stdout)
    if m:
        row["eta_min_Pa_s"], row["eta_max_Pa_s"] = float(m.group(1)), float(m.group(2))
        row["contrast"] = float(m.group(3))
    hist = os.path.join(d, "newton_history.csv")
    if os.path.exists(hist):
        h = read_csv(hist)
        # A Newton step's linear solve is logged on the row of the iterate it
        # started from (the last row of a stage has 0).
        outer = np.asarray(h["linear_iterations"], dtype=float)
        stage = np.asarray(h["stage"], dtype=float)
        step = outer > 0
        if step.any():
            row["newton_steps"] = int(step.sum())
            row["outer_max"] = int(outer[step].max())
            row["outer_mean"] = round(float(outer[step].mean()), 1)
            last = step & (stage == stage[step].max())
            row["outer_max_last_stage"] = int(outer[last].max())
    return row


def write_md(rows, path):
    cols = ["scene", "formulation", "model", "eps_hat", "global_refinements", "status", "wall_s",
            "n_dofs", "contrast", "newton_steps", "outer_max", "outer_mean", "message"]
    with open(path, "w") as f:
        ok = [r for r in rows if r["status"] == "ok"]
        f.write(f"{len(ok)}/{len(rows)} cases converged. Target: at most {TARGET} outer "
                "iterations per Newton step.\n\n")
        f.write("| rheology (scene, formulation) | cases | converged | largest outer per "
                "Newton step | contrast range |\n|---|---|---|---|---|\n")
        groups = {}
        for r in rows:
            groups.setdefault((r["model"], r["scene"], r["formulation"]), []).append(r)
        for (model, scene, form), rs in groups.items():
            o = [r["outer_max"] for r in rs if r["outer_max"] != ""]
            c = [r["contrast"] for r in rs if r["contrast"] != ""]
            f.write(f"| {model} ({scene}, {form}) | {len(rs)} | "
                    f"{sum(r['status'] == 'ok' for r in rs)} | {max(o) if o else '-'} | "
                    + (f"{min(c):.2g}-{max(c):.2g}" if c else "-") + " |\n")
        f.write("\n| " + " | ".join(cols) + " |\n|" + "---|" * len(cols) + "\n")
        for r in rows:
            vals = []
            for c in cols:
                v = r[c]
                vals.append(f"{v:.3g}" if isinstance(v, float) and c == "contrast" else str(v))
            f.write("| " + " | ".join(vals) + " |\n")


def plot(rows, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.8), constrained_layout=True)
    groups = {}
    for r in rows:
        if r["outer_max"] == "" or r["contrast"] == "":
            continue
        groups.setdefault(f"{r['model']} ({r['scene'].split('.')[0]}, {r['formulation'][:5]})",
                          []).append(r)
    for i, (label, rs) in enumerate(sorted(groups.items())):
        colour = f"C{i}"
        for g in sorted({r["global_refinements"] for r in rs}):
            s = sorted([r for r in rs if r["global_refinements"] == g], key=lambda r: r["contrast"])
            a.plot([r["contrast"] for r in s], [r["outer_max"] for r in s], "o-", color=colour,
                   alpha=0.4 + 0.3 * g, label=label if g == 0 else None)
        for e in sorted({r["eps_hat"] for r in rs}):
            s = sorted([r for r in rs if r["eps_hat"] == e and r["n_dofs"] != ""],
                       key=lambda r: r["n_dofs"])
            b.plot([r["n_dofs"] for r in s], [r["outer_max"] for r in s], "s-", color=colour,
                   alpha=0.4 + 0.2 * -np.log10(e) / 2, label=label if e == max(r["eps_hat"] for r in rs) else None)
    for ax in (a, b):
        ax.axhline(TARGET, color="k", ls=":", lw=1, label=f"target {TARGET}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylabel("outer FGMRES iterations per Newton step, max")
    a.set_xlabel("viscosity contrast eta_max / eta_min (lines: one mesh; darker: finer)")
    b.set_xlabel("DoFs (lines: one eps_hat; darker: smaller)")
    a.legend(fontsize=7)
    fig.suptitle("Block preconditioner: iterations against viscosity contrast and mesh, one rank")
    fig.savefig(path, dpi=110)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--out", default=os.path.join(HERE, "results"))
    ap.add_argument("--quick", action="store_true", help="2 eps_hat x 2 meshes")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=300.)
    args = ap.parse_args()
    binary = os.path.join(args.build, "granflow")
    if not os.access(binary, os.X_OK):
        sys.exit(f"no granflow binary at {binary}: build first (bash setup.sh run) or pass --build")
    os.makedirs(args.out, exist_ok=True)
    planned = cases(args.quick)
    rows = [None] * len(planned)
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        futures = {pool.submit(run_case, binary, args.out, c, args.timeout): i
                   for i, c in enumerate(planned)}
        for n, fut in enumerate(concurrent.futures.as_completed(futures), 1):
            i = futures[fut]
            rows[i] = fut.result()
            r = rows[i]
            print(f"[{n}/{len(planned)}] {r['model']} {r['scene']} {r['formulation']} eps {r['eps_hat']:g} "
                  f"g {r['global_refinements']}: {r['status']}, {r['wall_s']} s, DoFs {r['n_dofs']}, "
                  f"contrast {r['contrast']}, outer max {r['outer_max']}", flush=True)
    with open(os.path.join(args.out, "linear_iterations.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    write_md(rows, os.path.join(args.out, "linear_iterations.md"))
    plot(rows, os.path.join(args.out, "linear_iterations.png"))
    shutil.rmtree(os.path.join(args.out, "runs"), ignore_errors=True)
    print(f"wrote {args.out}/linear_iterations.csv, .md, .png")


if __name__ == "__main__":
    main()
