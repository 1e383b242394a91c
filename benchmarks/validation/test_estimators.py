#!/usr/bin/python3
"""Self-test of the validation's plate-shear and free-intruder estimators on
synthetic data with known answers (ctest `validation_estimators`, < 2 s):

1. Segment differencing: two cumulative scene outputs (profile.csv,
   summary.csv) written from known per-segment means are split back into
   those means (exact up to the CSV's printed digits).
2. alpha = 1/(x - 1), x = d ln tau/d ln gdot, on the closed-form steady
   profile of plate shear with gravity along the flow (p = P0 uniform,
   tau = tau_H + w (H - z), gdot from a power-law flow curve
   mu = a I^n, so x = n exactly and alpha = 1/(n - 1) at every depth),
   sampled on the scene's 0.5 d bins: the only error is the +-1 d
   least-squares slope of u, ~0.14 u'''/u' relative (= 0.14 (1/n)(1/n - 1)
   (w/tau)^2, < 0.3 % here), so alpha within 1 %. With vertical gravity
   (tau uniform, p hydrostatic) x = 0 and alpha = -1.
3. Rise velocity: the coverage of the batch interval on synthetic paths
   z(t) = z0 + w t + correlated noise (test_rise_velocity).
4. The S = 2.4 trend tests (trend_stage): exact slopes of noise-free lines,
   and the coverage of the weighted-slope and replica-pair intervals on
   Gaussian data with known 95 % half-widths (test_trend_estimators), and
   of the 8-block interval on correlated series (test_block_ci).
5. The base flow's spin-up until steady (run_validation.steadiness) on
   synthetic relaxations with the DPM's noise (test_steadiness).
6. The lift's size exponent (vcommon.power_law_fit): coverage of its
   interval on noisy power laws (test_power_law_fit).
"""
import math
import os
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plate_stage as ps  # noqa: E402
from vcommon import RHO_P  # noqa: E402

FAILS = []


def expect(cond, what):
    print(("ok: " if cond else "FAILED: ") + what)
    if not cond:
        FAILS.append(what)


def write_cumulative(d, k, z, u_sum, cnt_u, c_sum, N, walls):
    with open(os.path.join(d, f"seg{k}_profile.csv"), "w") as f:
        f.write("z,u_x,ci95,particles_per_sample,n_samples\n")
        for j in range(len(z)):
            f.write(f"{z[j]},{u_sum[j] / cnt_u[j]:.12g},0.1,{c_sum[j] / N:.12g},{int(cnt_u[j])}\n")
    with open(os.path.join(d, f"seg{k}_summary.csv"), "w") as f:
        f.write("quantity,mean,ci95,n_samples\n")
        for q, (tot, n) in walls.items():
            f.write(f"{q},{tot / n:.12g},0.1,{int(n)}\n")
        for q, v in (("P0", 10), ("V", 1), ("area", 50), ("bulk_mass", 800), ("n_bulk", 800)):
            f.write(f"{q},{v},,\n")


def test_differencing():
    z = np.arange(0.25, 10, 0.5)
    segs = [dict(u=0.1 * z, c=np.full(len(z), 5.0), P_top=10.0, tau_top=4.0),
            dict(u=0.3 * z + 1, c=np.full(len(z), 7.0), P_top=12.0, tau_top=5.0)]
    n_per = [1000, 3000]
    with tempfile.TemporaryDirectory() as d:
        u_sum = np.zeros(len(z))
        c_sum = np.zeros(len(z))
        cnt = np.zeros(len(z))
        N = 0
        walls = {q: [0.0, 0] for q in ("P_top", "P_base", "tau_top", "tau_base", "plate_z")}
        for k, (s, n) in enumerate(zip(segs, n_per)):
            u_sum += s["u"] * n
            cnt += n
            c_sum += s["c"] * n
            N += n
            for q, v in (("P_top", s["P_top"]), ("P_base", s["P_top"] + 16), ("tau_top", s["tau_top"]),
                         ("tau_base", s["tau_top"]), ("plate_z", 10.0)):
                walls[q][0] += v * n
                walls[q][1] += n
            write_cumulative(d, k, z, u_sum, cnt, c_sum, N, {q: tuple(v) for q, v in walls.items()})
        zz, got, _ = ps._segment_values(d, 2)
    for k, s in enumerate(segs):
        eu = float(np.max(np.abs(got[k]["u"] - s["u"])))
        ec = float(np.max(np.abs(got[k]["counts"] - s["c"])))
        ep = abs(got[k]["P_top"] - s["P_top"]) + abs(got[k]["tau_top"] - s["tau_top"])
        expect(eu < 1e-9 and ec < 1e-9 and ep < 1e-9,
               f"segment {k}: differenced means equal the written ones (u {eu:.1e}, counts {ec:.1e}, walls {ep:.1e})")


def synthetic_base(name, n=0.25, a=0.9):
    """Closed-form steady plate profile on the scene's bins (uniform density)."""
    H, P0, A = 16.0, 100.0 if name == "horizontal" else 10.0, 50.0
    weight = 16.0  # bulk weight per area
    zf = np.linspace(0.0, H, 16001)
    F = (H - zf) / H  # mass fraction above z (uniform density)
    if name == "horizontal":
        p = np.full_like(zf, P0)
        tau = 35.0 + weight * F
    else:
        p = P0 + weight * F
        tau = np.full_like(zf, 0.6 * P0)
    mu = tau / p
    I = (mu / a) ** (1.0 / n)  # power-law flow curve mu = a I^n: d ln mu/d ln I = n
    gdot = I * np.sqrt(p / RHO_P)
    u = np.concatenate([[0.0], np.cumsum(0.5 * (gdot[1:] + gdot[:-1]) * np.diff(zf))])
    zb = np.arange(0.25, H, 0.5)
    seg = dict(u=np.interp(zb, zf, u), counts=np.full(len(zb), 800 / len(zb)), P_top=p[-1], P_base=p[0],
               tau_top=tau[-1], tau_base=tau[0], plate_z=H)
    meta = dict(P0=P0, V=u[-1], area=A, bulk_mass=800.0, n_bulk=800.0)
    return zb, seg, meta


def test_alpha():
    for name, n in (("horizontal", 0.25), ("horizontal", 0.1), ("vertical", 0.25)):
        # a: mu(I = 0.1) = 0.42, so the bulk I lies in the flowing range.
        zb, seg, meta = synthetic_base(name, n, a=0.42 / 0.1 ** n)
        f = ps._fields(zb, seg, meta)
        m = ps.bulk_mask(zb, f)
        x = ps._slope(np.log(np.abs(f["gdot"][m])), np.log(np.abs(f["tau"][m])))
        alpha = 1.0 / (x - 1.0)
        exact = 1.0 / (n - 1.0) if name == "horizontal" else -1.0
        expect(abs(alpha - exact) < 0.01 * abs(exact),
               f"{name} gravity, mu = a I^{n:g}: alpha {alpha:.5f} vs {exact:.5f} (1 %)")
        expect(m.sum() >= 10, f"  ({m.sum()} bulk bins, I {np.nanmin(f['I'][m]):.3f}-{np.nanmax(f['I'][m]):.3f})")


def test_rise_velocity():
    """Coverage of the batch interval: 200 synthetic paths z = z0 + w t +
    integral of an Ornstein-Uhlenbeck velocity (correlation time 0.5, std
    0.1: the DPM intruder's velocity decorrelates within ~1 time unit), 20
    time units, 6 batches. A 95 % interval must cover w in 95 % of the paths:
    with 200 paths the binomial 99.9 % range is 0.90-0.99."""
    from scipy.signal import lfilter
    import free_stage as fs
    rng = np.random.default_rng(1)
    dt, tau, sd, w_true = 0.01, 0.5, 0.1, 0.05
    t = np.arange(0.0, 20.0, dt)
    a = 1.0 - dt / tau
    hits = 0
    n = 200
    for _ in range(n):
        v = lfilter([sd * math.sqrt(1 - a * a)], [1.0, -a], rng.standard_normal(len(t)))
        z = 10.0 + w_true * t + np.cumsum(v) * dt
        w, c = fs.rise_velocity(t, z, 6)
        hits += abs(w - w_true) <= c
    cov = hits / n
    expect(0.90 <= cov <= 0.99, f"rise-velocity interval covers the true w in {100 * cov:.1f} % of {n} paths "
                                "(nominal 95 %, allowed 90-99 %)")


def test_trend_estimators():
    """weighted_slope returns the exact slope of a line and a 95 % half-width
    that covers the true slope in 95 % of noisy draws (unequal known
    half-widths, as the DPM intervals); combine's pair interval likewise.
    2000 draws: the binomial 99.9 % range of the coverage is 0.934-0.965."""
    import trend_stage as ts
    x = np.array([10.0, 15.0, 15.0, 20.0, 25.0])
    c = np.array([0.7, 0.5, 1.1, 0.76, 0.58])  # 95 % half-widths
    s, _ = ts.weighted_slope(x, 0.3 - 0.02 * x, c)
    expect(abs(s + 0.02) < 1e-12, f"weighted slope of an exact line: {s:.15f} (-0.02)")
    rng = np.random.default_rng(7)
    n, hits, hits_pair = 2000, 0, 0
    for _ in range(n):
        y = 0.3 - 0.02 * x + c / 1.96 * rng.standard_normal(len(x))
        s, sc = ts.weighted_slope(x, y, c)
        hits += abs(s + 0.02) <= sc
        reps = [dict(v=(0.5 + c[k] / 1.96 * rng.standard_normal(), c[k])) for k in (1, 2)]
        m, mc = ts.combine(reps, "v")
        hits_pair += abs(m - 0.5) <= mc
    for name, h in (("weighted slope", hits), ("replica pair", hits_pair)):
        expect(0.934 <= h / n <= 0.965, f"{name} interval covers the truth in {100 * h / n:.1f} % of {n} draws "
                                        "(nominal 95 %, allowed 93.4-96.5 %)")


def test_block_ci():
    """Coverage of vcommon.block_ci (8 blocks) on Ornstein-Uhlenbeck series
    of 34 time units (a trend run's averaged window) with correlation time 1,
    i.e. blocks of ~4 correlation times: measured 92.5 % over 4000 series.
    Allowed 89-97 % over 1000 series (the binomial 99.9 % range around 0.925
    is 0.90-0.95); an estimator with independent-sample intervals (~11 %
    here) or a wrong t quantile fails. With blocks of 2 correlation times
    the coverage falls to ~88 %, of 1 to ~78 %: the report's replica check is
    the empirical test of the intervals."""
    from scipy.signal import lfilter
    from vcommon import block_ci
    rng = np.random.default_rng(3)
    dt, T, tau, n = 0.01, 34.0, 1.0, 1000
    a = 1.0 - dt / tau
    hits = 0
    for _ in range(n):
        v = lfilter([math.sqrt(1 - a * a)], [1.0, -a], rng.standard_normal(int(T / dt) + 2000))[2000:]
        m, c, _ = block_ci(v)
        hits += abs(m) <= c
    expect(0.89 <= hits / n <= 0.97, f"8-block interval covers the true mean in {100 * hits / n:.1f} % of {n} "
                                     "correlated series (allowed 89-97 %)")


def test_steadiness():
    """<u_x>(t) = u_inf - A exp(-t/tau) + noise, fed chunk by chunk as
    run_validation.spin_up_until_steady does: 30-time-unit chunks sampled
    every 0.5; noise with the 20-26 deg DPM runs' measured rms (0.022) and
    correlation time (~1 time unit). The 22 -> 26 deg case (u 2.8 -> 8.8,
    tau = 90, the measured relaxation time): the change still to come falls
    below 2 % of u_inf at t = 318, so the verdict must come at the end of
    chunk 11 or 12, with the true remaining change < 3 %, over 10 noise
    realisations. A flow that keeps accelerating at 0.005 per time unit
    (the 26 deg steady runs' end rate) is never steady in 25 chunks; a flow
    steady from the start is steady after the minimum of 3 chunks; one that
    has stopped is 'stopped'."""
    from scipy.signal import lfilter
    from run_validation import steadiness
    rng = np.random.default_rng(5)
    dt, chunk, tol = 0.5, 30.0, 0.02

    def verdicts(f, n_chunks, sigma=0.022):
        a = math.exp(-dt / 1.0)
        t = np.arange(0.0, n_chunks * chunk + dt / 2, dt)
        u = f(t) + sigma * lfilter([math.sqrt(1 - a * a)], [1.0, -a], rng.standard_normal(len(t) + 200))[200:]
        ts, us, out = [], [], []
        for k in range(n_chunks):
            m = (t >= k * chunk - 1e-9) & (t <= (k + 1) * chunk + 1e-9)
            ts.append(t[m])
            us.append(u[m])
            out.append(steadiness(ts, us, tol))
            if out[-1]["status"] != "relaxing":
                break
        return out

    u_inf, A, tau = 8.8, 6.0, 90.0
    stops, worst = [], 0.0
    for _ in range(10):
        v = verdicts(lambda t: u_inf - A * np.exp(-t / tau), 25)
        stops.append(len(v))
        worst = max(worst, A * math.exp(-len(v) * chunk / tau) / u_inf)
    expect(all(s in (11, 12) for s in stops) and worst < 0.03,
           f"relaxation 2.8 -> 8.8, tau 90: steady after chunks {sorted(set(stops))} (expected 11-12), "
           f"true change still to come {100 * worst:.1f} % (< 3 %)")
    v = verdicts(lambda t: 8.0 + 0.005 * t, 25)
    expect(v[-1]["status"] == "relaxing" and len(v) == 25,
           f"steady acceleration 0.005: {v[-1]['status']} after {len(v)} chunks (expected relaxing after 25)")
    v = verdicts(lambda t: 2.8 + 0.0 * t, 25)
    expect(v[-1]["status"] == "steady" and len(v) == 3,
           f"steady flow: {v[-1]['status']} after {len(v)} chunks (expected steady after 3)")
    v = verdicts(lambda t: 0.0 * t, 25, sigma=0.001)
    expect(v[-1]["status"] == "stopped" and len(v) == 1, f"stopped flow: {v[-1]['status']} after {len(v)} chunk(s)")


def test_arrested():
    """A stopped base flow is left out of the mu(I) fit (run_validation.arrested)."""
    from run_validation import arrested
    flow = dict(spinup=dict(status="steady"), bulk_ci=dict(u_mid=(2.0, 0.1)))
    expect(not arrested(flow), "a steady flowing base flow is not arrested")
    expect(arrested(dict(flow, spinup=dict(status="stopped"))), "a spin-up that stopped is arrested")
    expect(arrested(dict(spinup=None, bulk_ci=dict(u_mid=(0.005, 0.01)))),
           "a base flow with <u(h/2)> = 0.005 (fixed spin-up) is arrested")


def test_pick_fit_angles():
    """Stopped fit angles: the fit moves to every other flowing angle when
    fewer than 3 of the planned ones flow (run_validation.pick_fit_angles)."""
    from run_validation import pick_fit_angles
    mode = dict(angles=[20.0, 21.0, 22.0, 23.0, 24.0, 25.0, 26.0], fit_angles=[21.0, 23.0, 25.0])

    def bases(stopped):
        return {th: dict(spinup=dict(status="stopped" if th in stopped else "steady"),
                         bulk_ci=dict(u_mid=(0.0 if th in stopped else 3.0, 0.1))) for th in mode["angles"]}
    got = pick_fit_angles(mode, bases([]))
    expect(got == ([21.0, 23.0, 25.0], []), f"all flowing: fit on the planned angles (got {got})")
    got = pick_fit_angles(mode, bases([20.0]))
    expect(got == ([21.0, 23.0, 25.0], [20.0]), f"20 stopped: the planned fit angles stay (got {got})")
    got = pick_fit_angles(mode, bases([20.0, 21.0]))
    expect(got == ([22.0, 24.0, 26.0], [20.0, 21.0]),
           f"20, 21 stopped: fit on every other flowing angle, 22, 24, 26 (got {got})")


def test_law_fit():
    """mu(I) fit (run_validation.fit_law, law_intervals): three points on a
    known law are interpolated; three on a straight line (no saturation in
    range, as the full chute's 21-25 deg) put dmu on its bound, and the
    bootstrap still pins mu_s and the slope over the range around the line's."""
    from run_validation import fit_law, law_intervals
    from vcommon import mu_law
    I = np.array([0.05, 0.2, 0.5])
    law = fit_law([(i, float(mu_law(i, 0.38, 0.26, 0.3))) for i in I], 3)
    expect(abs(law["mu_s"] - 0.38) < 1e-4 and abs(law["dmu"] - 0.26) < 1e-3 and abs(law["I0"] - 0.3) < 1e-3
           and not law["at_bound"], f"a curved law is recovered: {law['mu_s']:.4f}, {law['dmu']:.4f}, "
           f"{law['I0']:.4f} (0.38, 0.26, 0.3), at bound {law['at_bound']}")
    # mu = 0.36 + 0.7 I over I = 0.037-0.158 (intervals 0.0025 in mu, 0.001 in I)
    pts = [(i, 0.36 + 0.7 * i) for i in (0.037, 0.092, 0.158)]
    law = fit_law(pts, 3)
    expect(law["at_bound"] != [], f"a straight mu(I): a parameter on its bound ({law['at_bound']})")
    ci, _ = law_intervals([((i, 0.001), (m, 0.0025)) for i, m in pts], 3, draws=200)
    expect(ci["mu_s"][0] < 0.36 < ci["mu_s"][1] and ci["mu_s"][1] - ci["mu_s"][0] < 0.03,
           f"straight mu(I): mu_s interval [{ci['mu_s'][0]:.4f}, {ci['mu_s'][1]:.4f}] holds 0.36, narrower than 0.03")
    expect(ci["slope"][0] < 0.7 < ci["slope"][1] and ci["slope"][1] - ci["slope"][0] < 0.2,
           f"straight mu(I): slope interval [{ci['slope'][0]:.3f}, {ci['slope'][1]:.3f}] holds 0.7")


def test_power_law_fit():
    """F_L = A S^n at the chute's S = 1, 1.5, 2, 2.4, 3.2 with Gaussian
    noise of known 95 % half-widths (30 % of the largest value, as the
    lift's, so some intervals contain 0): n = 3 (F_L/F_gz constant) and
    n = 1; the 95 % interval of n must cover the true n in 92-98 % of 1000
    draws, and chi^2/dof average ~1."""
    from vcommon import power_law_fit
    rng = np.random.default_rng(11)
    S = np.array([1.0, 1.5, 2.0, 2.4, 3.2])
    for n_true in (3.0, 1.0):
        y0 = 0.5 * S ** n_true
        ci = np.full_like(S, 0.3 * y0.max())
        hits, chi = 0, []
        for _ in range(1000):
            y = y0 + rng.standard_normal(len(S)) * ci / 1.96
            _, n, cn, c2 = power_law_fit(S, y, ci)
            hits += abs(n - n_true) <= cn
            chi.append(c2)
        expect(0.92 <= hits / 1000 <= 0.98 and 0.7 < np.mean(chi) < 1.3,
               f"power law n = {n_true:g}: interval covers in {hits / 10:.1f} % (92-98), "
               f"mean chi2/dof {np.mean(chi):.2f}")


def test_progress():
    """The --full progress lines' bookkeeping (vcommon.Progress): the ETA is
    the remaining planned work at the rate of the parts run in this
    invocation; reused parts count as done but not in the rate; a spin-up's
    end collapses its range."""
    from vcommon import Progress
    p = Progress()
    p.report = lambda force=False: None  # its lines would show the test's clock
    p.plan("spin", 10, 30)  # a base flow: 10 .. 30 units
    p.plan("run", 20)
    seen = {}

    def spin_job():
        p.t0 = 1000.0  # the clock of the test: the first job started at t = 1000
        p.part(5, fresh=False)  # a reused chunk
        p.part(5, fresh=True)
        seen["mid"] = p.state(now=1100.0)  # rate 5 / 100 s
        p.replan(4)  # steady: only 4 units of segments left

    p.run("spin", spin_job)
    done, lo, hi, reused, eta_lo, eta_hi = seen["mid"]
    expect(done == 10 and reused == 5 and lo == 20 and hi == 40 and abs(eta_lo - 400) < 1e-9
           and abs(eta_hi - 800) < 1e-9,
           f"progress mid-job: done {done}, reused {reused}, remaining {lo}-{hi}, ETA {eta_lo:.0f}-{eta_hi:.0f} s "
           "(10, 5, 20-40, 400-800)")
    # The job returned after replan(4) without the 4 units: ending it drops them.
    done, lo, hi, reused, eta_lo, eta_hi = p.state(now=1100.0)
    expect(lo == hi == 20 and abs(eta_lo - 400) < 1e-9,
           f"progress after the job: remaining {lo}-{hi} (20), ETA {eta_lo:.0f} s (400)")
    p.part(7, fresh=True)  # outside any job (an operator script): ignored
    expect(p.state(now=1100.0)[0] == 10, "progress: a part outside a job is not counted")


if __name__ == "__main__":
    test_progress()
    test_differencing()
    test_alpha()
    test_rise_velocity()
    test_trend_estimators()
    test_block_ci()
    test_steadiness()
    test_power_law_fit()
    test_law_fit()
    test_arrested()
    test_pick_fit_angles()
    if FAILS:
        sys.exit(1)
    print("all estimator checks passed")
