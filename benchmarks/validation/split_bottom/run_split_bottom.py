#!/usr/bin/python3
"""Split-bottom wedge: DPM against the continuum on the same cell (issue 6).

Runs the DPM wedge (scenes/dpm_split_bottom.prm) and the axisymmetric
continuum cell with the chute's mu(I) law (continuum_wedge_cell.prm) on the
DPM's geometry, fill and packing, and compares omega(r) = u_theta/(Omega r)
in the top layer and at mid-depth: erf band fits (R_c, W, 95 % intervals)
and the rms difference of the profiles. Writes report.md, omega.png and the
CSVs into --out.

Geometry mapping (written into the report): the DPM's rough layers have
their centres on z = 0, r = R_i and r = R_o; the continuum's no-slip walls
are put at the tops of those rough particles (z = r_f, r = R_i + r_f,
r = R_o - r_f, r_f = 0.85 d_b), its fill height is the DPM's settled surface
minus r_f, its solid fraction the DPM bed's. The DPM top layer is the
particles less than 1.5 d_b below the surface; the continuum profile is taken
at the layer's mean depth (0.75 d_b below its top).

usage: run_split_bottom.py --build BUILD [--out DIR] [--reuse] [--omega W]
       [--fill-height H] [--steps N --start-step N]   (shorter runs)  [--rate-check OMEGA2]
Full version (results/): --rate-check 0.008, ~8 + 8 min of DPM and ~2 min of
continuum on this 2-core machine.
"""
import argparse
import csv
import math
import os
import subprocess
import sys
import time
import os
# This script regenerates its results into the same folders on purpose:
# granflow refuses a folder holding a finished run unless told so.
os.environ.setdefault("GRANFLOW_OVERWRITE", "1")

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", "..", ".."))
R_F = 0.85  # rough-particle radius (1.7 d_b / 2)


def run(cmd, log):
    t0 = time.time()
    with open(log, "w") as f:
        r = subprocess.run(cmd, stdout=f, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        sys.exit(f"failed ({r.returncode}): {' '.join(cmd)}; see {log}")
    return time.time() - t0


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


erf = np.vectorize(math.erf)


def erfinv(y):
    """Inverse error function by Newton's method on math.erf (no scipy needed)."""
    y = np.asarray(y, dtype=float)
    x = np.zeros_like(y)
    for _ in range(60):
        x -= (erf(x) - y) / (2 / math.sqrt(math.pi) * np.exp(-x * x))
    return x


# comparison.csv's column of each continuum model.
COLUMNS = {"mu(I)": "continuum_mu", "nonlocal (NGF)": "continuum_nonlocal",
           "mu(I) fitted": "continuum_mu_fitted", "nonlocal fitted": "continuum_nonlocal_fitted"}


def read_fitted_law(path):
    """{parameter: (value, ci95_low, ci95_high)} and "fit_angles" from a
    fitted_law.csv of run_validation.py."""
    rows = {r["parameter"]: r for r in read_csv(path)}
    out = {k: tuple(float(rows[k][c]) for c in ("value", "ci95_low", "ci95_high")) for k in ("mu_s", "dmu", "I0")}
    out["fit_angles"] = rows["fit_angles"]["value"]
    return out


def erf_fit(r, omega, band=0.05):
    """R_c, W of omega = 1/2 + 1/2 erf((r - R_c)/W), least squares in erfinv space."""
    r, omega = np.asarray(r), np.asarray(omega)
    keep = (omega > band) & (omega < 1 - band)
    if keep.sum() < 3:
        return math.nan, math.nan
    lam = erfinv(2 * omega[keep] - 1)
    a, b = np.polyfit(r[keep], lam, 1)  # lam = a r + b = (r - R_c)/W
    return -b / a, 1 / a


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", required=True)
    ap.add_argument("--out", default=os.path.join(HERE, "results"))
    ap.add_argument("--reuse", action="store_true", help="keep an existing DPM run in OUT/dpm")
    ap.add_argument("--omega", type=float, default=None, help="Cell/Angular velocity of both runs")
    ap.add_argument("--fill-height", type=float, default=None,
                    help="Cell/Fill height of the DPM wedge (the continuum takes the DPM's settled surface)")
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--start-step", type=int, default=None)
    ap.add_argument("--rate-check", type=float, default=None, metavar="OMEGA",
                    help="also run the DPM wedge at this Omega (same steps) into OUT/dpm_rate "
                         "and compare: omega(r)/Omega should not depend on Omega when slow")
    ap.add_argument("--fitted-law", default=None, metavar="CSV",
                    help="also the continuum with the mu(I) fitted on the DPM chute (fitted_law.csv "
                         "of benchmarks/validation/run_validation.py), local and nonlocal "
                         "(b = dmu/I0, the same A)")
    a = ap.parse_args()
    granflow = os.path.join(os.path.abspath(a.build), "granflow")
    out = os.path.abspath(a.out)
    os.makedirs(out, exist_ok=True)
    dpm_dir = os.path.join(out, "dpm")

    dpm_set = ["--set", "Output/Directory=" + dpm_dir]
    if a.omega:
        dpm_set += ["--set", f"Cell/Angular velocity={a.omega}"]
    if a.fill_height:
        dpm_set += ["--set", f"Cell/Fill height={a.fill_height}"]
    if a.steps:
        dpm_set += ["--set", f"Particles/Steps={a.steps}"]
    if a.start_step is not None:
        dpm_set += ["--set", f"Measurements/Start step={a.start_step}"]
    t_dpm = math.nan
    if not (a.reuse and os.path.exists(os.path.join(dpm_dir, "band_fit.csv"))):
        print("DPM wedge ...", flush=True)
        env_cmd = [granflow, os.path.join(ROOT, "scenes", "dpm_split_bottom.prm"),
                   "--set", "Output/Snapshot every=0"] + dpm_set  # no particle VTUs: timed, long runs
        t_dpm = run(env_cmd, os.path.join(out, "dpm.log"))
    params = {}
    with open(os.path.join(dpm_dir, "parameters.prm")) as f:
        section = []
        for line in f:
            s = line.split("#")[0].strip()
            if s.startswith("subsection"):
                section.append(s.split(None, 1)[1])
            elif s == "end":
                section.pop()
            elif s.startswith("set"):
                k, v = s[3:].split("=", 1)
                params["/".join(section + [k.strip()])] = v.strip()
    if math.isnan(t_dpm):
        for line in open(os.path.join(out, "dpm.log")) if os.path.exists(
                os.path.join(out, "dpm.log")) else []:
            if "s of stepping" in line:
                t_dpm = float(line.split(" s of stepping")[0].split(", ")[-1])
    fit_rows = {r["quantity"]: r for r in read_csv(os.path.join(dpm_dir, "band_fit.csv"))}
    surface = float(fit_rows["surface_height"]["value"])
    phi = float(fit_rows["packing_fraction"]["value"]) if "packing_fraction" in fit_rows else 0.6
    if not math.isfinite(phi):
        phi = 0.6
    R_i, R_s, R_o = (float(params["Cell/" + k]) for k in ("Inner radius", "Split radius",
                                                            "Outer radius"))
    # "Cell/Omega": the entry's name before granflow's renames (--reuse of an older run).
    omega_set = float(params.get("Cell/Angular velocity", params.get("Cell/Omega")))
    H_c = surface - R_F
    f_top = (H_c - 0.75) / H_c
    print(f"continuum: H = {H_c:.3f}, phi = {phi:.3f}, walls at {R_i + R_F}, {R_o - R_F}",
          flush=True)
    models = [("mu(I)", "continuum_wedge_cell.prm", "continuum", []),
              ("nonlocal (NGF)", "continuum_wedge_cell_nonlocal.prm", "continuum_nonlocal", [])]
    fitted = read_fitted_law(a.fitted_law) if a.fitted_law else None
    if fitted:
        # The "fitted rheology": the law fitted on the DPM chute's
        # base flows, in the local law and in the nonlocal one (its mu_s and
        # small-I slope b = dmu/I0; A stays the literature's).
        models += [("mu(I) fitted", "continuum_wedge_cell.prm", "continuum_fitted",
                    [f"Rheology/mu_I/{k}={fitted[k][0]!r}" for k in ("mu_s", "dmu", "I0")]),
                   ("nonlocal fitted", "continuum_wedge_cell_nonlocal.prm", "continuum_nonlocal_fitted",
                    [f"Rheology/nonlocal/mu_s={fitted['mu_s'][0]!r}",
                     f"Rheology/nonlocal/b={fitted['dmu'][0] / fitted['I0'][0]!r}"])]
    t_cont = {}
    for name, prm, sub, extra in models:
        print(f"continuum {name} ...", flush=True)
        t_cont[name] = run([granflow, os.path.join(HERE, prm)] + [x for e in extra for x in ("--set", e)] + [
                            "--set", f"Geometry/Fill height={H_c}",
                            "--set", f"Geometry/Inner radius={R_i + R_F}",
                            "--set", f"Geometry/Outer radius={R_o - R_F}",
                            "--set", f"Geometry/Split radius={R_s}",
                            "--set", f"Material/Solids fraction={phi}",
                            "--set", f"Driving/Angular velocity={omega_set}",
                            "--set", f"Output/Profile heights=0.5, {f_top:.6f}, 1",
                            "--set", "Output/Directory=" + os.path.join(out, sub)],
                           os.path.join(out, sub + ".log"))

    # DPM profiles.
    top = [r for r in read_csv(os.path.join(dpm_dir, "top_omega.csv"))
           if float(r["particles_per_sample"]) >= 1.0]
    r_top = np.array([float(r["r"]) for r in top])
    w_top = np.array([float(r["omega"]) for r in top])
    ci_top = np.array([float(r["ci95"]) if r["ci95"] not in ("", "nan") else np.nan for r in top])
    prof = read_csv(os.path.join(dpm_dir, "omega_profiles.csv"))
    z_mid = R_F + 0.5 * H_c
    zs = sorted({float(r["z"]) for r in prof})
    z_bin = min(zs, key=lambda z: abs(z - z_mid))
    mid = [r for r in prof if float(r["z"]) == z_bin and float(r["particles_per_sample"]) >= 1.0]
    r_mid = np.array([float(r["r"]) for r in mid])
    w_mid = np.array([float(r["omega"]) for r in mid])
    ci_mid = np.array([float(r["ci95"]) for r in mid])

    # Continuum profiles (z_over_H columns), per model.
    cont = {}
    for name, _, sub, _ in models:
        rows = read_csv(os.path.join(out, sub, "omega_profiles.csv"))
        cols = [k for k in rows[0] if k.startswith("omega_z")]
        col_top = min(cols, key=lambda k: abs(float(k[7:]) - f_top))
        col_mid = min(cols, key=lambda k: abs(float(k[7:]) - 0.5))
        rc = np.array([float(r["r"]) for r in rows])
        cont[name] = (rc, np.array([float(r[col_top]) for r in rows]),
                      np.array([float(r[col_mid]) for r in rows]), float(col_top[7:]))

    # Fits with intervals: parametric bootstrap within each bin's CI.
    rng = np.random.default_rng(1)

    def fit_ci(r, w, ci):
        c, wd = erf_fit(r, w)
        sd = np.where(np.isfinite(ci), ci / 1.96, 0.0)
        draws = [erf_fit(r, w + sd * rng.standard_normal(len(w))) for _ in range(400)]
        draws = np.array([d for d in draws if np.all(np.isfinite(d))])
        return c, 1.96 * draws[:, 0].std(ddof=1), wd, 1.96 * draws[:, 1].std(ddof=1)

    ft = fit_ci(r_top, w_top, ci_top)
    fm = fit_ci(r_mid, w_mid, ci_mid)
    noise_top = float(np.sqrt(np.nanmean((ci_top / 1.96) ** 2)))
    noise_mid = float(np.sqrt(np.nanmean((ci_mid / 1.96) ** 2)))
    res = {}
    for name, (rc, wc_top, wc_mid, _) in cont.items():
        res[name] = dict(
            top=erf_fit(rc, wc_top, 0.02), mid=erf_fit(rc, wc_mid, 0.02),
            rms_top=float(np.sqrt(np.mean((w_top - np.interp(r_top, rc, wc_top)) ** 2))),
            rms_mid=float(np.sqrt(np.mean((w_mid - np.interp(r_mid, rc, wc_mid)) ** 2))))

    with open(os.path.join(out, "comparison.csv"), "w") as f:
        f.write("layer,quantity,dpm,dpm_ci95," + ",".join(COLUMNS[n] for n in res) + "\n")
        for layer, fd in (("top", ft), ("mid", fm)):
            f.write(f"{layer},R_c,{fd[0]:.4f},{fd[1]:.4f}," +
                    ",".join(f"{v[layer][0]:.4f}" for v in res.values()) + "\n")
            f.write(f"{layer},W,{fd[2]:.4f},{fd[3]:.4f}," +
                    ",".join(f"{v[layer][1]:.4f}" for v in res.values()) + "\n")
            f.write(f"{layer},rms_omega_difference,,," +
                    ",".join(f"{v['rms_' + layer]:.4f}" for v in res.values()) + "\n")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.4), sharey=True)
    f_top_c = next(iter(cont.values()))[3]
    for k, (r, w, ci, fd, layer, title) in enumerate((
            (r_top, w_top, ci_top, ft, "top", f"top layer (continuum at z/H = {f_top_c:.2f})"),
            (r_mid, w_mid, ci_mid, fm, "mid",
             f"mid-depth (DPM bin z = {z_bin:.1f}, continuum z/H = 0.5)"))):
        ax[k].errorbar(r, w, yerr=ci, fmt="o", ms=4, capsize=2, color="k",
                       label=f"DPM wedge, W = {fd[2]:.2f} ± {fd[3]:.2f}")
        for name, (rc, wc_top, wc_mid, _) in cont.items():
            ax[k].plot(rc, wc_top if layer == "top" else wc_mid, "-",
                       label=f"continuum {name}, W = {res[name][layer][1]:.2f}")
        ax[k].axvline(R_s, color="grey", lw=0.5)
        ax[k].set_xlabel("r / d_b")
        ax[k].set_xlim(R_i, R_o)
        ax[k].set_title(title, fontsize=10)
        ax[k].legend(fontsize=8, loc="upper left")
    ax[0].set_ylabel("omega = u_theta / (Omega r)")
    fig.suptitle(f"split-bottom wedge, H/R_s = {H_c / R_s:.2f}, Omega = {omega_set}", fontsize=11)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "omega.png"), dpi=120)

    n_bulk = ""
    for line in open(os.path.join(out, "dpm.log")) if os.path.exists(os.path.join(out, "dpm.log")) else []:
        if "bulk particles" in line:
            n_bulk = line.split("; ")[1].split(",")[0]
    rate_line = ""
    if a.rate_check:
        rate_dir = os.path.join(out, "dpm_rate")
        if not (a.reuse and os.path.exists(os.path.join(rate_dir, "band_fit.csv"))):
            print(f"DPM wedge at Omega = {a.rate_check} ...", flush=True)
            same_steps = [x for pair in zip(dpm_set[::2], dpm_set[1::2])
                          if pair[1].startswith("Particles/") or pair[1].startswith("Measurements/")
                          for x in pair]
            run([granflow, os.path.join(ROOT, "scenes", "dpm_split_bottom.prm"),
                 "--set", "Output/Directory=" + rate_dir, "--set", f"Cell/Angular velocity={a.rate_check}",
                 "--set", "Output/Snapshot every=0"]
                + same_steps, os.path.join(out, "dpm_rate.log"))
        rt = [r for r in read_csv(os.path.join(rate_dir, "top_omega.csv"))
              if float(r["particles_per_sample"]) >= 1.0]
        rr_ = np.array([float(r["r"]) for r in rt])
        rw_ = np.array([float(r["omega"]) for r in rt])
        rci = np.array([float(r["ci95"]) for r in rt])
        fr = fit_ci(rr_, rw_, rci)
        common = np.intersect1d(rr_, r_top)
        d = np.interp(common, rr_, rw_) - np.interp(common, r_top, w_top)
        rfit = {r["quantity"]: r for r in read_csv(os.path.join(rate_dir, "band_fit.csv"))}
        # The nonlocal model at the same Omega (its slow-flow limit is rate
        # independent: does the DPM's change come from the rheology?).
        nl = os.path.join(out, "continuum_nonlocal_rate")
        run([granflow, os.path.join(HERE, "continuum_wedge_cell_nonlocal.prm"),
             "--set", f"Geometry/Fill height={H_c}",
             "--set", f"Geometry/Inner radius={R_i + R_F}",
             "--set", f"Geometry/Outer radius={R_o - R_F}",
             "--set", f"Material/Solids fraction={phi}",
             "--set", f"Driving/Angular velocity={a.rate_check}",
             "--set", f"Output/Profile heights=0.5, {f_top:.6f}, 1",
             "--set", "Output/Directory=" + nl], nl + ".log")
        nrows = read_csv(os.path.join(nl, "omega_profiles.csv"))
        ncol = min([k for k in nrows[0] if k.startswith("omega_z")],
                   key=lambda k: abs(float(k[7:]) - f_top))
        nfit = erf_fit(np.array([float(r["r"]) for r in nrows]),
                       np.array([float(r[ncol]) for r in nrows]), 0.02)
        def turned(prm_path):
            """Outer-wall turn (rad) at the start and end of the sampled window."""
            kv = {}
            for line in open(prm_path):
                t = line.split("#")[0].strip()
                if t.startswith("set"):
                    k, v = t[3:].split("=", 1)
                    kv[k.strip()] = v.strip()
            dt = float(kv["Time step"]) if float(kv["Time step"]) > 0 else \
                float(kv["Contact duration"]) / 50
            w = float(kv.get("Angular velocity", kv.get("Omega")))  # Omega: an older run
            return w * dt * float(kv["Start step"]), w * dt * float(kv["Steps"])
        t_main = turned(os.path.join(dpm_dir, "parameters.prm"))
        t_rate = turned(os.path.join(rate_dir, "parameters.prm"))
        rate_line = (f"Rate check: the same wedge at Omega = {a.rate_check}, sampled while the outer "
                     f"wall turned from {t_rate[0]:.2f} to {t_rate[1]:.2f} rad (the main run: "
                     f"{t_main[0]:.2f} to {t_main[1]:.2f} rad), gives at the top R_c = {fr[0]:.2f} ± {fr[1]:.2f}, W = {fr[2]:.2f} ± "
                     f"{fr[3]:.2f}; rms difference of omega(r) from the Omega = {omega_set} run "
                     f"{float(np.sqrt(np.mean(d ** 2))):.3f} (bed packing fraction "
                     f"{float(rfit['packing_fraction']['value']):.3f} measured there); the "
                     f"nonlocal model at that Omega: R_c = {nfit[0]:.2f}, W = {nfit[1]:.2f}.\n\n"
                     if "packing_fraction" in rfit else "")
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write("# Split-bottom wedge: DPM against the continuum\n\n")
        f.write(f"DPM: `granflow scenes/dpm_split_bottom.prm` ({params['Cell/Wedge angle']} deg "
                f"wedge, R_i = {R_i:g}, R_s = {R_s:g}, R_o = {R_o:g}, {n_bulk}, Omega = "
                f"{omega_set}, {params['Particles/Steps']} shear steps sampled from step "
                f"{params['Measurements/Start step']}). Settled surface z = {surface:.2f}, "
                f"bed packing fraction {phi:.3f}.\n\n")
        f.write(f"Continuum: `continuum_wedge_cell.prm` (axisymmetric, mu(I) of the DPM chute, "
                f"eps_hat 7e-3), walls at the rough layers' tops: r = {R_i + R_F:g} and "
                f"{R_o - R_F:g}, bottom z = {R_F}, H = {H_c:.2f} (H/R_s = {H_c / R_s:.3f}), "
                f"solid fraction {phi:.3f}.\n\n")
        if fitted:
            f.write(f"Fitted rheology ('fitted' columns; `--fitted-law {os.path.relpath(a.fitted_law, ROOT)}`): "
                    "the mu(I) fitted on the DPM chute's base flows (fit angles "
                    f"{fitted['fit_angles']} deg): " + ", ".join(
                        f"{k} = {fitted[k][0]:.4f} [{fitted[k][1]:.4f}, {fitted[k][2]:.4f}]"
                        for k in ("mu_s", "dmu", "I0")) +
                    f" (95 % bootstrap intervals), in mu(I) and in the nonlocal model (its mu_s, "
                    f"b = dmu/I0 = {fitted['dmu'][0] / fitted['I0'][0]:.3f}, the same A).\n\n")
        names = list(res)
        f.write("| layer | quantity | DPM (95 % CI) | " +
                " | ".join(f"{n} | {n} - DPM (/ W_DPM)" for n in names) + " |\n")
        f.write("|---|---|---|" + "---|---|" * len(names) + "\n")
        for layer, label, fd in (("top", "top", ft), ("mid", "mid-depth", fm)):
            for q, i_d, i_c in (("R_c", 0, 0), ("W", 2, 1)):
                f.write(f"| {label} | {q} | {fd[i_d]:.2f} ± {fd[i_d + 1]:.2f} | " + " | ".join(
                    f"{res[n][layer][i_c]:.2f} | {(res[n][layer][i_c] - fd[i_d]) / fd[2]:+.2f}"
                    for n in names) + " |\n")
        f.write("\nrms of omega_DPM - omega_continuum over the DPM bins (top, mid-depth): " +
                "; ".join(f"{n} {res[n]['rms_top']:.3f}, {res[n]['rms_mid']:.3f}" for n in names) +
                f" (the DPM bins' own standard errors: {noise_top:.3f}, {noise_mid:.3f}).\n\n")
        f.write(f"Run time on this 2-core machine: DPM {t_dpm:.0f} s of stepping; continuum " +
                ", ".join(f"{n} {t_cont[n]:.0f} s ({t_dpm / t_cont[n]:.0f}x faster)" for n in names) +
                ".\n\n")
        f.write(rate_line)
        f.write("![omega](omega.png)\n")
    print(open(os.path.join(out, "report.md")).read())


if __name__ == "__main__":
    main()
