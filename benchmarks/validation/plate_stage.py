"""Validation stage: the plate-driven shear cell of chapter 5 (docs/physics.md 4.4,
dissertation 5.3 and Appendix B) with the DPM (`set Scene = dpm_plate_shear`,
scenes/dpm_plate_shear.prm: 3D, 800 polydisperse spheres, Lx = 10, Ly = 5,
e = 0.1, t_c = 0.005, mu = 0.5), in two gravity directions:

  vertical   (g_x = 0): P0 = 10,  V = 2  (the shipped scene at twice its V),
  horizontal (g_z = 0): P0 = 100, V = 10 (a dense flow the walls can hold:
             the bulk weight per area, 16, must stay below ~(mu_2 - mu_s) P0).

Base flow: one trajectory in chained segments (checkpoint -> restart). The
scene accumulates its statistics, so each segment's profile and wall
stresses are the difference of consecutive cumulative outputs; the 95 %
intervals are Student t over the segment means (consecutive windows of one
trajectory: correlated, so too narrow rather than too wide).

Profiles (from the scene's outputs, no contact-stress coarse graining in the
scene): u_x(z) binned by centre height (bins of 0.5 d); shear rate gdot =
du/dz by a least-squares slope over +-1 d; the stresses from the exact mean
momentum balance of a steady layer: p(z) = P_top + (P_base - P_top) F(z) and
tau(z) = tau_top + (tau_base - tau_top) F(z), F(z) the fraction of the bulk
mass above z (from the binned particle counts), P and tau the measured wall
stresses; eta = tau/|gdot|, I = |gdot| d / sqrt(p/rho_p), mu = tau/p.

alpha = eta gdot'/(gdot eta') (5.3): with eta = tau/gdot, alpha = 1/(x - 1),
x = d ln tau / d ln gdot, measured as the least-squares slope of ln tau
against ln gdot over the bulk. Appendix B: alpha = -1 for g_x = 0 (tau
uniform, so x = 0), alpha = 1/((I/mu) dmu/dI - 1) for g_z = 0 (p uniform, so
x is the flow curve's log slope), evaluated with a fitted mu(I).

Lift (Fig. 5.6): tethered intruders (k_s = 400, D = 1, M = 1), one per run,
at z0 inside the flowing layer, in a cell of L_y = 7 with 1120 particles (the
base flow's particles per area; L_y = 5 admits only S < 2.3). z balance F_c,z + F_sp - F_gz = 0, so
F_L,z = F_gz - F_sp - F_b with F_b = <phi/phi_p> F_gz, the scene's radical
Voronoi samples (Eq. 2.5; Eq. 2.6 with c = -1.2 beside it), for g_x = 0 and
F_L,z = -F_sp for g_z = 0. Scaled lift c_Lz = -F_L,z / (phi B |gdot| deta/dz V_p) (docs/physics.md 5 sign
convention: positive means towards low viscosity); x: c_Lx/c_d =
-pi eta d_p lambda_x / (phi B gdot deta/dz V_p) (3D Stokes drag, A.5), the
base-flow fields taken at <z_p> from the base-flow run of the same
configuration.
"""
import math
import os
import shutil

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import optimize, stats

from vcommon import (RHO_P, ROOT, cached, ci95, fmt, log, mu_law, read_csv, run, run_scene,
                     size_scaling_line)

PLATE_MODES = {
    # medium: 60k settling + 100k shear spin-up + 6 x 50k sampled (30 time
    # units, 30 plate displacements of V t / H ~ 2-20 strain units); intruder
    # runs 400k shear steps averaged from 100k. ~35 s per run on one core.
    "medium": dict(settle=60000, spin=100000, segments=6, seg_steps=50000, intr_shear=400000,
                   intr_start=100000, S=[1.5, 2.0, 3.0], k=400.0),
    "full": dict(settle=60000, spin=200000, segments=20, seg_steps=100000, intr_shear=2000000,
                 intr_start=200000, S=[1.0, 1.5, 2.0, 2.4, 3.0], k=400.0),
}
CONFIGS = {
    "vertical": dict(angle=0.0, P0=10.0, V=2.0, z0=12.0, label="g_x = 0 (vertical gravity)"),
    "horizontal": dict(angle=90.0, P0=100.0, V=10.0, z0=8.0, label="g_z = 0 (gravity along the flow)"),
}
BASE_PARTICLES = 800  # scenes/dpm_plate_shear.prm's Particles/Number
# d_p + skin < L_y/2 (the scene's periodic-image limit): L_y = 7 with 1120
# particles (the base flow's 800 per 50 d^2) admits S = 3.
INTRUDER_CELL = dict(L_y=7, particles=1120)
BIN = 0.5
VORONOI = 1000  # shear steps between the intruders' Voronoi samples (as the chute's)
SCENE = os.path.join(ROOT, "scenes", "dpm_plate_shear.prm")


def _sets(cfg, extra):
    s = [f"Cell/Gravity angle={cfg['angle']}", f"Plates/Pressure={cfg['P0']}",
         f"Plates/Velocity={cfg['V']}", f"Measurements/Profile bin width={BIN}",
         "Output/Progress every=100000", "Output/Snapshot every=0"]  # no particle VTUs: timed runs
    return s + extra


def _cmd(args, sets):
    cmd = [os.path.join(args.build, "granflow"), SCENE]
    for s in sets:
        cmd += ["--set", s]
    return cmd


def scale_mode(pm, scale):
    pm = dict(pm)
    if scale != 1.0:
        for k in ("spin", "seg_steps", "intr_shear", "intr_start"):
            pm[k] = max(int(pm[k] * scale), 100)
        # Settling is not scaled (60k steps, ~1 s): a loose packing settled
        # too briefly blows up once sheared at P0 = 100, and after 30k steps
        # the plate of the vertical cell has not come down onto the bed (no
        # load: granflow refuses to report mu = tau / 0).
    return pm


# ------------------------------------------------------------------ DPM runs
def base_work(pm):
    """A base-flow run's particle-steps (settling, spin-up, the segments)."""
    return (pm["settle"] + pm["spin"] + pm["segments"] * pm["seg_steps"]) * BASE_PARTICLES


def intruder_work(pm):
    return (pm["settle"] + pm["intr_shear"]) * INTRUDER_CELL["particles"]


def run_base(args, pm, name, work):
    cfg = CONFIGS[name]
    d = os.path.join(work, f"plate_{name}")
    os.makedirs(d, exist_ok=True)

    def go():
        wall = 0.0
        ck = os.path.join(d, "checkpoint.bin")
        for k in range(pm["segments"]):
            steps = pm["spin"] + (k + 1) * pm["seg_steps"]
            extra = [f"Particles/Settling steps={pm['settle']}", f"Particles/Steps={steps}",
                     f"Measurements/Start step={pm['spin']}", "Checkpoint/Every=1000000000",
                     # The contact-stress CG of each segment (a restart averages anew).
                     "Coarse graining/Enable=true", f"Coarse graining/Start step={pm['spin']}",
                     "Coarse graining/Spacing=0.25", f"Output/Directory={d}"]
            if k > 0:
                extra.append(f"Particles/Restart from={ck}")
            wall += run(_cmd(args, _sets(cfg, extra)), ROOT, os.path.join(d, f"seg{k}.log"), nice=args.nice)
            shutil.copy(os.path.join(d, "profile.csv"), os.path.join(d, f"seg{k}_profile.csv"))
            shutil.copy(os.path.join(d, "summary.csv"), os.path.join(d, f"seg{k}_summary.csv"))
            shutil.copy(os.path.join(d, "cg_profile.csv"), os.path.join(d, f"seg{k}_cg_profile.csv"))
            log(f"  plate {name}: segment {k + 1}/{pm['segments']} done ({wall:.0f} s)")
        if not args.keep and os.path.exists(ck):
            os.remove(ck)
        return wall

    wall = cached(args, os.path.join(d, "wall_seconds.txt"), go, units=base_work(pm))
    return dict(name=name, dir=d, wall=wall, segments=pm["segments"], pm=pm)


def run_intruder(args, pm, name, S, work):
    cfg = CONFIGS[name]
    d = os.path.join(work, f"plate_{name}_S{S:g}".replace(".", "p"))
    os.makedirs(d, exist_ok=True)
    spec = f"S={S},D=1,M=1,mode=tethered,k={pm['k']},z={cfg['z0']}"
    extra = [f"Particles/Settling steps={pm['settle']}", f"Particles/Steps={pm['intr_shear']}",
             f"Measurements/Start step={pm['intr_start']}", f"Intruders/Intruders={spec}",
             f"Cell/Length y={INTRUDER_CELL['L_y']}", f"Particles/Number={INTRUDER_CELL['particles']}",
             f"Measurements/Voronoi interval={VORONOI}",
             "Checkpoint/Every=0", f"Output/Directory={d}"]
    wall = cached(args, os.path.join(d, "wall_seconds.txt"),
                  lambda: run(_cmd(args, _sets(cfg, extra)), ROOT, os.path.join(d, "log.txt"), nice=args.nice),
                  units=intruder_work(pm))
    log(f"  plate {name} intruder S = {S:g} done ({wall:.0f} s)")
    return dict(name=name, S=S, dir=d, wall=wall, spec=spec, pm=pm)


# ------------------------------------------------------------------ analysis
def _summary(path):
    c = read_csv(path)
    return {q: (float(m) if m != "" else float("nan"), float(n) if n != "" else 0.0)
            for q, m, n in zip(c["quantity"], _col(c, "mean"), _col(c, "n_samples"))}


def _col(c, k):
    v = c[k]
    return [str(x) if not isinstance(x, str) else x for x in v]


def _segment_values(d, nseg):
    """Per-segment profiles and wall stresses from the cumulative outputs."""
    profs, sums = [], []
    for k in range(nseg):
        profs.append(read_csv(os.path.join(d, f"seg{k}_profile.csv")))
        sums.append(_summary(os.path.join(d, f"seg{k}_summary.csv")))
    nb = min(len(p["z"]) for p in profs)
    z = profs[0]["z"][:nb]
    segs = []
    prev = None
    for p, s in zip(profs, sums):
        cnt_u = p["n_samples"][:nb]
        sum_u = p["u_x"][:nb] * cnt_u
        N = s["P_top"][1]
        sum_c = p["particles_per_sample"][:nb] * N
        tot = {q: s[q][0] * s[q][1] for q in ("P_top", "P_base", "tau_top", "tau_base", "plate_z")}
        n_q = {q: s[q][1] for q in tot}
        cur = dict(cnt_u=cnt_u, sum_u=sum_u, N=N, sum_c=sum_c, tot=tot, n_q=n_q)
        if prev is None:
            seg = dict(u=sum_u / np.maximum(cnt_u, 1), counts=sum_c / N,
                       **{q: tot[q] / n_q[q] for q in tot})
        else:
            dc = np.maximum(cnt_u - prev["cnt_u"], 1)
            seg = dict(u=(sum_u - prev["sum_u"]) / dc, counts=(sum_c - prev["sum_c"]) / (N - prev["N"]),
                       **{q: (tot[q] - prev["tot"][q]) / (n_q[q] - prev["n_q"][q]) for q in tot})
        segs.append(seg)
        prev = cur
    last = sums[-1]
    meta = dict(P0=last["P0"][0], V=last["V"][0], area=last["area"][0], bulk_mass=last["bulk_mass"][0],
                n_bulk=last["n_bulk"][0])
    return z, segs, meta


def _fields(z, seg, meta):
    """Momentum-balance stresses and the derived fields of one segment."""
    c = np.clip(seg["counts"], 0, None)
    above = np.cumsum(c[::-1])[::-1] - 0.5 * c  # bins above the centre + half of this one
    F = above / max(c.sum(), 1e-12)
    p = seg["P_top"] + (seg["P_base"] - seg["P_top"]) * F
    tau = seg["tau_top"] + (seg["tau_base"] - seg["tau_top"]) * F
    u = seg["u"]
    gdot = np.full_like(u, np.nan)
    for k in range(len(z)):
        sel = np.abs(z - z[k]) <= 1.0 + 1e-9
        if sel.sum() >= 3:
            gdot[k] = np.polyfit(z[sel], u[sel], 1)[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        ag = np.abs(gdot)
        eta = np.abs(tau) / ag
        I = ag / np.sqrt(p / RHO_P)
        mu = np.abs(tau) / p
        m_mean = meta["bulk_mass"] / meta["n_bulk"]
        phi = c * (m_mean / RHO_P) / (meta["area"] * BIN)
    return dict(p=p, tau=tau, u=u, gdot=gdot, eta=eta, I=I, mu=mu, phi=phi, H=seg["plate_z"])


def _slope(x, y):
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3:
        return float("nan")
    return float(np.polyfit(x[ok], y[ok], 1)[0])


def bulk_mask(z, f):
    # 2.5 d from both walls (the layering over the rough monolayers) and
    # flowing (I > 0.005: below it the creeping tail of the g_x = 0 cell,
    # where gdot is at the noise of the binned velocity).
    return (z > 2.5) & (z < f["H"] - 2.5) & (f["I"] > 0.005)


def analyse_base(b):
    z, segs, meta = _segment_values(b["dir"], b["segments"])
    fs = [_fields(z, s, meta) for s in segs]
    per = {k: [] for k in ("x", "alpha", "dlngdot", "dlneta", "tau_top", "tau_base", "P_top", "P_base", "H")}
    for f, s in zip(fs, segs):
        m = bulk_mask(z, f)
        x = _slope(np.log(np.abs(f["gdot"][m])), np.log(np.abs(f["tau"][m])))
        per["x"].append(x)
        per["alpha"].append(1.0 / (x - 1.0))
        per["dlngdot"].append(_slope(z[m], np.log(np.abs(f["gdot"][m]))))
        per["dlneta"].append(_slope(z[m], np.log(f["eta"][m])))
        for q in ("tau_top", "tau_base", "P_top", "P_base"):
            per[q].append(s[q])
        per["H"].append(f["H"])
    n = len(fs)
    tq = stats.t.ppf(0.975, n - 1)
    prof = {}
    for k in ("u", "gdot", "p", "tau", "eta", "I", "mu", "phi"):
        a = np.array([f[k] for f in fs])
        prof[k] = (np.nanmean(a, axis=0), tq * np.nanstd(a, axis=0, ddof=1) / math.sqrt(n))
    ci = {k: ci95(v) for k, v in per.items()}
    # alpha's interval: x's mapped through the monotone 1/(x - 1) (x < 1).
    xm, xc = ci["x"]
    lo, hi = sorted((1.0 / (xm - xc - 1.0), 1.0 / (xm + xc - 1.0))) if xm + xc < 1 else (float("-inf"), float("nan"))
    fm = dict(H=ci["H"][0], I=prof["I"][0])
    res = dict(name=b["name"], cfg=CONFIGS[b["name"]], z=z, prof=prof, ci=ci, n=n, meta=meta,
               alpha=(1.0 / (xm - 1.0), lo, hi), bulk=bulk_mask(z, dict(fm, **{"I": prof["I"][0]})),
               wall=b["wall"], pm=b["pm"], segs_fields=fs)
    res["cg"] = _cg_against_balance(b["dir"], z, fs, res["bulk"])
    return res


def _cg_against_balance(d, z, fs, bulk):
    """The segments' contact-stress CG (cg_profile.csv, kinetic + contact
    stress, Heaviside w = d/2) on the bulk bins against the exact steady
    balance of the same segment: -sigma_zz / p_balance and sigma_xz /
    tau_balance (1 in steady state: a test of the CG and of steadiness),
    alpha_zz = 1 - p/(-sigma_zz) (p = -tr sigma/3; the normal-stress
    difference the balance cannot see) and the CG phi against the counted
    one. None for runs without CG profiles."""
    paths = [os.path.join(d, f"seg{k}_cg_profile.csv") for k in range(len(fs))]
    if not all(os.path.exists(p) for p in paths):
        return None
    per = {k: [] for k in ("szz", "sxz", "alpha", "phi")}
    for path, f in zip(paths, fs):
        c = read_csv(path)
        at = {k: np.interp(z, c["z"], c[k]) for k in ("s_zz", "s_xz", "p", "phi")}
        m = bulk & np.isfinite(f["p"]) & np.isfinite(f["tau"])
        per["szz"].append(float(np.mean(-at["s_zz"][m] / f["p"][m])))
        per["sxz"].append(float(np.mean(np.abs(at["s_xz"][m]) / np.abs(f["tau"][m]))))
        per["alpha"].append(float(np.mean(1.0 - at["p"][m] / -at["s_zz"][m])))
        per["phi"].append(float(np.mean(at["phi"][m] / f["phi"][m])))
    return {k: ci95(v) for k, v in per.items()}


def fit_plate_law(res):
    """mu(I) least squares on the bulk (I, mu) points of one configuration
    (the fit set; the other configuration is the check)."""
    m = res["bulk"]
    I, mu = res["prof"]["I"][0][m], res["prof"]["mu"][0][m]
    # I >= 0.01 only: below it (the creeping tail of the g_x = 0 cell) the
    # local law does not hold (mu falls below any mu_s: nonlocal creep, the
    # reason for the nonlocal model of chapter 6), and a local fit through
    # those points is no local law.
    ok = np.isfinite(I) & np.isfinite(mu) & (I >= 0.01)
    I, mu = I[ok], mu[ok]
    r = optimize.least_squares(lambda q: mu_law(I, *q) - mu, [0.35, 0.3, 0.3],
                               bounds=([0.0, 0.0, 1e-4], [2.0, 2.0, 10.0]), max_nfev=4000)
    return dict(mu_s=float(r.x[0]), dmu=float(r.x[1]), I0=float(r.x[2]),
                rms=float(np.sqrt(np.mean(r.fun ** 2))), n=int(len(I)), I_range=(float(I.min()), float(I.max())))


def alpha_b16(I, law):
    mu = mu_law(I, law["mu_s"], law["dmu"], law["I0"])
    dmu = law["dmu"] * law["I0"] / (law["I0"] + I) ** 2
    return 1.0 / (I / mu * dmu - 1.0)


def analyse_intruder(it, base):
    c = read_csv(os.path.join(it["dir"], "intruders.csv"))
    q = {}
    for quant, m, ci in zip(c["quantity"], c["mean"], c["ci95"]):
        q[quant] = (float(m), float(ci) if str(ci) not in ("", "nan") else float("nan"))
    S = it["S"]
    zp = q["z"][0]
    z = base["z"]
    pr = base["prof"]
    gd = float(np.interp(zp, z, pr["gdot"][0]))
    eta = float(np.interp(zp, z, pr["eta"][0]))
    sel = np.abs(z - zp) <= 1.5 + 1e-9
    dlneta = _slope(z[sel], np.log(pr["eta"][0][sel]))
    deta = eta * dlneta
    phi = float(np.mean(pr["phi"][0][(z > 2.5) & (z < base["ci"]["H"][0] - 2.5)]))
    phiB_eq26 = phi / ((phi - 1.0) * S ** -1.2 + 1.0)
    # The intruder's own Voronoi buoyancy where the run sampled it (runs of
    # an earlier scene without it: Eq. 2.6).
    measured = "F_b_over_weight" in q
    phiB, phiB_c = q["F_b_over_weight"] if measured else (phiB_eq26, 0.0)
    Vp = math.pi * S ** 3 / 6.0
    Fgz = q["F_gz"][0]
    Fsp, Fsp_c = q["F_sp"]
    if base["name"] == "vertical":
        FL, FL_c = Fgz - Fsp - phiB * Fgz, math.hypot(Fsp_c, phiB_c * Fgz)
    else:
        FL, FL_c = -Fsp, Fsp_c
    X = phiB * abs(gd) * deta * Vp
    lam, lam_c = q["lag_x"]
    Y = phiB * gd * deta * Vp
    return dict(S=S, name=base["name"], z=q["z"], z0=CONFIGS[base["name"]]["z0"], Fsp=q["F_sp"], Fgz=Fgz,
                FL=(FL, FL_c), gdot=gd, eta=eta, deta=deta, phi=phi, phiB=phiB, X=X,
                phiB_ci=phiB_c, voronoi=measured, phiB_eq26=phiB_eq26,
                phi_p=q.get("phi_p"), phi_voronoi=q.get("phi_bulk"),
                cLz=(-FL / X, abs(FL_c / X)), scaled_noB=(-FL / (X / phiB), abs(FL_c / (X / phiB))),
                lag=(lam, lam_c),
                # x balance lift = drag only without gravity along x (g_x = 0).
                cLx_over_cd=((-math.pi * eta * S * lam / Y, abs(math.pi * eta * S * lam_c / Y))
                             if base["name"] == "vertical" else (float("nan"), float("nan"))),
                wall=it["wall"])


def _size_scaling(ints):
    """F_L,z = A S^n per configuration (vcommon.size_scaling_line)."""
    L = []
    for name in CONFIGS:
        rs = sorted((r for r in ints if r["name"] == name), key=lambda r: r["S"])
        if len(rs) >= 3:
            L.append(size_scaling_line(f"F_L,z, {CONFIGS[name]['label']}", [r["S"] for r in rs],
                                       [r["FL"][0] for r in rs], [r["FL"][1] for r in rs]))
    return L + [""] if L else L


# ------------------------------------------------------------------ model
def run_model(args, work, bases, ints, plate_law, c_L):
    """The intruder stage on the Appendix-B closed form of each configuration
    (`granflow scenes/plane_shear_intruders.prm`: the plate law fitted on the
    vertical run, the DPM's H, P0, V, g and bulk phi), tethered at the DPM's
    z0 with its k_s, Voronoi buoyancy c = -1.2, the viscosity-gradient lift
    with the chute-fitted c_L. Returns {(name, S): row} with the model's lift
    F_L,z at its tether equilibrium and the base-flow fields there."""
    out = {}
    for name, b in bases.items():
        cfg = CONFIGS[name]
        Ss = sorted(r["S"] for r in ints if r["name"] == name)
        if not Ss:
            continue
        pm = b["pm"]
        d = os.path.join(work, f"plate_model_{name}")
        phi = float(np.nanmean(b["prof"]["phi"][0][b["bulk"]]))
        spec = "; ".join(f"S={S:g}, D=1, z={cfg['z0']:g}, mode=tethered, k={pm['k']:g}" for S in Ss)
        gravity = (["Plane shear/Gravity direction=vertical", "Plane shear/Gravity=1"] if cfg["angle"] == 0.0
                   else ["Plane shear/Gravity direction=horizontal", "Plane shear/Along-flow gravity=1"])
        sets = gravity + [f"Plane shear/Gap={b['ci']['H'][0]}", f"Plane shear/Plate pressure={cfg['P0']}",
                          f"Plane shear/Plate velocity={cfg['V']}", f"Material/Solids fraction={phi}",
                          f"Material/Particle density={RHO_P}", f"Material/mu_s={plate_law['mu_s']}",
                          f"Material/dmu={plate_law['dmu']}", f"Material/I0={plate_law['I0']}",
                          f"Intruders/Intruders={spec}", "Force model/Model=dissertation",
                          "Force model/Dissertation/Buoyancy=voronoi",
                          "Force model/Dissertation/Voronoi exponent=-1.2",
                          "Force model/Dissertation/Lift=viscosity_gradient",
                          f"Force model/Dissertation/c_Lx={c_L}", f"Force model/Dissertation/c_Lz={c_L}",
                          "Integrator/End time=50", "Output/Paths=false"]
        wall = run_scene(args, "plane_shear_intruders", sets, d)
        tr = read_csv(os.path.join(d, "intruders.csv"))
        for k, S in enumerate(Ss):
            sel = np.where(tr["id"] == k)[0]
            j = sel[-1]  # the last row: the tether equilibrium
            out[(name, S)] = dict(z=float(tr["z"][j]), FL=float(tr["F_viscosity_lift_z"][j]),
                                  gdot=float(tr["gdot"][j]), eta=float(tr["eta"][j]),
                                  deta=float(tr["deta_dz"][j]), wall=wall, c_L=c_L)
    return out


# ------------------------------------------------------------------ report
def report(out, bases, ints, chute_law, plate_law, fit_name, models=None, chute_lift=None):
    L = ["## 6. Plate-driven shear (chapter 5): profiles, alpha (Appendix B), lift (Fig. 5.6)\n"]
    pm = next(iter(bases.values()))["pm"]
    L.append("DPM: `granflow scenes/dpm_plate_shear.prm` (3D, 800 spheres of d in [0.8, 1.2], "
             "Lx = 10, Ly = 5, e = 0.1, t_c = 0.005, mu = 0.5, dt = t_c/50), "
             f"{pm['settle']} settling steps, {pm['spin']} shear steps of spin-up (not averaged), "
             f"then {pm['segments']} segments of {pm['seg_steps']} steps (checkpoint -> restart; "
             "intervals: Student t over the segment means). Vertical gravity: P0 = 10, V = 2; "
             "gravity along the flow: P0 = 100, V = 10 (g = 1 both). p(z) and tau(z) here are the "
             "exact steady momentum balance (wall stress + the weight of the bulk above z, from the "
             "particle counts per bin), eta = tau/|gdot|, I = |gdot| d/sqrt(p/rho_p); the scene's "
             "contact-stress CG of each segment (below) tests them. Bulk: 2.5 d from both walls "
             "and I > 0.005.\n")
    L.append("| configuration | H | phi (bulk) | I (bulk range) | P_top | P_base | tau_top | tau_base | "
             "d ln gdot/dz (bulk) | d ln eta/dz (bulk) | x = d ln tau/d ln gdot | alpha measured | "
             "alpha App. B | DPM wall |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, b in bases.items():
        c = b["ci"]
        Ib = b["prof"]["I"][0][b["bulk"]]
        if name == "vertical":
            pred = "-1 (exact: tau uniform)"
        else:
            pred = (f"{np.mean(alpha_b16(Ib, chute_law)):.2f} (chute law), "
                    f"{np.mean(alpha_b16(Ib, plate_law)):.2f} (plate law, fit on {fit_name})")
        a, lo, hi = b["alpha"]
        phib = float(np.nanmean(b["prof"]["phi"][0][b["bulk"]]))
        L.append(f"| {b['cfg']['label']} | {fmt(*c['H'])} | {phib:.3f} | {np.nanmin(Ib):.3f}-{np.nanmax(Ib):.3f} | "
                 f"{fmt(*c['P_top'])} | {fmt(*c['P_base'])} | "
                 f"{fmt(*c['tau_top'])} | {fmt(*c['tau_base'])} | {fmt(*c['dlngdot'], 3)} | "
                 f"{fmt(*c['dlneta'], 3)} | {fmt(*c['x'], 3)} | {a:.3f} [{lo:.3f}, {hi:.3f}] | {pred} | "
                 f"{b['wall']:.0f} s |")
    L.append("")
    if all(b["cg"] for b in bases.values()):
        L.append("Contact-stress CG (`Coarse graining/Enable`, Heaviside w = d/2, kinetic + contact "
                 "stress, each segment its own average) against the momentum balance over the bulk "
                 "bins, segment means with 95 % intervals: 1 in steady state for the first two; "
                 "alpha_zz = 1 - p/(-sigma_zz) is the normal-stress anisotropy (p = -tr sigma/3) that "
                 "the balance alone cannot see, and which the continuum's p = -sigma_zz ignores.\n")
        L.append("| configuration | -sigma_zz CG / p balance | sigma_xz CG / tau balance | alpha_zz (CG) | "
                 "phi CG / phi counted |")
        L.append("|---|---|---|---|---|")
        for name, b in bases.items():
            g = b["cg"]
            L.append(f"| {b['cfg']['label']} | {fmt(*g['szz'], 3)} | {fmt(*g['sxz'], 3)} | "
                     f"{fmt(*g['alpha'], 3)} | {fmt(*g['phi'], 3)} |")
        L.append("")
    L.append(f"Plate mu(I) fitted on the {fit_name} run's bulk points ({plate_law['n']} bins, I in "
             f"[{plate_law['I_range'][0]:.3f}, {plate_law['I_range'][1]:.3f}]): mu_s = {plate_law['mu_s']:.4f}, "
             f"dmu = {plate_law['dmu']:.4f}, I0 = {plate_law['I0']:.4f} (rms {plate_law['rms']:.3g}); "
             f"chute law (section 1): mu_s = {chute_law['mu_s']:.4f}, dmu = {chute_law['dmu']:.4f}, "
             f"I0 = {chute_law['I0']:.4f}. The other configuration is the check set for alpha.\n")
    L.append("mu(I) of the DPM bulk bins against the two laws (mean and rms of mu_DPM - mu_law(I_DPM); "
             f"the {fit_name} run is the plate law's fit set, the other its check):\n")
    L.append("| configuration | bins | vs chute law: mean, rms | vs plate law: mean, rms |")
    L.append("|---|---|---|---|")
    for name, b in bases.items():
        m = b["bulk"] & (b["prof"]["I"][0] >= 0.01)
        I, mu = b["prof"]["I"][0][m], b["prof"]["mu"][0][m]
        cells = []
        for lw in (chute_law, plate_law):
            dev = mu - mu_law(I, lw["mu_s"], lw["dmu"], lw["I0"])
            cells.append(f"{np.mean(dev):+.4f}, {np.sqrt(np.mean(dev ** 2)):.4f}")
        role = "fit" if name == fit_name else "check"
        L.append(f"| {b['cfg']['label']} ({role}) | {int(m.sum())} | {cells[0]} | {cells[1]} |")
    L.append("")
    L.append("Signs (Fig. 5.4): vertical gravity: gdot grows towards the plate (d ln gdot/dz > 0) "
             "and eta falls (d ln eta/dz < 0); along-flow gravity: the reverse. alpha = 1/(x - 1) "
             "with x the measured log slope of tau against gdot over the bulk; for g_x = 0 x "
             "measures the residual tau gradient (tau_base - tau_top, zero in steady state), so "
             "alpha = -1 there is the momentum balance, not a rheology test; for g_z = 0 it is the "
             "flow curve's own log slope, and B.16 with a fitted law is a real check.\n")
    plot_profiles(out, bases, chute_law, plate_law)
    L.append("![plate profiles](plate_profiles.png)\n")
    L.append("### Tethered intruders in the plate cell (Fig. 5.6)\n")
    L.append(f"One intruder per run (D = 1, M = 1, k_s = {pm['k']:g}; L_y = 7, 1120 particles: "
             f"the same particles per area as the base flow, room for S = 3), {pm['settle']} settling + "
             f"{pm['intr_shear']} shear steps averaged from shear step {pm['intr_start']}; batch-means "
             "intervals of the scene. Base-flow fields (gdot, eta, deta/dz over +-1.5 d, phi) from "
             "the base-flow run of the same configuration at <z_p>; phi B = <phi/phi_p> F_b/F_gz, "
             f"the intruder's radical-Voronoi samples every {VORONOI} steps (Eq. 2.5; Eq. 2.6 with "
             "c = -1.2 and the CG phi beside it). c_Lz = -F_L,z/(phi B |gdot| deta/dz V_p) "
             "(positive: towards low viscosity, docs/physics.md 5); Fig. 5.6a plots F_L/(gdot deta/dz V_p) "
             "(column 'scaled, no B'; ~1 at large S there, for 2D disks). c_Lx/c_d = "
             "-pi eta d_p lambda_x/(phi B gdot deta/dz V_p) (3D Stokes drag; Fig. 5.6b is this "
             "collapse for 2D), for g_x = 0 only (with gravity along x the x balance also holds "
             "the intruder's weight minus its buoyancy).\n")
    L.append("| configuration | S | z0 | <z_p> | phi_p (Voronoi) | phi (Voronoi) | phi B (Voronoi) | "
             "phi B (Eq. 2.6) | F_sp | F_gz | F_L,z | gdot | eta | deta/dz | "
             "c_Lz | scaled, no B | lag lambda_x | c_Lx/c_d | DPM wall |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in sorted(ints, key=lambda r: (r["name"], r["S"])):
        vor = (f"{fmt(*r['phi_p'], 3)} | {fmt(*r['phi_voronoi'], 3)} | {fmt(r['phiB'], r['phiB_ci'], 3)}"
               if r["voronoi"] else "- | - | -")
        L.append(f"| {CONFIGS[r['name']]['label']} | {r['S']:g} | {r['z0']:g} | {fmt(*r['z'])} | {vor} | "
                 f"{r['phiB_eq26']:.3f} | "
                 f"{fmt(*r['Fsp'], 3)} | {r['Fgz']:.3g} | {fmt(*r['FL'], 3)} | {r['gdot']:.3f} | "
                 f"{r['eta']:.1f} | {r['deta']:.2f} | {fmt(*r['cLz'], 3)} | {fmt(*r['scaled_noB'], 3)} | "
                 f"{fmt(*r['lag'], 3)} | {fmt(*r['cLx_over_cd'], 3)} | {r['wall']:.0f} s |")
    L.append("")
    L += _size_scaling(ints)
    if chute_lift:
        L += _chute_lift_lines(ints, chute_lift)
    plot_lift(out, ints, chute_lift)
    L.append("![plate lift](plate_lift.png)\n")
    if models:
        L += _model_section(ints, models, plate_law)
    return L


def _chute_lift_lines(ints, chute_lift):
    """One c_L(S) for both cells? The plate's measured c_Lz at each S against
    the chute's two fitted forms (chute_lift: {"constant": (c, ci),
    "of_S": (C, ci)} for c_L = c and c_L = C (1 - 1/S)), in units of the
    combined 95 % half-width."""
    (c0, c0_ci), (cs, cs_ci) = chute_lift["constant"], chute_lift["of_S"]
    L = ["One c_L(S) for the chute and the plate cell? The plate's c_Lz against the chute's two fitted "
         f"forms (section 2: constant c_L = {c0:.2f} ± {c0_ci:.2f}; c_L = C (1 - 1/S), C = {cs:.2f} ± {cs_ci:.2f}); "
         "(plate - chute) over the combined 95 % half-width:\n",
         "| configuration | S | c_Lz plate | constant c_L (chute) | (plate - chute)/CI | C (1 - 1/S) (chute) | "
         "(plate - chute)/CI |", "|---|---|---|---|---|---|---|"]
    worst = {"constant": 0.0, "of_S": 0.0}
    for r in sorted(ints, key=lambda r: (r["name"], r["S"])):
        m, c = r["cLz"]
        f = 1.0 - 1.0 / r["S"]
        z0 = (m - c0) / math.hypot(c, c0_ci)
        z1 = (m - cs * f) / math.hypot(c, cs_ci * f)
        worst["constant"], worst["of_S"] = max(worst["constant"], abs(z0)), max(worst["of_S"], abs(z1))
        L.append(f"| {CONFIGS[r['name']]['label']} | {r['S']:g} | {fmt(m, c, 3)} | {c0:.2f} | {z0:+.2f} | "
                 f"{cs * f:.2f} | {z1:+.2f} |")
    L.append("")
    L.append(f"- Largest |(plate - chute)/CI|: {worst['constant']:.2f} (constant c_L), {worst['of_S']:.2f} "
             "(C (1 - 1/S)); above 1, that form does not serve both cells.\n")
    return L


def _model_section(ints, models, plate_law):
    """The intruder stage on the closed-form plate flow against the DPM:
    the base-flow fields at the intruder and the lift with the chute's c_L."""
    c_L = next(iter(models.values()))["c_L"]
    L = ["### The intruder stage on the closed-form plate flow\n",
         "`granflow scenes/plane_shear_intruders.prm` on the Appendix-B solution of each configuration "
         f"(the plate law above: mu_s = {plate_law['mu_s']:.4f}, dmu = {plate_law['dmu']:.4f}, "
         f"I0 = {plate_law['I0']:.4f}; the DPM's H, P0, V, g and bulk phi), the same S, z0 and k_s, "
         f"Voronoi buoyancy c = -1.2, the viscosity-gradient lift with the chute-fitted c_L = {c_L:.3g} "
         "(section 2): the whole chain that a user of the hybrid solver would run, fields and forces "
         "predicted; from the DPM only the plate law (fitted on the vertical base-flow run), phi and "
         "the cell's settings. "
         "'model/DPM' columns are ratios; the DPM F_L,z carries its 95 % interval.\n",
         "| configuration | S | gdot DPM / model | eta DPM / model | deta/dz DPM / model | F_L,z DPM | "
         "F_L,z model | model/DPM | = fields (gdot deta/dz, model/DPM) | x c_L (chute c_L / c_Lz DPM) | "
         "x phi B (Eq. 2.6 / DPM) |",
         "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(ints, key=lambda r: (r["name"], r["S"])):
        m = models.get((r["name"], r["S"]))
        if m is None:
            continue
        ratio = m["FL"] / r["FL"][0] if r["FL"][0] != 0 else float("nan")
        L.append(f"| {CONFIGS[r['name']]['label']} | {r['S']:g} | {r['gdot']:.3f} / {abs(m['gdot']):.3f} | "
                 f"{r['eta']:.1f} / {m['eta']:.1f} | {r['deta']:.2f} / {m['deta']:.2f} | {fmt(*r['FL'], 3)} | "
                 f"{m['FL']:.3g} | {ratio:.2f} | {abs(m['gdot'] * m['deta'] / (r['gdot'] * r['deta'])):.2f} | "
                 f"{c_L / r['cLz'][0]:.2f} (c_Lz = {fmt(*r['cLz'], 3)}) | {r['phiB_eq26'] / r['phiB']:.2f} |")
    L.append("")
    rows = [(r, models[(r["name"], r["S"])]) for r in ints if (r["name"], r["S"]) in models]
    same_sign = sum(1 for r, m in rows if m["FL"] * r["FL"][0] > 0)
    within = sum(1 for r, m in rows if abs(m["FL"] - r["FL"][0]) <= r["FL"][1])
    allr = [m["FL"] / r["FL"][0] for r, m in rows if r["FL"][0] != 0]
    L.append(f"- Direction: the model's lift has the DPM's sign for {same_sign} of {len(rows)} intruders.")
    if allr:
        L.append(f"- Size with the chute's c_L: model/DPM = {min(allr):.2f} ... {max(allr):.2f}; the model is "
                 f"within the DPM's 95 % interval for {within} of {len(rows)}. The chute-calibrated c_L "
                 "transfers to the plate cell only where that holds; the column 'x c_L' holds the c_L the "
                 "plate itself asks for, with the DPM's fields.")
    L.append("- The ratio splits into a base-flow factor (the closed form's gdot deta/dz at z0 over the "
             "DPM's), a coefficient factor (the chute's c_L over the c_Lz this cell asks for with the "
             "DPM's own fields) and a buoyancy factor (the model's phi B, Eq. 2.6, over the DPM's "
             "Voronoi one; 1 where the run has no Voronoi samples); V_p is the same on both sides. "
             "Where the closed form's gdot "
             "at z0 is lower and its eta higher than the DPM's (columns 3-4), their product, which sets "
             "the lift, differs less (column 9). With vertical gravity the local law puts the shear "
             "right under the plate, where tau/p approaches mu_s + dmu and I diverges.")
    # Cost: one model run per configuration holds all of its intruders (the
    # plate law it needs came from the vertical base-flow run, which both
    # sides share).
    for name in sorted({r["name"] for r, _ in rows}):
        dpm = [r["wall"] for r, _ in rows if r["name"] == name]
        mw = next(m["wall"] for r, m in rows if r["name"] == name)
        L.append(f"- Cost, {CONFIGS[name]['label']}: the intruder stage took {mw:.1f} s for its {len(dpm)} "
                 f"intruders, the DPM {sum(dpm):.0f} s: {sum(dpm) / mw:.0f}x faster, at the model/DPM above.")
    L.append("")
    return L


def plot_profiles(out, bases, chute_law, plate_law):
    # Each cell's five panels on two rows of three (the sixth left empty).
    names = list(bases)
    fig, ax = plt.subplots(2 * len(names), 3, figsize=(13, 3.9 * 2 * len(names)), squeeze=False)
    for row, name in enumerate(names):
        b = bases[name]
        z = b["z"]
        H = b["ci"]["H"][0]
        ax[2 * row + 1, 2].set_visible(False)
        for col, (key, lab) in enumerate((("u", "u_x"), ("gdot", "gdot = du/dz"), ("p", "p, tau"),
                                          ("eta", "eta = tau/|gdot|"))):
            a = ax[2 * row + col // 3, col % 3]
            m, c = b["prof"][key]
            a.plot(m, z, "k", label=f"DPM ({b['n']} segments)")
            a.fill_betweenx(z, m - c, m + c, color="grey", alpha=0.4, label="95 % CI")
            if key == "p":
                mt, ct = b["prof"]["tau"]
                a.plot(mt, z, "r", label="tau")
                a.fill_betweenx(z, mt - ct, mt + ct, color="r", alpha=0.3)
            if key == "eta":
                a.set_xscale("log")
            a.set_xlabel(lab)
            a.axhline(2.5, color="grey", lw=0.5)
            a.axhline(H - 2.5, color="grey", lw=0.5)
            a.set_ylim(0, H + 0.5)
            a.legend(fontsize=6)
        ax[2 * row, 0].set_ylabel(f"{b['cfg']['label']}\nz")
        ax[2 * row + 1, 0].set_ylabel(f"{b['cfg']['label']}\nz")
        a = ax[2 * row + 1, 1]
        msk = b["bulk"]
        a.plot(b["prof"]["I"][0][msk], b["prof"]["mu"][0][msk], "ko", ms=3, label="DPM bulk bins")
        Is = np.logspace(-3, 0, 200)
        a.plot(Is, mu_law(Is, chute_law["mu_s"], chute_law["dmu"], chute_law["I0"]), "b--", label="chute law")
        a.plot(Is, mu_law(Is, plate_law["mu_s"], plate_law["dmu"], plate_law["I0"]), "r-", label="plate law")
        a.set_xscale("log")
        a.set_xlabel("I")
        a.set_ylabel("mu = tau/p")
        a.legend(fontsize=6)
    fig.suptitle("Plate shear, DPM: profiles (bulk between the grey lines) and mu(I)")
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    fig.savefig(os.path.join(out, "plate_profiles.png"), dpi=90)
    plt.close(fig)


def _err(v):
    # matplotlib refuses an all-NaN error list (too few batches in a smoke run)
    return np.nan_to_num(np.asarray(v, dtype=float), nan=0.0)


def plot_lift(out, ints, chute_lift=None):
    """Fig. 5.6's quantities; with chute_lift (report's), the chute's c_L
    per intruder and its two fitted forms beside the plate's c_Lz."""
    fig, ax = plt.subplots(1, 3, figsize=(12, 4.4))
    for name, col in (("vertical", "C0"), ("horizontal", "C3")):
        rs = sorted([r for r in ints if r["name"] == name], key=lambda r: r["S"])
        if not rs:
            continue
        S = [r["S"] for r in rs]
        ax[0].errorbar(S, [r["FL"][0] for r in rs], yerr=_err([r["FL"][1] for r in rs]), fmt="o", color=col,
                       label=CONFIGS[name]["label"])
        ax[1].errorbar(S, [r["cLz"][0] for r in rs], yerr=_err([r["cLz"][1] for r in rs]), fmt="o", color=col,
                       label=CONFIGS[name]["label"])
        if name == "vertical":  # the x balance is lift = drag only for g_x = 0
            ax[2].errorbar(S, [r["cLx_over_cd"][0] for r in rs], yerr=_err([r["cLx_over_cd"][1] for r in rs]),
                           fmt="o", color=col, label=CONFIGS[name]["label"])
    for a, yl in zip(ax, ("F_L,z", "c_Lz = -F_L,z / (phi B |gdot| deta/dz V_p)",
                          "c_Lx/c_d = -pi eta d_p lambda_x / (phi B gdot deta/dz V_p)")):
        a.axhline(0, color="grey", lw=0.6)
        a.set_xlabel("S")
        a.set_ylabel(yl, fontsize=8)
        a.legend(fontsize=7)
    ax[1].axhline(1, color="k", ls=":", lw=0.8)
    if chute_lift:
        for z0, mk in ((15.0, "s"), (23.0, "^")):
            pts = [p for p in chute_lift.get("points", []) if abs(p[1] - z0) < 1e-6]
            if pts:
                ax[1].errorbar([p[0] + 0.04 for p in pts], [p[2] for p in pts], yerr=_err([p[3] for p in pts]),
                               fmt=mk, mfc="none", color="k", label=f"chute, z0 = {z0:g} (c_L each asks for)")
        Ss = np.linspace(1.0, 3.3, 50)
        ax[1].plot(Ss, np.full_like(Ss, chute_lift["constant"][0]), "k--", lw=0.8, label="chute fit: constant c_L")
        ax[1].plot(Ss, chute_lift["of_S"][0] * (1 - 1 / Ss), "k-.", lw=0.8, label="chute fit: C (1 - 1/S)")
        ax[1].set_ylim(-4, 14)
        ax[1].legend(fontsize=6)
    fig.suptitle("Plate shear, tethered intruders: lift against gdot deta/dz V_p (Fig. 5.6)")
    fig.tight_layout()
    fig.savefig(os.path.join(out, "plate_lift.png"), dpi=90)
    plt.close(fig)
