#!/usr/bin/python3
"""Split-bottom ring shear cell study (docs/physics.md 4.2, dissertation section 6.4).

One command runs: the fill-height sweep H = 0.01..0.08 m for every local
rheology (mu(I) with eps_hat = 7e-3, mu_e, mu_f, mu_f with only the p_k or
only the p_g factor), the eps_hat sweep 1e-1..1e-7 of mu(I) at H/R_s = 0.24,
and the 1- versus 2-rank timing of the target case (mu_e, H/R_s = 0.24).
It writes CSVs, the PNG figures a reader of chapter 6 recognises, and
summary.md with the numbers.

With --tails it runs instead the band-tail comparison of the nonlocal
granular fluidity model (Henann & Kamrin 2013; scenes/split_bottom_nonlocal.prm)
against the local laws: omega(r) at the top, the erf fitted to the band core
(0.1 < omega < 0.9), and the deviation of lambda = erfinv(2 omega - 1) from
that straight line in the tails (writes tails.csv, tails.md, lambda_tails.png).

usage: run_benchmark.py [--quick] [--tails] [--granflow PATH] [--out DIR]
"""
import argparse, csv, math, os, subprocess, sys, time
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
R_S, R_I, R_O = 0.085, 0.0147, 0.11

# mu(I) at small eps: the direct solver (FGMRES + AMG needs hundreds of
# iterations once eta spans 1/eps) and sqrt(10) continuation steps (factor-10
# steps needed up to 30 Newton iterations in the last stage).
MU_I_SOLVER = ["Solver/Linear solver/Type=direct", "Regularisation/eps_hat factor=3.16227766"]

RHEOLOGIES = {
    "mu_I (eps_hat 7e-3)": ["Rheology/Model=mu_I", "Regularisation/eps_hat=7e-3"] + MU_I_SOLVER,
    "mu_e": ["Rheology/Model=mu_e"],
    "mu_f": ["Rheology/Model=mu_f"],
    "mu_f, p_k only": ["Rheology/Model=mu_f", "Rheology/mu_f/Surface factor=false"],
    "mu_f, p_g only": ["Rheology/Model=mu_f", "Rheology/mu_f/Softness factor=false"],
}


SCENE = os.path.join(repo, "scenes", "split_bottom.prm")
NONLOCAL_SCENE = os.path.join(repo, "scenes", "split_bottom_nonlocal.prm")

# The tail comparison: (scene, overrides). The nonlocal model with its own
# glass-bead calibration, and with the local limit of the Table 6.2
# material (mu_s = 0.16, b = dmu/I0 = 0.24/0.07), so that only the
# nonlocality differs from the local laws.
TAIL_RUNS = {
    "mu_I (eps_hat 7e-3)": (SCENE, ["Rheology/Model=mu_I", "Regularisation/eps_hat=7e-3"]),
    "mu_e": (SCENE, ["Rheology/Model=mu_e"]),
    "nonlocal (glass beads)": (NONLOCAL_SCENE, []),
    "nonlocal (mu_s 0.16, b = dmu/I0)": (NONLOCAL_SCENE, ["Rheology/nonlocal/mu_s=0.16",
                                                          "Rheology/nonlocal/b=3.4285714"]),
}


REUSE = set()  # run names whose stored output is read instead of re-running (--reuse)


def run(granflow, out, name, sets, ranks=1, cycles=None, scene=None):
    d = os.path.join(out, "runs", name)
    os.makedirs(d, exist_ok=True)
    if name in REUSE and os.path.exists(os.path.join(d, "wall_s.txt")):
        return read_run(d, name, float(open(os.path.join(d, "wall_s.txt")).read()), 0, "", "")
    cmd = [granflow, scene or SCENE]
    if ranks > 1:
        cmd = ["mpirun", "-np", str(ranks)] + cmd
    # The scene's intruder releases (z = 0.015 m) lie outside the shallow
    # cells; the study is about the base flow.
    for s in sets + ["Intruders/Release points=", f"Output/Directory={d}", "Output/VTU=false",
                     "Output/Verbose=false",
                     "Output/Profile heights=0.1, 0.25, 0.5, 0.75, 0.9, 1"]:  # noqa: E501
        cmd += ["--set", s]
    if cycles is not None:
        cmd += ["--set", f"Solver/Adaptive cycles={cycles}"]
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_mpi_yield_when_idle="1")
    t0 = time.time()
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    wall = time.time() - t0
    if p.returncode == 0:
        with open(os.path.join(d, "wall_s.txt"), "w") as f:
            f.write(f"{wall:.1f}\n")
        with open(os.path.join(d, "stdout.txt"), "w") as f:
            f.write(p.stdout)
    res = read_run(d, name, wall, p.returncode, p.stderr, p.stdout)
    print(f"  {name}: {'ok' if res['ok'] else 'FAILED'} in {wall:.1f} s {res['message']}",
          flush=True)
    return res


def read_run(d, name, wall, returncode, stderr, stdout):
    if not stdout and os.path.exists(os.path.join(d, "stdout.txt")):
        stdout = open(os.path.join(d, "stdout.txt")).read()
    res = {"name": name, "wall_s": wall, "ok": returncode == 0,
           "message": stderr.strip().splitlines()[-1] if returncode else ""}
    if returncode == 0:
        with open(os.path.join(d, "band_fits.csv")) as f:
            res["fits"] = list(csv.DictReader(f))
        with open(os.path.join(d, "omega_profiles.csv")) as f:
            rows = list(csv.DictReader(f))
        res["r"] = np.array([float(r["r"]) for r in rows])
        res["omega_top"] = np.array([float(r["omega_z1"]) for r in rows])
        res["omega"] = {k: np.array([float(r[k]) for r in rows]) for k in rows[0] if k != "r"}
        with open(os.path.join(d, "mesh_convergence.csv")) as f:
            res["mesh"] = list(csv.DictReader(f))
        for line in stdout.splitlines():
            if line.startswith("Split-bottom cell"):
                res["cells"] = line.split(",")[3].strip()
                res["dofs"] = line.split(",")[4].strip()
        if "cells" not in res and res["mesh"]:
            res["cells"] = f"{res['mesh'][-1]['n_cells']} cells"
            res["dofs"] = f"{res['mesh'][-1]['n_dofs']} DoFs"
    return res


def top_fit(res):
    return next(f for f in res["fits"] if float(f["z_over_H"]) == 1.0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--granflow", default=os.environ.get("GRANFLOW",
                                                         os.path.join(repo, "build", "granflow")))
    ap.add_argument("--out", default=os.path.join(here, "results"))
    ap.add_argument("--scene", default=SCENE, help="split-bottom scene file to vary")
    ap.add_argument("--rheologies", help="';'-separated subset of: " + "; ".join(RHEOLOGIES))
    ap.add_argument("--heights", help="comma-separated fill heights [m]")
    ap.add_argument("--eps", help="comma-separated eps_hat values of the mu(I) sweep")
    ap.add_argument("--cycles", type=int, help="adaptive cycles per run")
    ap.add_argument("--reuse", help="';'-separated run names (folders in OUT/runs) to read "
                    "back instead of re-running (needs their wall_s.txt)")
    ap.add_argument("--tails", action="store_true",
                    help="only the band-tail comparison, nonlocal vs local laws")
    a = ap.parse_args()
    globals()["SCENE"] = os.path.abspath(a.scene)
    os.makedirs(a.out, exist_ok=True)
    if a.reuse:
        REUSE.update(a.reuse.split(";"))
    if a.tails:
        heights = [float(h) for h in a.heights.split(",")] if a.heights else [0.02, 0.04]
        tails(a.granflow, a.out, heights, a.cycles)
        return
    heights = [0.01, 0.02, 0.04] if a.quick else [0.01, 0.02, 0.04, 0.06, 0.08]
    rheos = dict(list(RHEOLOGIES.items())[:2]) if a.quick else RHEOLOGIES
    eps_list = [1e-1, 1e-2, 1e-3] if a.quick else [1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7]
    cycles = 1 if a.quick else 2
    if a.rheologies:
        rheos = {k: RHEOLOGIES[k] for k in a.rheologies.split(";")}
    if a.heights:
        heights = [float(h) for h in a.heights.split(",")]
    if a.eps:
        eps_list = [float(e) for e in a.eps.split(",")]
    if a.cycles is not None:
        cycles = a.cycles

    print("H sweep", flush=True)
    sweep = {}
    for rname, sets in rheos.items():
        for H in heights:
            sweep[(rname, H)] = run(a.granflow, a.out, f"H{H}_{rname.split()[0]}"
                                    + ("_pk" if "p_k only" in rname else "")
                                    + ("_pg" if "p_g only" in rname else ""),
                                    sets + [f"Geometry/Fill height={H}"], cycles=cycles)
    print("eps sweep (mu(I), H/R_s = 0.24)", flush=True)
    eps_runs = {e: run(a.granflow, a.out, f"eps{e:g}",
                       ["Rheology/Model=mu_I", f"Regularisation/eps_hat={e:g}",
                        "Geometry/Fill height=0.0204"] + MU_I_SOLVER, cycles=cycles)
                for e in eps_list}
    print("1 vs 2 ranks (mu_e, H/R_s = 0.24)", flush=True)
    ranks = {n: run(a.granflow, a.out, f"ranks{n}", ["Geometry/Fill height=0.0204"], ranks=n)
             for n in (1, 2)}

    # CSV of every fit.
    with open(os.path.join(a.out, "band_fits_all.csv"), "w") as f:
        w = csv.writer(f)
        w.writerow(["rheology", "H", "H_over_Rs", "z_over_H", "R_c", "W", "residual_symmetric",
                    "residual_asymmetric", "cells", "dofs", "wall_s", "status"])
        for (rname, H), res in sweep.items():
            if not res["ok"]:
                w.writerow([rname, H, H / R_S, "", "", "", "", "", "", "", f"{res['wall_s']:.1f}",
                            res["message"]])
                continue
            for fit in res["fits"]:
                w.writerow([rname, H, H / R_S, fit["z_over_H"], fit["R_c"], fit["W"],
                            fit["residual_symmetric"], fit["residual_asymmetric"],
                            res.get("cells", ""), res.get("dofs", ""), f"{res['wall_s']:.1f}", "ok"])

    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    # Fig. 6.8: omega(r) at the top for every H, per rheology.
    # A grid of at most 3 columns (five rheologies: 2 rows), axes shared.
    ncols = min(max(len(rheos), 1), 3)
    nrows = max(1, math.ceil(len(rheos) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4 * ncols, 3.3 * nrows + 0.3), sharex=True,
                             sharey=True, squeeze=False)
    for j, rname in enumerate(rheos):
        ax = axes[j // ncols, j % ncols]
        for k, H in enumerate(heights):
            res = sweep[(rname, H)]
            if res["ok"]:
                ax.plot(res["r"], res["omega_top"], color=colours[k % 10], label=f"H = {H} m")
        ax.axvline(R_S, color="k", lw=0.5, ls=":")
        ax.set_title(rname, fontsize=9)
        ax.set_xlabel("r [m]")
        ax.tick_params(labelbottom=True)
        if j % ncols == 0:
            ax.set_ylabel(r"$\omega_{top} = u_\theta/(r\Omega)$")
    for j in range(len(rheos), nrows * ncols):
        axes[j // ncols, j % ncols].set_visible(False)
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "omega_top_vs_H.png"), dpi=120)

    # Figs. 6.3 / 6.5: lambda = erfinv(2 omega - 1) at the top, eps sweep and rheologies.
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for k, (e, res) in enumerate(eps_runs.items()):
        if res["ok"]:
            fit = top_fit(res)
            x = (res["r"] - float(fit["R_c"])) / float(fit["W"])
            axes[0].plot(x, erfinv(2 * res["omega_top"] - 1), color=colours[k % 10],
                         label=f"eps_hat = {e:g}")
    for k, rname in enumerate(rheos):
        res = sweep.get((rname, 0.02))
        if res and res["ok"]:
            fit = top_fit(res)
            x = (res["r"] - float(fit["R_c"])) / float(fit["W"])
            axes[1].plot(x, erfinv(2 * res["omega_top"] - 1), color=colours[k % 10], label=rname)
    for ax, title in zip(axes, ["mu(I), eps_hat sweep (Fig. 6.3)", "rheologies, H = 0.02 m (Fig. 6.5)"]):
        xs = np.linspace(-3, 3, 10)
        ax.plot(xs, xs, "k--", lw=0.8, label="erf profile")
        ax.set_xlim(-4, 4)
        ax.set_ylim(-4, 4)
        ax.set_xlabel(r"$\lambda_s = (r - R_c)/W$")
        ax.set_ylabel(r"$\mathrm{erfinv}(2\omega_{top} - 1)$")
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "lambda_top.png"), dpi=120)

    # Fig. 6.6a: W(z)/W_top vs z/H with sqrt(1 - (1 - z/H)^2); 6.6b: R_c,top law.
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    zs = np.linspace(0, 1, 50)
    axes[0].plot(zs, np.sqrt(1 - (1 - zs) ** 2), "k--", label=r"$\sqrt{1-(1-z/H)^2}$")
    for k, rname in enumerate(rheos):
        res = sweep.get((rname, 0.02))
        if res and res["ok"]:
            z = [float(f["z_over_H"]) for f in res["fits"] if float(f["W"]) > 0]
            W = [float(f["W"]) for f in res["fits"] if float(f["W"]) > 0]
            axes[0].plot(z, np.array(W) / float(top_fit(res)["W"]), "o-", color=colours[k % 10],
                         label=rname)
        Hs, shift = [], []
        for H in heights:
            r = sweep[(rname, H)]
            if r["ok"]:
                Hs.append(H / R_S)
                shift.append((R_S - float(top_fit(r)["R_c"])) / R_S)
        axes[1].plot(Hs, shift, "o-", color=colours[k % 10], label=rname)
    hh = np.linspace(0.1, 1.0, 50)
    axes[1].plot(hh, hh ** 2.5, "k--", label=r"$(H/R_s)^{5/2}$ (experiments)")
    axes[0].set_xlabel("z/H"); axes[0].set_ylabel(r"$W(z)/W_{top}$")
    axes[0].set_title("band width with height, H = 0.02 m (Fig. 6.6a)", fontsize=9)
    axes[1].set_xlabel(r"$H/R_s$"); axes[1].set_ylabel(r"$(R_s - R_{c,top})/R_s$")
    axes[1].set_title("surface band centre (Fig. 6.6b)", fontsize=9)
    for ax in axes:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(a.out, "width_and_centre.png"), dpi=120)

    # summary.md
    L = ["# Split-bottom study: measured summary", "",
         f"Machine: 2 shared cores; single runs; granflow at {a.granflow}; "
         f"adaptive cycles <= {cycles}; {'quick' if a.quick else 'full'} mode.", "",
         "## Surface band centre and width against H", "",
         "| rheology | H [m] | H/R_s | (R_s - R_c,top)/R_s | (H/R_s)^(5/2) | W_top [m] | erf rms | asym. rms | cells | wall [s] |",
         "|---|---|---|---|---|---|---|---|---|---|"]
    for (rname, H), res in sweep.items():
        if res["ok"]:
            f = top_fit(res)
            L.append(f"| {rname} | {H} | {H / R_S:.3f} | {(R_S - float(f['R_c'])) / R_S:.4f} | "
                     f"{(H / R_S) ** 2.5:.4f} | {float(f['W']):.4g} | {float(f['residual_symmetric']):.3g} | "
                     f"{float(f['residual_asymmetric']):.3g} | {res.get('cells', '')} | {res['wall_s']:.1f} |")
        else:
            L.append(f"| {rname} | {H} | {H / R_S:.3f} | failed: {res['message']} | | | | | | {res['wall_s']:.1f} |")
    L += ["", "## mu(I) eps_hat sweep (H/R_s = 0.24)", "",
          "| eps_hat | R_c,top [m] | W_top [m] | erf rms | wall [s] |", "|---|---|---|---|---|"]
    for e, res in eps_runs.items():
        if res["ok"]:
            f = top_fit(res)
            L.append(f"| {e:g} | {float(f['R_c']):.5g} | {float(f['W']):.4g} | "
                     f"{float(f['residual_symmetric']):.3g} | {res['wall_s']:.1f} |")
        else:
            L.append(f"| {e:g} | failed: {res['message']} | | | {res['wall_s']:.1f} |")
    L += ["", "## Target case: mu_e, H/R_s = 0.24, adaptive until R_c, W change < 1 % of W", ""]
    for n, res in ranks.items():
        if res["ok"]:
            f = top_fit(res)
            last = res["mesh"][-1]
            L.append(f"- {n} rank(s): {res['wall_s']:.1f} s wall, {res.get('cells', '')}, "
                     f"{res.get('dofs', '')}; R_c,top = {float(f['R_c']):.5g} m, "
                     f"W_top = {float(f['W']):.4g} m; last mesh change "
                     f"{last['change_R_c_over_W']} (R_c/W), {last['change_W_over_W']} (W/W)")
        else:
            L.append(f"- {n} rank(s): failed: {res['message']}")
    if ranks[1]["ok"] and ranks[2]["ok"]:
        L.append(f"- speed-up 2 ranks / 1 rank: {ranks[1]['wall_s'] / ranks[2]['wall_s']:.2f}")
    L += ["", "![omega_top](omega_top_vs_H.png)", "", "![lambda](lambda_top.png)", "",
          "![width and centre](width_and_centre.png)", ""]
    with open(os.path.join(a.out, "summary.md"), "w") as f:
        f.write("\n".join(L))
    print("\n".join(L))


CORE, TAIL_LO, TAIL_HI = 0.1, 1e-3, 0.1


def tail_metrics(r, omega):
    """erf fitted to the band core (CORE < omega < 1 - CORE), then the
    deviation of lambda = erfinv(2 omega - 1) from the fitted line in the
    inner tail (TAIL_LO < omega < TAIL_HI) and the outer tail
    (1 - TAIL_HI < omega < 1 - TAIL_LO). Positive mean deviation in the inner
    tail: omega there is smaller than the erf (a tail that dies too fast),
    and likewise negative in the outer tail."""
    lam = erfinv(2 * omega - 1)
    core = (omega > CORE) & (omega < 1 - CORE)
    if core.sum() < 3:
        return None
    a1, a0 = np.polyfit(r[core], lam[core], 1)
    W, Rc = 1 / a1, -a0 / a1
    dev = lam - (a0 + a1 * r)
    inner = (omega > TAIL_LO) & (omega < TAIL_HI)
    outer = (omega > 1 - TAIL_HI) & (omega < 1 - TAIL_LO)
    m = {"R_c": Rc, "W": W}
    for name, sel, sign in (("inner", inner, -1), ("outer", outer, 1)):
        m[f"{name}_rms"] = float(np.sqrt(np.mean(dev[sel] ** 2))) if sel.any() else float("nan")
        # > 0: the tail decays faster than the erf
        m[f"{name}_bias"] = float(sign * np.mean(dev[sel])) if sel.any() else float("nan")
        m[f"{name}_n"] = int(sel.sum())
        # Extent of the tail in units of W (erf: from |lambda| = 0.906 to 2.185).
        m[f"{name}_extent_W"] = (float((r[sel].max() - r[sel].min()) / W) if sel.any()
                                 else float("nan"))
    m["tail_rms"] = float(np.sqrt(np.mean(dev[inner | outer] ** 2)))
    return m


def tails(granflow, out, heights, cycles):
    results = {}
    print("Band tails: nonlocal fluidity vs local laws", flush=True)
    for rname, (scene, sets) in TAIL_RUNS.items():
        for H in heights:
            tag = "tails_H%g_%s" % (H, "".join(c if c.isalnum() else "_" for c in rname))
            res = run(granflow, out, tag, sets + [f"Geometry/Fill height={H}"],
                      cycles=cycles, scene=scene)
            if res["ok"]:
                res["tails"] = tail_metrics(res["r"], res["omega_top"])
            results[(rname, H)] = res
    rows = []
    for (rname, H), res in results.items():
        t = res.get("tails") if res["ok"] else None
        rows.append([rname, H, H / R_S, res["wall_s"], res.get("cells", ""), res.get("dofs", "")]
                    + ([t[k] for k in TAIL_KEYS] if t else [""] * len(TAIL_KEYS))
                    + ["ok" if res["ok"] else res["message"]])
    with open(os.path.join(out, "tails.csv"), "w") as f:
        w = csv.writer(f)
        w.writerow(["rheology", "H", "H_over_Rs", "wall_s", "cells", "dofs"] + TAIL_KEYS + ["status"])
        w.writerows(rows)

    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    ncols = min(max(len(heights), 1), 3)  # a grid of at most 3 columns
    nrows = max(1, math.ceil(len(heights) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.2 * ncols, 4.2 * nrows), squeeze=False)
    for j in range(len(heights), nrows * ncols):
        axes[j // ncols, j % ncols].set_visible(False)
    for ax, H in zip(axes.flat, heights):
        for k, rname in enumerate(TAIL_RUNS):
            res = results[(rname, H)]
            if not res["ok"] or not res.get("tails"):
                continue
            t = res["tails"]
            x = (res["r"] - t["R_c"]) / t["W"]
            ax.plot(x, erfinv(2 * res["omega_top"] - 1), color=colours[k % 10],
                    label=f"{rname}: tail rms {t['tail_rms']:.2f}")
        xs = np.linspace(-4, 4, 10)
        ax.plot(xs, xs, "k--", lw=0.8, label="erf profile")
        for y in (-2.185, -0.906, 0.906, 2.185):
            ax.axhline(y, color="0.6", lw=0.5, ls=":")
        ax.set_xlim(-5, 5)
        ax.set_ylim(-3.5, 3.5)
        ax.set_xlabel(r"$(r - R_c)/W$ (erf fitted to $0.1 < \omega < 0.9$)")
        ax.set_ylabel(r"$\lambda = \mathrm{erfinv}(2\omega_{top} - 1)$")
        ax.set_title(f"top surface, H = {H} m (H/R_s = {H / R_S:.2f}); tails between dotted lines",
                     fontsize=8)
        ax.legend(fontsize=6.5, loc="upper left")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "lambda_tails.png"), dpi=120)

    L = ["# Band tails at the top: nonlocal fluidity vs local laws", "",
         f"erf fitted to the core {CORE} < omega < {1 - CORE}; tails {TAIL_LO} < omega < {TAIL_HI} "
         f"(inner) and {1 - TAIL_HI} < omega < {1 - TAIL_LO} (outer); deviation in "
         "lambda = erfinv(2 omega - 1) from the fitted line. bias > 0: the tail decays faster "
         "than the erf. extent: tail width in units of W (erf: 1.28).", "",
         "| rheology | H [m] | R_c [m] | W [mm] | tail rms | inner rms | inner bias | inner extent/W | outer rms | outer bias | outer extent/W | cells | wall [s] |",
         "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for (rname, H), res in results.items():
        t = res.get("tails") if res["ok"] else None
        if t:
            L.append(f"| {rname} | {H} | {t['R_c']:.5f} | {1e3 * t['W']:.2f} | {t['tail_rms']:.3f} | "
                     f"{t['inner_rms']:.3f} | {t['inner_bias']:+.3f} | {t['inner_extent_W']:.2f} | "
                     f"{t['outer_rms']:.3f} | {t['outer_bias']:+.3f} | {t['outer_extent_W']:.2f} | "
                     f"{res.get('cells', '')} | {res['wall_s']:.1f} |")
        else:
            L.append(f"| {rname} | {H} | failed: {res['message']} | | | | | | | | | | {res['wall_s']:.1f} |")
    L += ["", "![lambda tails](lambda_tails.png)", ""]
    with open(os.path.join(out, "tails.md"), "w") as f:
        f.write("\n".join(L))
    print("\n".join(L))


TAIL_KEYS = ["R_c", "W", "tail_rms", "inner_rms", "inner_bias", "inner_n", "inner_extent_W",
             "outer_rms", "outer_bias", "outer_n", "outer_extent_W"]


def erfinv(y):
    """Inverse error function (Newton on math.erf), vectorised."""
    y = np.asarray(y, dtype=float)
    out = np.empty_like(y)
    for i, v in np.ndenumerate(y):
        if not -1 < v < 1:
            out[i] = np.nan
            continue
        x = 0.0
        for _ in range(100):
            dx = (math.erf(x) - v) / (2 / math.sqrt(math.pi) * math.exp(-x * x))
            x -= dx
            if abs(dx) < 1e-13:
                break
        out[i] = x
    return out


if __name__ == "__main__":
    main()
