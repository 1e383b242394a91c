#!/usr/bin/python3
"""granflow against a FEniCSx peer on the planar mu(I) Couette annulus.

Runs granflow (scenes/couette.prm, planar) and couette_fenicsx.py on the same
meshes (granflow's planar mesh at `Global refinements = N`: 4 2^N x 8 2^N
cells, Q2/Q1) at eps_hat = 1e-2, 1e-3, 1e-4, plus a FEniCSx P2/P1 triangle
series and a continuation-stress case (one eps_hat step of a factor 1e4).
One process at a time, the two codes alternating run by run (which code goes
first alternates from case to case), each with a time-out, one thread each
(OMP/OPENBLAS/MKL/DEAL_II_NUM_THREADS = 1). The 1-minute load average is
recorded before every run.

Writes, in --out (default benchmarks/couette/results):
  peer_error_vs_runtime.csv   one row per run (columns: see CSV_COLS below and
                              the README section "Peer: FEniCSx")
  peer_error_vs_runtime.png   relative L2 error of u_theta against wall time
  peer_summary.md             the tables of the README section
  peer_run_info.json          binary hash, versions, load, configuration
  runs/peer_*/                every run's stdout/stderr/summary (git-ignored)

Usage:
  /usr/bin/python3 benchmarks/couette/peers/run_peer_benchmark.py \
      [--granflow PATH] [--quick] [--timeout 300] [--report-only]
"""

import argparse
import csv
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import os
# This script regenerates its results into the same folders on purpose:
# granflow refuses a folder holding a finished run unless told so.
os.environ.setdefault("GRANFLOW_OVERWRITE", "1")

HERE = os.path.dirname(os.path.abspath(__file__))
BENCH = os.path.dirname(HERE)
REPO = os.path.normpath(os.path.join(BENCH, "..", ".."))
sys.path.insert(0, BENCH)
import run_benchmark as rb  # noqa: E402  (granflow Runner, helpers)
from run_benchmark import plt  # noqa: E402

PEER = os.path.join(HERE, "couette_fenicsx.py")

# one thread per process for both codes (2 shared cores)
THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
              "DEAL_II_NUM_THREADS": "1"}

# Every granflow entry the comparison relies on, set explicitly (the scene's
# defaults may change).
GRANFLOW_FIXED = {
    "Geometry/Formulation": "planar",
    "Geometry/Inner radius": 0.05, "Geometry/Outer radius": 0.1,
    "Geometry/Radial cells": 4, "Geometry/Azimuthal cells": 8, "Geometry/Radial grading": 0,
    "Driving/Inner angular velocity": 0.5, "Pressure/Value": 100,
    "Material/Particle diameter": 2.2e-3, "Material/Particle density": 2000,
    "Material/Solids fraction": 0.64,
    "Rheology/Model": "mu_I", "Rheology/mu_I/mu_s": 0.16, "Rheology/mu_I/dmu": 0.24,
    "Rheology/mu_I/I0": 0.07,
    "Regularisation/eps_hat start": 1,
    "Solver/Adaptive cycles": 0, "Solver/Continuation/Velocity stages": 1,
    "Solver/Linear solver/Type": "direct",
    "Solver/Linear solver/Direct solver package": "Amesos_Mumps",
    "Solver/Newton/Jacobian": "exact", "Solver/Newton/Line search": "true",
    "Solver/Newton/Max iterations": 30, "Solver/Newton/Max backtracks": 12,
    "Solver/Newton/Tolerance": 1e-10,
}

CSV_COLS = ["code", "cell", "eps_hat", "factor", "resolution", "nr", "ntheta", "n_cells",
            "n_dofs", "status", "newton_total", "stage_iterations", "wall_s", "solver_wall_s",
            "l2_rel_u", "order_l2", "l2_rel_u_unregularised", "max_rel_u",
            "l2_rel_u_away_from_yield", "order_away", "load_1min", "run_index", "started",
            "series", "message"]


def config(quick):
    if quick:
        return {"eps": [1e-2, 1e-3, 1e-4], "refs": [1, 2], "tri": {1e-3: [1, 2], 1e-4: [1, 2]},
                "stress": [(1e-4, 2, 1e4)]}
    return {"eps": [1e-2, 1e-3, 1e-4], "refs": [1, 2, 3, 4],
            "tri": {1e-3: [1, 2, 3], 1e-4: [1, 2, 3]},
            "stress": [(1e-4, 2, 1e4), (1e-4, 3, 1e4)]}


def load1():
    return os.getloadavg()[0]


def run_granflow(runner, eps, ref, factor, timeout, idx):
    sets = dict(GRANFLOW_FIXED)
    sets.update({"Regularisation/eps_hat": eps, "Regularisation/eps_hat factor": factor,
                 "Solver/Global refinements": ref})
    load = load1()
    started = time.strftime("%H:%M:%S")
    res = runner.run(f"peer_granflow_eps{eps:g}_ref{ref}_f{factor:g}", sets, timeout=timeout)
    row = {"code": "granflow", "cell": "quadrilateral", "eps_hat": eps, "factor": factor,
           "resolution": ref, "nr": 4 * 2 ** ref, "ntheta": 8 * 2 ** ref,
           "status": res["status"], "message": res["message"],
           "wall_s": f"{res['elapsed_s']:.3f}", "load_1min": f"{load:.2f}", "run_index": idx,
           "started": started, "newton_total": res.get("hist_iterations", ""),
           "stage_iterations": res.get("hist_stage_iterations", "")}
    s = res.get("summary")
    if s:
        row.update(n_cells=s["n_cells"], n_dofs=s["n_dofs"], newton_total=s["newton_total"],
                   solver_wall_s=s["wall_time_s"], l2_rel_u=s["l2_rel_u"],
                   l2_rel_u_unregularised=s["l2_rel_u_unregularised"], max_rel_u=s["max_rel_u"])
    # granflow's continuation step control retries a failed stage from the last
    # converged eps_hat with a smaller factor: a stage name that comes back
    names = [x.rsplit(":", 1)[0] for x in row["stage_iterations"].split(";") if x]
    retries = len(names) - len(set(names))
    if retries:
        row["message"] = (row["message"] + " | " if row["message"] else "") + \
            f"continuation step control: {retries} failed stage(s) retried with a smaller factor"
    return row


def run_fenicsx(out, eps, ref, factor, cell, timeout, idx):
    tag = f"peer_fenicsx_{cell[:4]}_eps{eps:g}_ref{ref}_f{factor:g}"
    d = os.path.join(out, "runs", tag)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    summ = os.path.join(d, "summary.csv")
    cmd = [sys.executable, PEER, "--refinements", str(ref), "--eps-hat", repr(eps),
           "--factor", repr(factor), "--cell", cell, "--csv", summ]
    print(f"[{idx:3d}] {tag:48s}", flush=True)
    load = load1()
    started = time.strftime("%H:%M:%S")
    t0 = time.monotonic()
    status, out_s, err_s = "ok", "", ""
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=HERE)
        out_s, err_s = p.stdout, p.stderr
        if p.returncode == 1:
            status = "failed"
        elif p.returncode != 0:
            status = f"crashed (rc {p.returncode})"
    except subprocess.TimeoutExpired as e:
        status = "timeout"
        out_s = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        err_s = e.stderr.decode() if isinstance(e.stderr, bytes) else (e.stderr or "")
    elapsed = time.monotonic() - t0
    for name, txt in (("stdout.txt", out_s), ("stderr.txt", err_s)):
        with open(os.path.join(d, name), "w") as f:
            f.write(txt)
    with open(os.path.join(d, "command.txt"), "w") as f:
        f.write(" ".join(cmd) + "\n")
    row = {"code": "fenicsx", "cell": cell, "eps_hat": eps, "factor": factor, "resolution": ref,
           "status": status, "wall_s": f"{elapsed:.3f}", "load_1min": f"{load:.2f}",
           "run_index": idx, "started": started, "message": ""}
    if os.path.exists(summ):
        with open(summ) as f:
            s = next(csv.DictReader(f))
        row.update({k: s[k] for k in ("nr", "ntheta", "n_cells", "n_dofs", "newton_total",
                                      "stage_iterations", "l2_rel_u", "l2_rel_u_unregularised",
                                      "max_rel_u", "l2_rel_u_away_from_yield", "message")})
        row["solver_wall_s"] = s["wall_s"]
        if status == "ok" and s["status"] != "ok":
            row["status"] = s["status"]
    if status == "timeout":
        row["message"] = f"killed by run_peer_benchmark.py after {timeout} s"
    elif status.startswith("crashed"):
        row["message"] = err_s.strip().splitlines()[-1] if err_s.strip() else "no message"
    elif row["status"] == "ok" and not os.path.exists(summ):
        row["status"], row["message"] = "failed", "exit 0 but no summary.csv"
    if row["status"] == "ok":
        print(f"      ok   {elapsed:7.1f} s  newton {row['newton_total']}  l2_rel_u "
              f"{float(row['l2_rel_u']):.3e}", flush=True)
    else:
        print(f"      {row['status'].upper()} {elapsed:7.1f} s: {row['message']}", flush=True)
    return row


def add_orders(rows):
    key = lambda r: (r["code"], r["cell"], float(r["eps_hat"]), float(r["factor"]))  # noqa: E731
    for r in rows:
        r["order_l2"] = r["order_away"] = ""
        if r["status"] != "ok":
            continue
        prev = [q for q in rows if key(q) == key(r) and q["status"] == "ok"
                and int(q["resolution"]) == int(r["resolution"]) - 1]
        if not prev:
            continue
        for col, oc in (("l2_rel_u", "order_l2"), ("l2_rel_u_away_from_yield", "order_away")):
            a, b = prev[0].get(col, ""), r.get(col, "")
            if a not in ("", None) and b not in ("", None) and float(a) > 0 and float(b) > 0:
                r[oc] = f"{math.log2(float(a) / float(b)):.2f}"


# ----------------------------------------------------------------------------
# report
# ----------------------------------------------------------------------------

def fnum(x, fmt="{:.3g}"):
    return rb.fnum(x, fmt) if x not in ("", None) else ""


def plot(rows, path):
    from matplotlib.lines import Line2D
    colours = {1e-2: "tab:blue", 1e-3: "tab:orange", 1e-4: "tab:green"}
    style = {("granflow", "quadrilateral"): ("-", "o", "granflow Q2/Q1"),
             ("fenicsx", "quadrilateral"): ("--", "s", "FEniCSx Q2/Q1"),
             ("fenicsx", "triangle"): (":", "^", "FEniCSx P2/P1 tri")}
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.6), sharey=True)
    main = [r for r in rows if float(r["factor"]) == 10.0]
    stress = [r for r in rows if float(r["factor"]) != 10.0]
    groups = {}
    for r in main:
        groups.setdefault((r["code"], r["cell"], float(r["eps_hat"])), []).append(r)
    ok_err = [float(r["l2_rel_u"]) for r in rows if r["status"] == "ok"]
    y_fail = max(ok_err) * 2.5 if ok_err else 1.0
    handles = []
    for ax, tcol, title in ((axes[0], "wall_s", "whole process (wall clock)"),
                            (axes[1], "solver_wall_s",
                             "solver only (granflow wall_time_s; FEniCSx mesh+forms+Newton)")):
        for (code, cell, eps), rs in sorted(groups.items()):
            ls, mk, name = style[(code, cell)]
            ok = sorted((r for r in rs if r["status"] == "ok"), key=lambda r: int(r["resolution"]))
            bad = [r for r in rs if r["status"] != "ok"]
            lab = f"{name}, eps_hat={eps:g}" + (f" ({len(bad)} failed)" if bad else "")
            kw = dict(color=colours[eps], ls=ls, marker=mk, ms=6,
                      mfc="none" if code == "fenicsx" else None)
            if ok:
                t = [float(r[tcol]) for r in ok]
                e = [float(r["l2_rel_u"]) for r in ok]
                h, = ax.loglog(t, e, label=lab, **kw)
                if ax is axes[0]:
                    handles.append(h)
                if code == "granflow":
                    for r, ti, ei in zip(ok, t, e):
                        ax.annotate(f"N={r['resolution']}", (ti, ei), fontsize=6, xytext=(3, -9),
                                    textcoords="offset points")
            for r in bad:
                t = r.get(tcol) or r["wall_s"]
                ax.plot([float(t)], [y_fail], marker="x", color=colours[eps], ms=9, mew=2, ls="")
        for r in stress:
            t = float(r.get(tcol) or r["wall_s"])
            if r["status"] == "ok":
                y = float(r["l2_rel_u"])
                ax.plot([t], [y], marker="*", color="k", ms=12, ls="")
            else:
                y = y_fail
                ax.plot([t], [y], marker="X", color="grey", ms=11, ls="")
            ax.annotate(f"N={r['resolution']}", (t, y), fontsize=6, xytext=(5, 3),
                        textcoords="offset points")
        ax.axhline(y_fail, color="0.85", lw=0.8, zorder=0)
        ax.set_xlabel(f"wall time [s], {title}")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("relative L2 error of u_theta (vs regularised reference)")
    handles += [Line2D([], [], marker="*", color="k", ms=12, ls="",
                       label="granflow, one eps_hat step 1 -> 1e-4 (retried by its step control)"),
                Line2D([], [], marker="X", color="grey", ms=11, ls="",
                       label="FEniCSx, one eps_hat step 1 -> 1e-4: FAILED (top line, at elapsed time)"),
                Line2D([], [], marker="x", color="k", ms=9, mew=2, ls="",
                       label="failed run of a series (top line)")]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.suptitle("planar mu(I) Couette annulus: granflow vs FEniCSx (dolfinx 0.5.2), one thread "
                 "each, continuation factor 10; N = refinement (4*2^N x 8*2^N cells)", fontsize=9)
    fig.tight_layout(rect=(0, 0.13, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def report(out, info, rows):
    plot(rows, os.path.join(out, "peer_error_vs_runtime.png"))
    md = [f"# Peer benchmark: granflow vs FEniCSx, planar Couette ({info['mode']} mode)\n",
          f"granflow sha256 `{info['granflow_sha256'][:16]}`; {info['versions']}; "
          f"{info['host_cpus']} CPUs ({info.get('cpu', '')}), shared. Load average (1 min) at "
          f"start {info['load_average_start'][0]:.2f}, at end {info['load_average_end'][0]:.2f}; "
          f"per run: see load_1min. {len(rows)} runs, {info['total_time_s'] / 60:.1f} min. "
          f"FEniCSx JIT warm-up (cold cache, all forms): {info['fenicsx_cold_jit_s']:.1f} s, "
          f"not included in the runs below.\n"]
    hdr = ["code", "element", "eps_hat", "N", "dofs", "status", "Newton", "L2 rel. error",
           "order", "away from R_y", "order", "process wall [s]", "solver wall [s]", "load"]
    tab = []
    for r in rows:
        if float(r["factor"]) != 10.0:
            continue
        tab.append([r["code"], "Q2/Q1" if r["cell"] == "quadrilateral" else "P2/P1 tri",
                    f"{float(r['eps_hat']):g}", r["resolution"], r.get("n_dofs", ""),
                    r["status"] if r["status"] == "ok" else f"**{r['status']}**: {r['message']}",
                    r.get("newton_total", ""), fnum(r.get("l2_rel_u")), r.get("order_l2", ""),
                    fnum(r.get("l2_rel_u_away_from_yield")), r.get("order_away", ""),
                    fnum(r["wall_s"], "{:.2f}"), fnum(r.get("solver_wall_s"), "{:.2f}"),
                    r["load_1min"]])
    md.append("## All runs (continuation factor 10)\n")
    md.append(rb.md_table(hdr, tab))

    # same-mesh comparison (Q2/Q1 both)
    md.append("\n## Same mesh, same elements: time ratio FEniCSx / granflow\n")
    md.append("Both Q2/Q1 on the same mesh, so equal error means equal mesh; "
              "ratio < 1: FEniCSx faster.\n")
    cmp_rows = []
    for r in rows:
        if r["code"] != "granflow" or float(r["factor"]) != 10.0:
            continue
        f = [q for q in rows if q["code"] == "fenicsx" and q["cell"] == "quadrilateral"
             and q["eps_hat"] == r["eps_hat"] and q["resolution"] == r["resolution"]
             and float(q["factor"]) == 10.0]
        if not f:
            continue
        f = f[0]
        both = r["status"] == "ok" and f["status"] == "ok"
        cmp_rows.append([
            f"{float(r['eps_hat']):g}", r["resolution"], r.get("n_dofs", ""),
            fnum(r.get("l2_rel_u")), fnum(f.get("l2_rel_u")),
            fnum(abs(float(f["l2_rel_u"]) / float(r["l2_rel_u"]) - 1)) if both else "",
            f"{r.get('newton_total', '')} / {f.get('newton_total', '')}",
            f"{fnum(r['wall_s'], '{:.2f}')} / {fnum(f['wall_s'], '{:.2f}')}",
            fnum(float(f["wall_s"]) / float(r["wall_s"]), "{:.2f}") if both else "",
            f"{fnum(r.get('solver_wall_s'), '{:.2f}')} / {fnum(f.get('solver_wall_s'), '{:.2f}')}",
            fnum(float(f["solver_wall_s"]) / float(r["solver_wall_s"]), "{:.2f}") if both else "",
            f"{r['load_1min']} / {f['load_1min']}"])
    md.append(rb.md_table(["eps_hat", "N", "dofs", "L2 granflow", "L2 FEniCSx",
                           "rel. diff of L2", "Newton g / F", "process wall g / F [s]",
                           "ratio F/g", "solver wall g / F [s]", "ratio F/g", "load g / F"],
                          cmp_rows))
    # equal error: FEniCSx time interpolated (log-log) at each granflow error
    md.append("\n## Time at equal error: FEniCSx series interpolated at granflow's errors\n")
    md.append("Log-log interpolation of the FEniCSx (error, process wall) points between "
              "its two neighbouring meshes; only inside the FEniCSx error range. "
              "ratio > 1: granflow faster.\n")
    eq = []
    for r in rows:
        if r["code"] != "granflow" or r["status"] != "ok" or float(r["factor"]) != 10.0:
            continue
        e = float(r["l2_rel_u"])
        for cell in ("quadrilateral", "triangle"):
            pts = sorted((float(q["l2_rel_u"]), float(q["wall_s"]), float(q["solver_wall_s"]))
                         for q in rows if q["code"] == "fenicsx" and q["cell"] == cell
                         and q["status"] == "ok" and q["eps_hat"] == r["eps_hat"]
                         and float(q["factor"]) == 10.0)
            for (e0, t0, s0), (e1, t1, s1) in zip(pts, pts[1:]):
                if e0 <= e <= e1 and e1 > e0:
                    f = math.log(e / e0) / math.log(e1 / e0)
                    tp = math.exp(math.log(t0) + f * math.log(t1 / t0))
                    ts = math.exp(math.log(s0) + f * math.log(s1 / s0))
                    eq.append([f"{float(r['eps_hat']):g}", r["resolution"], fnum(e),
                               "Q2/Q1" if cell == "quadrilateral" else "P2/P1 tri",
                               fnum(r["wall_s"], "{:.2f}"), f"{tp:.2f}",
                               f"{tp / float(r['wall_s']):.2f}",
                               fnum(r["solver_wall_s"], "{:.2f}"), f"{ts:.2f}",
                               f"{ts / float(r['solver_wall_s']):.2f}"])
                    break
    md.append(rb.md_table(["eps_hat", "granflow N", "error", "FEniCSx series",
                           "granflow process [s]", "FEniCSx process [s]", "ratio F/g",
                           "granflow solver [s]", "FEniCSx solver [s]", "ratio F/g"], eq))
    # stress
    st = [r for r in rows if float(r["factor"]) != 10.0]
    if st:
        md.append("\n## Continuation stress: one eps_hat step from 1 to 1e-4 (factor 1e4)\n")
        md.append(rb.md_table(
            ["code", "eps_hat", "N", "status", "Newton (done)", "stages", "L2 rel. error",
             "process wall [s]", "message"],
            [[r["code"], f"{float(r['eps_hat']):g}", r["resolution"], r["status"],
              r.get("newton_total", ""), r.get("stage_iterations", ""), fnum(r.get("l2_rel_u")),
              fnum(r["wall_s"], "{:.2f}"), r["message"]] for r in st]))
    with open(os.path.join(out, "peer_summary.md"), "w") as f:
        f.write("\n".join(md))
    print("\n" + "\n".join(md))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--granflow", default=os.environ.get("GRANFLOW",
                                                         os.path.join(REPO, "build", "granflow")))
    ap.add_argument("--scene", default=os.path.join(REPO, "scenes", "couette.prm"))
    ap.add_argument("--out", default=os.path.join(BENCH, "results"))
    ap.add_argument("--timeout", type=float, default=300.0, help="per run [s]")
    ap.add_argument("--quick", action="store_true", help="refinements 1-2 only (~1 min)")
    ap.add_argument("--report-only", action="store_true",
                    help="rebuild the figure and peer_summary.md from the CSV in --out")
    args = ap.parse_args()
    out = os.path.abspath(args.out)
    csv_path = os.path.join(out, "peer_error_vs_runtime.csv")
    if args.report_only:
        with open(os.path.join(out, "peer_run_info.json")) as f:
            info = json.load(f)
        with open(csv_path) as f:
            rows = list(csv.DictReader(f))
        report(out, info, rows)
        return

    cfg = config(args.quick)
    os.makedirs(os.path.join(out, "runs"), exist_ok=True)
    os.environ.update(THREAD_ENV)
    src = os.path.abspath(args.granflow)
    if not os.access(src, os.X_OK):
        sys.exit(f"granflow executable not found: {src}")
    tmp = tempfile.mkdtemp(prefix="couette_peer_")
    binary = os.path.join(tmp, "granflow")
    shutil.copy2(src, binary)
    # fresh FFCx cache: the warm-up below measures the cold JIT cost once
    os.environ["XDG_CACHE_HOME"] = os.path.join(tmp, "cache")
    t_start = time.time()
    gv = subprocess.run([binary, "--version"], capture_output=True, text=True).stdout.strip()
    fv = subprocess.run([sys.executable, "-c", "import dolfinx, petsc4py.PETSc as P; "
                         "print('dolfinx', dolfinx.__version__, 'PETSc', "
                         "'.'.join(map(str, P.Sys.getVersion())))"],
                        capture_output=True, text=True).stdout.strip()
    info = {"mode": "quick" if args.quick else "full", "granflow": src,
            "granflow_sha256": rb.sha256(binary), "versions": f"{gv.replace(chr(10), ', ')}; {fv}",
            "granflow_mtime": time.strftime("%Y-%m-%d %H:%M:%S",
                                            time.localtime(os.path.getmtime(src))),
            "scene": args.scene, "started": time.strftime("%Y-%m-%d %H:%M:%S"),
            "host_cpus": os.cpu_count(), "platform": platform.platform(),
            "load_average_start": os.getloadavg(), "threads": THREAD_ENV,
            "timeout_s": args.timeout, "config": {k: str(v) for k, v in cfg.items()}}
    try:
        with open("/proc/cpuinfo") as f:
            info["cpu"] = next((l.split(":", 1)[1].strip() for l in f
                                if l.startswith("model name")), "")
    except OSError:
        pass
    print(f"granflow {src} (sha256 {info['granflow_sha256'][:12]}) copied to {binary}; "
          f"{info['versions']}; output {out}", flush=True)

    # FEniCSx JIT warm-up with a cold cache (quadrilateral and triangle forms)
    t0 = time.monotonic()
    for cell in ("quadrilateral", "triangle"):
        subprocess.run([sys.executable, PEER, "--refinements", "0", "--eps-hat", "1e-2",
                        "--cell", cell, "--quiet"], capture_output=True, text=True, cwd=HERE)
    info["fenicsx_cold_jit_s"] = time.monotonic() - t0
    print(f"FEniCSx warm-up (cold JIT cache, both cell types): {info['fenicsx_cold_jit_s']:.1f} s",
          flush=True)

    runner = rb.Runner(binary, os.path.abspath(args.scene), out, args.timeout)
    rows, idx, case = [], 0, 0
    try:
        cases = [(eps, ref, 10.0) for eps in cfg["eps"] for ref in cfg["refs"]]
        cases += [(eps, ref, f) for eps, ref, f in cfg["stress"]]
        for eps, ref, factor in cases:
            jobs = [("granflow", "quadrilateral"), ("fenicsx", "quadrilateral")]
            if factor == 10.0 and ref in cfg["tri"].get(eps, []):
                jobs.append(("fenicsx", "triangle"))
            if case % 2 == 1:
                jobs = jobs[1:] + jobs[:1]     # alternate which code goes first
            case += 1
            for code, cell in jobs:
                idx += 1
                if code == "granflow":
                    runner.n = idx - 1             # Runner prints [idx]
                    row = run_granflow(runner, eps, ref, factor, args.timeout, idx)
                else:
                    row = run_fenicsx(out, eps, ref, factor, cell, args.timeout, idx)
                row["series"] = "main" if factor == 10.0 else "stress"
                rows.append(row)
                add_orders(rows)
                rb.write_csv(csv_path, rows, CSV_COLS)   # after every run
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    info["finished"] = time.strftime("%Y-%m-%d %H:%M:%S")
    info["total_time_s"] = time.time() - t_start
    info["load_average_end"] = os.getloadavg()
    with open(os.path.join(out, "peer_run_info.json"), "w") as f:
        json.dump(info, f, indent=1)
    report(out, info, rows)
    print(f"\nwritten to {out}")


if __name__ == "__main__":
    main()
