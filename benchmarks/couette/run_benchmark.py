#!/usr/bin/python3
"""Couette-cell verification benchmark for granflow (docs/physics.md 4.1).

Runs granflow on scenes/couette.prm and collects

  1. a refinement study (axisymmetric and planar, mu(I), eps_hat 1e-2/1e-3/1e-4,
     exact and zeroed Jacobian): errors against the semi-analytic reference,
     observed orders, Newton/linear iterations, wall time
     -> error_vs_runtime.csv, error_vs_runtime.png, convergence.png
  2. profiles across the gap on the finest eps_hat = 1e-4 mesh -> profiles.png
  3. the zeroed/exact Newton-iteration ratio and the time to l2_rel_u <= 1e-4
     -> newton_ratio.csv, summary.md
  4. stiff and extreme cases -> extreme_cases.csv, extreme_cases.md
  5. an independent (numpy) re-computation of the mu(I) reference
     -> reference_check.csv

Usage (Debian python3 with numpy + matplotlib):
    /usr/bin/python3 benchmarks/couette/run_benchmark.py [--quick]
        [--granflow PATH] [--out DIR]

Runs are strictly sequential (one granflow at a time, one MPI rank). The
executable is copied to a temporary directory first, so that a rebuild of
build/granflow during the benchmark cannot mix two versions; its SHA-256 is
recorded in run_info.json. Failures (Newton not converged, stalls, reference
errors, time-outs, crashes) are recorded with granflow's own message, never
dropped.
"""

import argparse
import csv
import hashlib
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

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))

# Scene constants (scenes/couette.prm, Table 6.2) and the independent numpy
# reference live in numpy_reference.py (shared with peers/); the constants are
# cross-checked against each run's parameters.prm.
sys.path.insert(0, HERE)
from numpy_reference import RI, RO, P0, OMEGA0, D, RHO, PyReference, omega_max  # noqa: E402

SUMMARY_COLS = [
    "formulation", "rheology", "jacobian", "eps_hat", "refinements", "n_cells",
    "n_dofs", "h_min", "ranks", "stages", "newton_total", "newton_max_per_stage",
    "linear_total", "wall_time_s", "l2_rel_u", "max_rel_u",
    "l2_rel_u_unregularised", "max_rel_u_unregularised", "l2_rel_gdot",
    "l2_rel_eta", "ill_posed_fraction",
]
ERR_COLS = ["l2_rel_u", "max_rel_u", "l2_rel_u_unregularised", "max_rel_u_unregularised"]


# ----------------------------------------------------------------------------
# running granflow
# ----------------------------------------------------------------------------

UNIFORM = {"Geometry/Radial cells": 4, "Geometry/Azimuthal cells": 8,
           "Solver/Adaptive cycles": 0, "Regularisation/eps_hat start": 1,
           "Regularisation/eps_hat factor": 3.16227766}


class Runner:
    def __init__(self, binary, scene, out, timeout):
        self.binary, self.scene, self.out, self.timeout = binary, scene, out, timeout
        self.rundir = os.path.join(out, "runs")
        os.makedirs(self.rundir, exist_ok=True)
        self.n = 0

    def run(self, tag, sets, timeout=None):
        """Run granflow once; return a dict with status, message, summary and
        Newton-history statistics.  Never raises on a granflow failure."""
        d = os.path.join(self.rundir, tag)
        if os.path.isdir(d):
            shutil.rmtree(d)
        os.makedirs(d)
        # The studies' uniform meshes (4 radial cells x 2^N, 8 around) and
        # continuation (sqrt(10) per stage) unless a run asks for the
        # scene's adaptive defaults (mesh = "adaptive").
        allsets = {} if sets.get("mesh") == "adaptive" else dict(UNIFORM)
        allsets.update({k: v for k, v in sets.items() if k != "mesh"})
        allsets.update({"Output/Directory": d, "Output/VTU": "false", "Output/Verbose": "false"})
        cmd = [self.binary, self.scene]
        for k, v in allsets.items():
            cmd += ["--set", f"{k}={v}"]
        timeout = timeout or self.timeout
        self.n += 1
        short = " ".join(f"{k.split('/')[-1]}={v}" for k, v in sets.items())
        print(f"[{self.n:3d}] {tag:48s} {short}", flush=True)
        t0 = time.monotonic()
        status, rc, out, err = "ok", 0, "", ""
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=REPO)
            rc, out, err = p.returncode, p.stdout, p.stderr
            if rc == 1:
                status = "failed"
            elif rc != 0:
                status = f"crashed (rc {rc})"
        except subprocess.TimeoutExpired as e:
            status, rc = "timeout", -9
            out = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
            err = e.stderr.decode() if isinstance(e.stderr, bytes) else (e.stderr or "")
        elapsed = time.monotonic() - t0
        with open(os.path.join(d, "stdout.txt"), "w") as f:
            f.write(out)
        with open(os.path.join(d, "stderr.txt"), "w") as f:
            f.write(err)
        with open(os.path.join(d, "command.txt"), "w") as f:
            f.write(" ".join(repr(c) if " " in c else c for c in cmd) + "\n")

        res = {"tag": tag, "status": status, "rc": rc, "elapsed_s": elapsed, "dir": d,
               "sets": dict(sets)}
        msgs = [l.strip() for l in err.splitlines() if "granflow: error" in l]
        if status == "timeout":
            msgs.append(f"killed by run_benchmark.py after {timeout} s")
        elif status.startswith("crashed"):
            msgs.append(err.strip().splitlines()[-1] if err.strip() else "no message")
        res["message"] = " | ".join(msgs)
        res.update(parse_stdout(out))
        summ = os.path.join(d, "summary.csv")
        if os.path.exists(summ):
            with open(summ) as f:
                rows = list(csv.DictReader(f))
            if rows:
                res["summary"] = rows[0]
        if status == "ok" and "summary" not in res:
            res["status"] = "failed"
            res["message"] = "exit 0 but no summary.csv"
        res.update(parse_history(os.path.join(d, "newton_history.csv")))
        prof = os.path.join(d, "profile.csv")
        if os.path.exists(prof):
            res["profile_file"] = prof
        s = res.get("summary", {})
        if res["status"] == "ok":
            print(f"      ok   {elapsed:7.1f} s  newton {s.get('newton_total')}"
                  f" (max/stage {s.get('newton_max_per_stage')})  l2_rel_u {float(s['l2_rel_u']):.3e}"
                  f"  unreg {float(s['l2_rel_u_unregularised']):.3e}", flush=True)
        else:
            print(f"      {res['status'].upper()} {elapsed:7.1f} s  after {res.get('hist_iterations')}"
                  f" Newton its: {res['message']}", flush=True)
        return res


def parse_stdout(out):
    r = {}
    for line in out.splitlines():
        if line.startswith("Reference: torque/length"):
            try:
                a = line.split("T = ")[1]
                r["T_reg"] = float(a.split(" N")[0])
                r["T_unreg"] = float(a.split("), ")[1].split(" N")[0])
                r["yield_radius"] = float(line.split("yield radius ")[1].split(" m")[0])
            except (IndexError, ValueError):
                pass
    return r


def parse_history(path):
    """Newton iterations actually done (also for failed runs)."""
    if not os.path.exists(path):
        return {}
    with open(path) as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    stages = {}
    for row in rows:
        stages.setdefault(int(row["stage"]), []).append(row)
    total = sum(max(int(x["iteration"]) for x in v) for v in stages.values())
    last_stage = stages[max(stages)]
    return {"hist_iterations": total,
            "hist_last_stage": last_stage[-1]["stage_name"],
            "hist_last_residual": float(last_stage[-1]["residual"]),
            "hist_stage_iterations": ";".join(
                f"{v[0]['stage_name']}:{max(int(x['iteration']) for x in v)}"
                for _, v in sorted(stages.items()))}


def read_profile(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


# helpers
# ----------------------------------------------------------------------------

def fnum(x, fmt="{:.3g}"):
    try:
        v = float(x)
    except (TypeError, ValueError):
        return str(x) if x is not None else ""
    if math.isnan(v):
        return "-"
    return fmt.format(v)


def md_table(header, rows):
    s = "| " + " | ".join(header) + " |\n|" + "|".join("---" for _ in header) + "|\n"
    for r in rows:
        s += "| " + " | ".join(str(c) for c in r) + " |\n"
    return s


def write_csv(path, rows, cols):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow(r)


def sha256(path):
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def l2_rel_profile(r, a, b):
    """r-weighted trapezoidal L2 norm of a - b relative to b along the profile."""
    w = r
    num = np.trapz(w * (a - b) ** 2, r)
    den = np.trapz(w * b ** 2, r)
    return math.sqrt(num / den)


# ----------------------------------------------------------------------------
# 1. refinement study
# ----------------------------------------------------------------------------

def study_row(study, res, form, jac, eps, level, max_iterations):
    """One row of error_vs_runtime.csv from a run's result. `level` is the
    mesh's position on its line: the global refinements of a uniform mesh,
    the Kelly cycles of an adaptive one (the summary's own `refinements`
    column, the global refinements, is replaced by it)."""
    row = {"study": study, "tag": res["tag"], "status": res["status"],
           "message": res["message"], "formulation": form, "rheology": "mu_I",
           "jacobian": jac, "eps_hat": eps, "refinements": level,
           "max_iterations": max_iterations,
           "elapsed_s": f"{res['elapsed_s']:.3f}",
           "newton_done": res.get("hist_iterations", ""),
           "failed_stage": "" if res["status"] == "ok" else res.get("hist_last_stage", ""),
           "last_residual": res.get("hist_last_residual", ""),
           "stage_iterations": res.get("hist_stage_iterations", ""),
           "T_reg": res.get("T_reg", ""), "T_unreg": res.get("T_unreg", ""),
           "_profile": res.get("profile_file")}
    if res["status"] == "ok":
        row.update(res["summary"])
        row["eps_hat"] = eps
        row["refinements"] = level
    return row


def refinement_study(runner, cfg):
    rows = []
    for form, refs_exact, refs_zeroed in (
            ("axisymmetric", cfg["axi_exact"], cfg["axi_zeroed"]),
            ("planar", cfg["pla_exact"], cfg["pla_zeroed"])):
        for jac, refs in (("exact", refs_exact), ("zeroed", refs_zeroed)):
            for eps in cfg["eps"]:
                for n in refs:
                    if isinstance(n, tuple):  # (refinement, only for these eps)
                        n, only = n
                        if eps not in only:
                            continue
                    sets = {"Geometry/Formulation": form, "Rheology/Model": "mu_I",
                            "Regularisation/eps_hat": eps, "Solver/Global refinements": n,
                            "Solver/Newton/Jacobian": jac}
                    if jac == "zeroed":
                        sets["Solver/Newton/Max iterations"] = cfg["zeroed_max_its"]
                    res = runner.run(f"study_{form}_{jac}_eps{eps}_ref{n}", sets,
                                     timeout=cfg["study_timeout"])
                    rows.append(study_row("refinement", res, form, jac, eps, n,
                                          sets.get("Solver/Newton/Max iterations", 30)))
    # The scene's declared defaults (64 radial cells, one high; factor 10 per
    # stage) with 0..N Kelly cycles: the adaptive lines of the plot.
    for eps in cfg["eps"]:
        for k in cfg["adaptive_cycles"]:
            sets = {"mesh": "adaptive", "Geometry/Formulation": "axisymmetric",
                    "Rheology/Model": "mu_I", "Regularisation/eps_hat": eps,
                    "Solver/Adaptive cycles": k}
            res = runner.run(f"study_axisymmetric_adaptive_eps{eps}_cycles{k}", sets,
                             timeout=cfg["study_timeout"])
            rows.append(study_row("adaptive", res, "axisymmetric", "exact", eps, k, 30))
    # observed orders between successive refinements (h halves per refinement)
    for r in rows:
        for c in ERR_COLS:
            r["order_" + c] = ""
    key = lambda r: (r["study"], r["formulation"], r["jacobian"], r["eps_hat"])
    for r in rows:
        if r["status"] != "ok":
            continue
        prev = [q for q in rows if key(q) == key(r) and q["status"] == "ok"
                and int(q["refinements"]) == int(r["refinements"]) - 1]
        if prev:
            for c in ERR_COLS:
                a, b = float(prev[0][c]), float(r[c])
                if a > 0 and b > 0:
                    r["order_" + c] = f"{math.log2(a / b):.3f}"
    return rows


STUDY_COLS = (["study", "tag", "status", "message"] + SUMMARY_COLS +
              ["order_" + c for c in ERR_COLS] +
              ["max_iterations", "newton_done", "failed_stage", "last_residual",
               "stage_iterations", "elapsed_s", "T_reg", "T_unreg"])


def plot_error_vs_runtime(rows, path, path_conv):
    colours = {1e-2: "tab:blue", 1e-3: "tab:orange", 1e-4: "tab:green"}
    markers = {"axisymmetric": "o", "planar": "s"}
    styles = {"exact": "-", "zeroed": "--", "adaptive": "-."}
    groups = {}
    for r in rows:
        jac = r["jacobian"] if r.get("study", "refinement") == "refinement" else "adaptive"
        groups.setdefault((r["formulation"], float(r["eps_hat"]), jac), []).append(r)
    fig, ax = plt.subplots(figsize=(11, 6.2))
    fig2, ax2 = plt.subplots(figsize=(11, 6.2))
    failed_notes = []
    for (form, eps, jac), rs in sorted(groups.items()):
        ok = sorted((r for r in rs if r["status"] == "ok"), key=lambda r: int(r["refinements"]))
        bad = [r for r in rs if r["status"] != "ok"]
        lab = f"{form[:4]}. eps_hat={eps:g} {jac}"
        if bad:
            lab += f" ({len(bad)} failed)"
            failed_notes.append(f"{form} {jac} eps_hat={eps:g}: refinements "
                                f"{','.join(str(b['refinements']) for b in bad)} {bad[0]['status']}")
        kw = dict(color=colours.get(eps, "k"), ls=styles[jac],
                  marker="*" if jac == "adaptive" else markers[form],
                  mfc="none" if jac == "zeroed" else None, ms=6)
        if ok:
            t = [float(r["wall_time_s"]) for r in ok]
            e = [float(r["l2_rel_u"]) for r in ok]
            ax.loglog(t, e, label=lab, **kw)
            for r, ti, ei in zip(ok, t, e):
                ax.annotate(str(r["refinements"]), (ti, ei), fontsize=6, xytext=(2, 2),
                            textcoords="offset points")
            h = [float(r["h_min"]) for r in ok]
            ax2.loglog(h, e, label=lab, **kw)
            ax2.loglog(h, [float(r["l2_rel_u_unregularised"]) for r in ok],
                       color=kw["color"], ls=":", marker=kw["marker"], ms=3, lw=0.8)
        else:
            ax.plot([], [], label=lab + " - none converged", **kw)
    ax.axhline(1e-4, color="grey", lw=0.6, ls=":")
    ax.set_xlabel("wall time [s] (granflow, 1 rank, shared 2-core machine)")
    ax.set_ylabel(r"relative $L^2$ error of $u_\theta$ vs regularised reference")
    ax.set_title("Couette cell, mu(I): error vs run time (numbers = refinements; "
                 "adaptive: Kelly cycles)")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.subplots_adjust(left=0.08, right=0.66, top=0.93, bottom=0.22 if failed_notes else 0.1)
    if failed_notes:
        import textwrap
        fig.text(0.01, 0.01, "\n".join(textwrap.wrap(
            "Failed runs (no error to plot): " + "; ".join(failed_notes), 190)),
            fontsize=6.5, va="bottom")
    fig.savefig(path, dpi=100)
    hh = np.array([1e-3, 1e-2])
    ax2.loglog(hh, 3e-4 * (hh / 1e-3) ** 2, "k-", lw=0.6, label="slope 2")
    ax2.loglog(hh, 3e-4 * (hh / 1e-3) ** 3, "k--", lw=0.6, label="slope 3")
    ax2.set_xlabel("h_min [m]")
    ax2.set_ylabel(r"relative $L^2$ error of $u_\theta$ (dotted: vs unregularised)")
    ax2.set_title("Couette cell, mu(I): mesh convergence")
    ax2.grid(True, which="both", lw=0.3)
    ax2.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig2.subplots_adjust(left=0.08, right=0.66, top=0.93, bottom=0.1)
    fig2.savefig(path_conv, dpi=100)
    plt.close("all")


# ----------------------------------------------------------------------------
# 2. profiles
# ----------------------------------------------------------------------------

def plot_profiles(study_rows, path, csv_path):
    def finest(form):
        c = [r for r in study_rows if r["formulation"] == form and r["jacobian"] == "exact"
             and float(r["eps_hat"]) == 1e-4 and r["status"] == "ok" and r.get("_profile")]
        return max(c, key=lambda r: int(r["refinements"])) if c else None

    axi, pla = finest("axisymmetric"), finest("planar")
    if axi is None:
        print("profiles: no converged axisymmetric eps_hat=1e-4 run", flush=True)
        return None
    P = read_profile(axi["_profile"])
    shutil.copy(axi["_profile"], csv_path)
    scale = OMEGA0 * RI
    T_unreg = float(axi["T_unreg"]) if axi.get("T_unreg") else None
    ref0 = PyReference(OMEGA0, P0, 0.0)
    r = P["r"]
    _, g0 = ref0.profile(r)
    with np.errstate(divide="ignore"):
        eta0 = np.where(g0 > 0, (ref0.T / r ** 2) / np.where(g0 > 0, g0, 1), np.inf)
    xi_y = (ref0.yield_radius() - RI) / (RO - RI)

    fig, axs = plt.subplots(2, 2, figsize=(10, 7.2))
    a = axs[0, 0]
    a.plot(P["xi"], P["u_theta"] / scale, "k-", lw=1.6,
           label=f"granflow axisym. ref {axi['refinements']}")
    if pla is not None:
        Q = read_profile(pla["_profile"])
        a.plot(Q["xi"], Q["u_theta"] / scale, "m-.", lw=1.0,
               label=f"granflow planar ref {pla['refinements']}")
    a.plot(P["xi"], P["u_theta_ref"] / scale, "c--", lw=1.2, label="reference, eps_hat=1e-4")
    a.plot(P["xi"], P["u_theta_ref_unregularised"] / scale, "r:", lw=1.4,
           label="reference, eps = 0")
    a.set_ylabel(r"$u_\theta / (\Omega R_i)$")
    a.legend(fontsize=7)
    a = axs[0, 1]
    a.semilogy(P["xi"], np.abs(P["gdot"]), "k-", lw=1.6, label="granflow")
    a.semilogy(P["xi"], P["gdot_ref"], "c--", lw=1.2, label="reference, eps_hat=1e-4")
    a.semilogy(P["xi"][g0 > 0], g0[g0 > 0], "r:", lw=1.4, label="reference, eps = 0 (0 in plug)")
    a.set_ylabel(r"$|\dot\gamma|$ [1/s]")
    a.legend(fontsize=7)
    a = axs[1, 0]
    a.semilogy(P["xi"], P["eta"], "k-", lw=1.6, label="granflow")
    a.semilogy(P["xi"], P["eta_ref"], "c--", lw=1.2, label="reference, eps_hat=1e-4")
    fin = np.isfinite(eta0)
    a.semilogy(P["xi"][fin], eta0[fin], "r:", lw=1.4, label=r"reference, eps = 0 ($\infty$ in plug)")
    a.set_ylabel(r"$\eta$ [Pa s]")
    a.legend(fontsize=7)
    a = axs[1, 1]
    a.semilogy(P["xi"], np.abs(P["u_theta"] - P["u_theta_ref"]) / scale + 1e-16, "c-",
               lw=1.0, label="|u - u_ref(eps_hat=1e-4)| / (Omega R_i)")
    a.semilogy(P["xi"], np.abs(P["u_theta"] - P["u_theta_ref_unregularised"]) / scale + 1e-16,
               "r-", lw=1.0, label="|u - u_ref(eps=0)| / (Omega R_i)")
    a.semilogy(P["xi"], np.abs(P["u_theta_ref"] - P["u_theta_ref_unregularised"]) / scale + 1e-16,
               "g:", lw=1.0, label="|u_ref(eps_hat=1e-4) - u_ref(eps=0)|")
    a.set_ylabel("pointwise error")
    a.legend(fontsize=7)
    for a in axs.flat:
        a.axvline(xi_y, color="grey", lw=0.6, ls="--")
        ill = P["well_posed"] < 0.5
        k = 0
        while k < len(ill):  # shade contiguous ill-posed stretches
            if ill[k]:
                j = k
                while j + 1 < len(ill) and ill[j + 1]:
                    j += 1
                a.axvspan(P["xi"][k], P["xi"][j], color="0.9", zorder=0, lw=0)
                k = j
            k += 1
        a.set_xlabel(r"$\xi = (r - R_i)/(R_o - R_i)$")
        a.grid(True, which="major", lw=0.3)
    fig.suptitle(f"Couette cell, mu(I), eps_hat = 1e-4, Omega = {OMEGA0} rad/s, p = {P0:g} Pa. "
                 f"Grey: Barker ill-posed; dashed line: eps=0 yield radius (xi={xi_y:.3f})",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return {"axi": axi, "pla": pla, "xi_yield": xi_y}


# ----------------------------------------------------------------------------
# 3. Newton ratio and time to 1e-4
# ----------------------------------------------------------------------------

def newton_ratios(rows):
    out = []
    idx = {(r["formulation"], r["jacobian"], float(r["eps_hat"]), int(r["refinements"])): r
           for r in rows}
    for (form, jac, eps, n), z in sorted(idx.items()):
        if jac != "zeroed":
            continue
        e = idx.get((form, "exact", eps, n))
        if e is None:
            continue
        d = {"formulation": form, "eps_hat": eps, "refinements": n,
             "exact_status": e["status"], "zeroed_status": z["status"],
             "exact_newton_total": e.get("newton_total", e.get("newton_done")),
             "zeroed_newton_total": z.get("newton_total", "") if z["status"] == "ok" else "",
             "zeroed_newton_done": z.get("newton_done"),
             "exact_wall_s": e.get("wall_time_s") or e["elapsed_s"],
             "zeroed_wall_s": z.get("wall_time_s") or z["elapsed_s"],
             "zeroed_message": z["message"]}
        if e["status"] == "ok" and z["status"] == "ok":
            d["ratio"] = f"{int(z['newton_total']) / int(e['newton_total']):.1f}"
        elif e["status"] == "ok" and z.get("newton_done"):
            d["ratio"] = f">{int(z['newton_done']) / int(e['newton_total']):.1f} (zeroed failed)"
        else:
            d["ratio"] = "n/a"
        out.append(d)
    return out


def time_to_tol(rows, col="l2_rel_u", tol=1e-4):
    """Smallest solver wall time of a converged exact-Jacobian run with col <= tol,
    per formulation ('any' = both) and per eps_hat ('any' = all)."""
    res = {}
    for form in ("any", "axisymmetric", "planar"):
        for eps in ("any", 1e-2, 1e-3, 1e-4):
            c = [r for r in rows if r["jacobian"] == "exact" and r["status"] == "ok"
                 and (form == "any" or r["formulation"] == form)
                 and (eps == "any" or float(r["eps_hat"]) == eps) and float(r[col]) <= tol]
            res[(form, eps)] = min(c, key=lambda r: float(r["wall_time_s"])) if c else None
    return res


# ----------------------------------------------------------------------------
# 4. extreme cases
# ----------------------------------------------------------------------------

def extreme_cases(runner, cfg):
    n = cfg["ext_ref"]
    base = {"Geometry/Formulation": "axisymmetric", "Rheology/Model": "mu_I",
            "Regularisation/eps_hat": 1e-4, "Solver/Global refinements": n,
            "Solver/Newton/Jacobian": "exact"}
    om_max = omega_max()
    om_eq_hi = OMEGA0 * math.sqrt(P0 / 1e5)   # p = 1e5 at Omega 0.5  <=>  p = 100 at this Omega
    om_eq_lo = OMEGA0 * math.sqrt(P0 / 0.1)
    cases = [
        ("eps_hat=1e-5", {"Regularisation/eps_hat": 1e-5}, "stiff regularisation"),
        ("eps_hat=1e-6", {"Regularisation/eps_hat": 1e-6}, "stiff regularisation"),
        ("eps_hat=1e-7", {"Regularisation/eps_hat": 1e-7}, "stiff regularisation"),
        ("Omega=1e-3", {"Driving/Inner angular velocity": 1e-3}, "narrow band at the inner wall"),
        ("Omega=1e-2", {"Driving/Inner angular velocity": 1e-2}, "narrow band at the inner wall"),
        ("Omega=5", {"Driving/Inner angular velocity": 5}, "fast"),
        ("Omega=15", {"Driving/Inner angular velocity": 15}, "close to mu_s+dmu"),
        ("Omega=18", {"Driving/Inner angular velocity": 18}, "close to mu_s+dmu"),
        ("Omega=20", {"Driving/Inner angular velocity": 20}, "close to mu_s+dmu"),
        ("Omega=50", {"Driving/Inner angular velocity": 50}, "close to mu_s+dmu"),
        (f"Omega=0.98*Omega_max", {"Driving/Inner angular velocity": f"{0.98 * om_max:.6g}"},
         f"Omega_max = {om_max:.4g} rad/s (numpy, same 1e-13 cap)"),
        (f"Omega=1.02*Omega_max", {"Driving/Inner angular velocity": f"{1.02 * om_max:.6g}"},
         "reference should not exist"),
        ("Omega=200", {"Driving/Inner angular velocity": 200}, "reference should not exist"),
        ("mu_e, eps_hat=0", {"Rheology/Model": "mu_e", "Regularisation/eps_hat": 0},
         "no yield stress, no regularisation"),
        ("p=1e5", {"Pressure/Value": 1e5}, f"same problem as p=100, Omega={om_eq_hi:.4g}"),
        ("p=100, Omega=0.5*sqrt(100/1e5)", {"Driving/Inner angular velocity": f"{om_eq_hi:.8g}"},
         "equivalent of p=1e5"),
        ("p=0.1", {"Pressure/Value": 0.1}, f"same problem as p=100, Omega={om_eq_lo:.4g}"),
        ("p=100, Omega=0.5*sqrt(100/0.1)", {"Driving/Inner angular velocity": f"{om_eq_lo:.8g}"},
         "equivalent of p=0.1"),
    ]
    cases += cfg.get("ext_extra", [])
    rows = []
    profiles = {}
    for label, over, note in cases:
        sets = dict(base)
        sets.update(over)
        tag = "ext_" + "".join(ch if ch.isalnum() or ch in "=.-" else "_" for ch in label)
        n = int(sets["Solver/Global refinements"])
        res = runner.run(tag, sets, timeout=cfg["ext_timeout"])
        om = float(sets["Driving/Inner angular velocity"]) if "Driving/Inner angular velocity" in sets else OMEGA0
        p = float(sets.get("Pressure/Value", P0))
        row = {"case": label, "note": note, "status": res["status"], "message": res["message"],
               "rheology": sets["Rheology/Model"], "eps_hat": sets["Regularisation/eps_hat"],
               "omega": om, "pressure": p, "refinements": n,
               "newton_done": res.get("hist_iterations", ""),
               "stage_iterations": res.get("hist_stage_iterations", ""),
               "elapsed_s": f"{res['elapsed_s']:.2f}", "T_reg": res.get("T_reg", ""),
               "T_unreg": res.get("T_unreg", ""), "yield_radius": res.get("yield_radius", "")}
        # Omega * d / sqrt(p / rho): the only dimensionless driving parameter
        row["omega_d_over_sqrt_p_rho"] = f"{om * D / math.sqrt(p / RHO):.4g}"
        if res.get("yield_radius") not in (None, ""):
            row["band_width_d"] = f"{(float(res['yield_radius']) - RI) / D:.3g}"
            row["cells_across_band"] = f"{(float(res['yield_radius']) - RI) / ((RO - RI) / (4 * 2 ** n)):.3g}"
        if res["status"] == "ok":
            s = res["summary"]
            for c in SUMMARY_COLS:
                if c not in ("formulation", "rheology", "eps_hat", "refinements"):
                    row[c] = s[c]
            if res.get("profile_file"):
                P = read_profile(res["profile_file"])
                profiles[label] = P
                row["I_inner_wall"] = f"{P['I'][0]:.4g}"
                row["mu_inner_wall"] = f"{P['mu'][0]:.5g}"
        rows.append(row)
    # equivalence check: normalised profiles of p-scaled pairs must coincide
    for a, b in (("p=1e5", "p=100, Omega=0.5*sqrt(100/1e5)"),
                 ("p=0.1", "p=100, Omega=0.5*sqrt(100/0.1)")):
        if a in profiles and b in profiles:
            ra = next(r for r in rows if r["case"] == a)
            rb = next(r for r in rows if r["case"] == b)
            ua = profiles[a]["u_theta"] / (ra["omega"] * RI)
            ub = profiles[b]["u_theta"] / (rb["omega"] * RI)
            diff = float(np.max(np.abs(ua - ub)))
            for r in (ra, rb):
                r["equivalence_max_diff"] = f"{diff:.3g}"
    return rows, om_max


def probe_reference_limit(runner, lo=5.0, hi=60.0, steps=12):
    """Bisect the Omega at which granflow's reference starts throwing
    'beyond what the rheology can transmit' (p = 100 Pa).  Each probe runs on
    refinement 0 and is stopped once the reference line is printed."""
    d = os.path.join(runner.rundir, "probe_reference_limit")
    os.makedirs(d, exist_ok=True)
    log = []

    def beyond(om):
        cmd = [runner.binary, runner.scene, "--set", f"Driving/Inner angular velocity={om:.9g}",
               "--set", "Solver/Global refinements=0", "--set", f"Output/Directory={d}",
               "--set", "Output/VTU=false", "--set", "Output/Verbose=false"]
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=60, cwd=REPO)
            txt = p.stdout + p.stderr
        except subprocess.TimeoutExpired as e:
            txt = (e.stdout or b"").decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        b = "beyond what the rheology can transmit" in txt
        ok = "Reference: torque" in txt
        log.append(f"{om:.9g} {'beyond' if b else ('reference ok' if ok else 'unclear')}")
        return b if (b or ok) else None

    if beyond(lo) or not beyond(hi):
        return float("nan"), float("nan"), log
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        r = beyond(mid)
        if r is None:
            break
        lo, hi = (lo, mid) if r else (mid, hi)
    with open(os.path.join(d, "probes.txt"), "w") as f:
        f.write("\n".join(log) + "\n")
    return lo, hi, log


EXT_COLS = ["case", "note", "status", "message", "rheology", "eps_hat", "omega", "pressure",
            "omega_d_over_sqrt_p_rho", "refinements", "newton_total", "newton_max_per_stage",
            "newton_done", "stage_iterations", "linear_total", "wall_time_s", "elapsed_s",
            "l2_rel_u", "max_rel_u", "l2_rel_u_unregularised", "max_rel_u_unregularised",
            "l2_rel_gdot", "l2_rel_eta", "ill_posed_fraction", "T_reg", "T_unreg",
            "yield_radius", "band_width_d", "cells_across_band", "I_inner_wall",
            "mu_inner_wall", "equivalence_max_diff", "n_dofs", "stages"]


# ----------------------------------------------------------------------------
# 5. independent reference check
# ----------------------------------------------------------------------------

def reference_check(study_rows, ext_rows, runner):
    out = []
    cand = [r for r in study_rows if r["status"] == "ok" and r["jacobian"] == "exact"
            and r["formulation"] == "axisymmetric"]
    seen = set()
    for r in sorted(cand, key=lambda r: -int(r["refinements"])):
        eps_hat = float(r["eps_hat"])
        if eps_hat in seen or not r.get("_profile"):
            continue
        seen.add(eps_hat)
        P = read_profile(r["_profile"])
        ref = PyReference(OMEGA0, P0, eps_hat * OMEGA0)
        ref0 = PyReference(OMEGA0, P0, 0.0)
        u, g = ref.profile(P["r"])
        u0, _ = ref0.profile(P["r"])
        scale = OMEGA0 * RI
        out.append({
            "eps_hat": eps_hat, "run": r["tag"],
            "T_granflow_reg": r["T_reg"], "T_numpy_reg": f"{ref.T:.9g}",
            "T_granflow_unreg": r["T_unreg"], "T_numpy_unreg": f"{ref0.T:.9g}",
            "max_abs_diff_u_ref_over_wall_speed": f"{np.max(np.abs(u - P['u_theta_ref'])) / scale:.3g}",
            "max_abs_diff_u_ref_unreg_over_wall_speed":
                f"{np.max(np.abs(u0 - P['u_theta_ref_unregularised'])) / scale:.3g}",
            "max_rel_diff_gdot_ref": f"{np.max(np.abs(g - P['gdot_ref']) / np.maximum(P['gdot_ref'], 1e-300)):.3g}",
            "l2_rel_u_ref_reg_vs_unreg_profile":
                f"{l2_rel_profile(P['r'], P['u_theta_ref'], P['u_theta_ref_unregularised']):.3g}",
        })
    return out


# ----------------------------------------------------------------------------

def config(quick):
    if quick:
        cfg = {"eps": [1e-2, 1e-3, 1e-4], "axi_exact": [2, 3], "axi_zeroed": [2],
               "pla_exact": [1, 2], "pla_zeroed": [1], "zeroed_max_its": 1000,
               "study_timeout": 300, "ext_ref": 2, "ext_timeout": 120,
               "adaptive_cycles": [0, 2, 4]}
    else:
        # planar refinement 4 (74k dofs) costs ~160 s per run: only eps_hat = 1e-4
        cfg = {"eps": [1e-2, 1e-3, 1e-4], "axi_exact": [2, 3, 4, 5], "axi_zeroed": [2, 3],
               "pla_exact": [1, 2, 3, (4, [1e-4])], "pla_zeroed": [1, 2],
               "zeroed_max_its": 1000, "study_timeout": 400, "ext_ref": 4, "ext_timeout": 300,
               "adaptive_cycles": [0, 1, 2, 3, 4, 5],
               "ext_extra": [
                   ("Omega=1e-3, ref 5", {"Driving/Inner angular velocity": 1e-3,
                                          "Solver/Global refinements": 5},
                    "narrow band, one refinement finer"),
                   ("Omega=1e-2, ref 5", {"Driving/Inner angular velocity": 1e-2,
                                          "Solver/Global refinements": 5},
                    "narrow band, one refinement finer")]}
    return cfg


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small meshes only (a few minutes)")
    ap.add_argument("--granflow", default=os.environ.get("GRANFLOW",
                                                         os.path.join(REPO, "build", "granflow")))
    ap.add_argument("--out", default=os.path.join(HERE, "results"))
    ap.add_argument("--scene", default=os.path.join(REPO, "scenes", "couette.prm"))
    ap.add_argument("--report-only", action="store_true",
                    help="do not run granflow; rebuild plots and tables from the files in --out")
    args = ap.parse_args()
    if args.report_only:
        out = os.path.abspath(args.out)
        info, study, ext = load_results(out)
        analyse_and_report(out, config(info["mode"] == "quick"), info, study, ext)
        return

    cfg = config(args.quick)

    out = os.path.abspath(args.out)
    os.makedirs(out, exist_ok=True)
    src = os.path.abspath(args.granflow)
    if not os.access(src, os.X_OK):
        sys.exit(f"granflow executable not found: {src}")
    tmp = tempfile.mkdtemp(prefix="couette_bench_")
    binary = os.path.join(tmp, "granflow")
    shutil.copy2(src, binary)
    t_start = time.time()
    info = {"mode": "quick" if args.quick else "full", "granflow": src,
            "granflow_sha256": sha256(binary),
            "granflow_mtime": time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(os.path.getmtime(src))),
            "scene": args.scene, "started": time.strftime("%Y-%m-%d %H:%M:%S"),
            "host_cpus": os.cpu_count(), "platform": platform.platform(),
            "load_average_start": os.getloadavg(), "config": {k: str(v) for k, v in cfg.items()}}
    try:
        with open("/proc/cpuinfo") as f:
            info["cpu"] = next((l.split(":", 1)[1].strip() for l in f if l.startswith("model name")), "")
    except OSError:
        pass
    print(f"granflow {src} (sha256 {info['granflow_sha256'][:12]}, built {info['granflow_mtime']}),"
          f" copied to {binary}; mode {info['mode']}; output {out}", flush=True)
    runner = Runner(binary, os.path.abspath(args.scene), out, cfg["study_timeout"])
    try:
        # 1 refinement study
        study = refinement_study(runner, cfg)
        write_csv(os.path.join(out, "error_vs_runtime.csv"), study, STUDY_COLS)
        # 4 extreme cases
        ext, om_max = extreme_cases(runner, cfg)
        write_csv(os.path.join(out, "extreme_cases.csv"), ext, EXT_COLS)
        print("probing the Omega at which granflow's reference stops existing ...", flush=True)
        lim_lo, lim_hi, _ = probe_reference_limit(runner)
        info["granflow_reference_limit_omega"] = [lim_lo, lim_hi]
        print(f"   between {lim_lo:.6g} and {lim_hi:.6g} rad/s", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    info["finished"] = time.strftime("%Y-%m-%d %H:%M:%S")
    info["total_time_s"] = time.time() - t_start
    info["load_average_end"] = os.getloadavg()
    info["runs"] = runner.n
    info["omega_max_numpy"] = om_max
    with open(os.path.join(out, "run_info.json"), "w") as f:
        json.dump(info, f, indent=1)
    analyse_and_report(out, cfg, info, study, ext)


def load_results(out):
    """Read a finished run back (for --report-only)."""
    with open(os.path.join(out, "run_info.json")) as f:
        info = json.load(f)
    with open(os.path.join(out, "error_vs_runtime.csv")) as f:
        study = list(csv.DictReader(f))
    with open(os.path.join(out, "extreme_cases.csv")) as f:
        ext = list(csv.DictReader(f))
    for r in study:
        prof = os.path.join(out, "runs", r["tag"], "profile.csv")
        r["_profile"] = prof if os.path.exists(prof) else None
    for r in ext:
        r["omega"] = float(r["omega"])
    return info, study, ext


def analyse_and_report(out, cfg, info, study, ext):
    om_max = info["omega_max_numpy"]
    # 1 plots
    plot_error_vs_runtime(study, os.path.join(out, "error_vs_runtime.png"),
                          os.path.join(out, "convergence.png"))
    # 2 profiles
    prof = plot_profiles(study, os.path.join(out, "profiles.png"),
                         os.path.join(out, "profile_fine_axisymmetric_eps1e-4.csv"))
    # 3 Newton ratio, time to 1e-4
    ratios = newton_ratios(study)
    write_csv(os.path.join(out, "newton_ratio.csv"), ratios,
              ["formulation", "eps_hat", "refinements", "exact_status", "zeroed_status",
               "exact_newton_total", "zeroed_newton_total", "zeroed_newton_done", "ratio",
               "exact_wall_s", "zeroed_wall_s", "zeroed_message"])
    ttt = time_to_tol(study, "l2_rel_u")
    ttt_u = time_to_tol(study, "l2_rel_u_unregularised")
    # 5 independent reference
    refchk = reference_check(study, ext, None)
    if refchk:
        write_csv(os.path.join(out, "reference_check.csv"), refchk, list(refchk[0]))
    nruns = info.get("runs", "?")

    # ---------------- report ----------------
    md = [f"# Couette benchmark results ({info['mode']} mode)\n",
          f"granflow sha256 `{info['granflow_sha256'][:16]}` (built {info['granflow_mtime']}), "
          f"{info['host_cpus']} CPUs ({info.get('cpu', '')}), shared; load average at start "
          f"{info['load_average_start'][0]:.2f}, end {info['load_average_end'][0]:.2f}; "
          f"{nruns} runs, {info['total_time_s'] / 60:.1f} min in total. "
          f"Every timing is a single run with 1 MPI rank.\n"]
    md.append("## Refinement study (mu(I), Omega = 0.5 rad/s, p = 100 Pa)\n")
    md.append("Errors relative: L2 of u_theta over the domain, max as a fraction of the wall "
              "speed; `reg` against the eps_hat reference, `eps=0` against the unregularised "
              "one. Orders are log2 of the error ratio to the next-coarser mesh.\n")
    hdr = ["formulation", "Jacobian", "eps_hat", "ref", "dofs", "status", "L2 (reg)", "order",
           "max (reg)", "order", "L2 (eps=0)", "order", "max (eps=0)", "Newton total",
           "max/stage", "linear", "wall [s]"]
    tab = []
    for r in study:
        if r["status"] == "ok":
            tab.append([r["formulation"], r["jacobian"], f"{float(r['eps_hat']):g}", r["refinements"],
                        r["n_dofs"], "ok", fnum(r["l2_rel_u"]), fnum(r["order_l2_rel_u"], "{:.2f}"),
                        fnum(r["max_rel_u"]), fnum(r["order_max_rel_u"], "{:.2f}"),
                        fnum(r["l2_rel_u_unregularised"]),
                        fnum(r["order_l2_rel_u_unregularised"], "{:.2f}"),
                        fnum(r["max_rel_u_unregularised"]), r["newton_total"],
                        r["newton_max_per_stage"], r["linear_total"], fnum(r["wall_time_s"], "{:.2f}")])
        else:
            tab.append([r["formulation"], r["jacobian"], f"{float(r['eps_hat']):g}", r["refinements"],
                        "", f"**{r['status']}** after {r['newton_done']} Newton its "
                            f"(stage {r['failed_stage']}): {r['message']}",
                        "", "", "", "", "", "", "", r["newton_done"], "", "",
                        fnum(r["elapsed_s"], "{:.2f}")])
    md.append(md_table(hdr, tab))
    md.append("\n## Newton iterations, zeroed / exact Jacobian (same mesh, same continuation)\n")
    md.append(f"Zeroed runs get `Solver/Newton/Max iterations = {cfg['zeroed_max_its']}` per "
              "stage; exact runs the default 30.\n")
    md.append(md_table(["formulation", "eps_hat", "ref", "exact total", "zeroed total",
                        "ratio", "exact wall [s]", "zeroed wall [s] (failed: elapsed)",
                        "zeroed outcome"],
                       [[d["formulation"], f"{d['eps_hat']:g}", d["refinements"],
                         d["exact_newton_total"],
                         d["zeroed_newton_total"] or f"({d['zeroed_newton_done']} done)",
                         d["ratio"], fnum(d["exact_wall_s"], "{:.2f}"),
                         fnum(d["zeroed_wall_s"], "{:.2f}"),
                         "converged" if d["zeroed_status"] == "ok" else
                         f"{d['zeroed_status']}: {d['zeroed_message']}"] for d in ratios]))
    md.append("\n## Time to a relative L2 error <= 1e-4 (exact Jacobian, 1 core)\n")
    lines = []
    for name, t, col in (("vs regularised reference (l2_rel_u)", ttt, "l2_rel_u"),
                         ("vs unregularised reference (l2_rel_u_unregularised)", ttt_u,
                          "l2_rel_u_unregularised")):
        for form in ("any", "axisymmetric", "planar"):
            cells = [name, form]
            for eps in ("any", 1e-2, 1e-3, 1e-4):
                r = t[(form, eps)]
                cells.append("not reached" if r is None else
                             f"{fnum(r['wall_time_s'], '{:.2f}')} s ({r['formulation'][:4]}. ref "
                             f"{r['refinements']}, eps_hat {float(r['eps_hat']):g}: {fnum(r[col])})")
            lines.append(cells)
    md.append(md_table(["error measure", "formulation", "any eps_hat", "eps_hat 1e-2",
                        "eps_hat 1e-3", "eps_hat 1e-4"], lines))
    md.append(f"\n## Extreme cases (axisymmetric, refinement {cfg['ext_ref']} unless stated, mu(I), "
              "exact Jacobian, eps_hat = 1e-4 unless stated)\n")
    md.append(f"Omega_max of the reference (numpy, cap T < sup(mu) p Ri^2 (1 - 1e-13), eps = 0): "
              f"{om_max:.4g} rad/s. granflow's reference throws 'beyond what the rheology can "
              f"transmit' from Omega = {info['granflow_reference_limit_omega'][0]:.5g} .. "
              f"{info['granflow_reference_limit_omega'][1]:.5g} rad/s on (bisection, p = 100 Pa).\n")
    etab = []
    for r in ext:
        if r["status"] == "ok":
            outcome = (f"ok: Newton {r['newton_total']} (max/stage {r['newton_max_per_stage']}), "
                       f"{fnum(r['wall_time_s'], '{:.1f}')} s")
        else:
            outcome = (f"**{r['status']}** after {r['newton_done'] or 0} Newton its: "
                       f"{r['message']}")
        etab.append([r["case"], r["refinements"], r["omega_d_over_sqrt_p_rho"], outcome, fnum(r.get("l2_rel_u")),
                     fnum(r.get("max_rel_u")), fnum(r.get("l2_rel_u_unregularised")),
                     r.get("I_inner_wall", ""), fnum(r.get("ill_posed_fraction"), "{:.2f}"),
                     r.get("band_width_d", ""), r.get("cells_across_band", ""),
                     r.get("equivalence_max_diff", ""), r["note"]])
    ext_md = md_table(["case", "ref", "Omega d/sqrt(p/rho)", "outcome", "L2 (reg)", "max (reg)",
                       "L2 (eps=0)", "I at inner wall", "ill-posed fraction",
                       "band width [d] (eps=0)", "cells across band",
                       "max diff to p-equivalent", "note"], etab)
    md.append(ext_md)
    with open(os.path.join(out, "extreme_cases.md"), "w") as f:
        f.write(ext_md)
    if refchk:
        md.append("\n## Independent check of the reference (numpy re-implementation)\n")
        md.append(md_table(list(refchk[0]), [list(d.values()) for d in refchk]))
    if prof:
        md.append(f"\nProfiles: axisymmetric refinement {prof['axi']['refinements']}"
                  + (f", planar refinement {prof['pla']['refinements']}" if prof["pla"] else "")
                  + f"; eps=0 yield radius at xi = {prof['xi_yield']:.4f}.\n")
    with open(os.path.join(out, "summary.md"), "w") as f:
        f.write("\n".join(md))
    print("\n" + "\n".join(md))
    print(f"\nwritten to {out}")


if __name__ == "__main__":
    main()
