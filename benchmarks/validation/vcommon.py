"""Helpers shared by the validation stages (run_validation.py and its
chapter-5 / free-intruder stages): running a command with a log, CSV
readers, confidence intervals, the mu(I) law."""
import math
import os
import re
import subprocess
import sys
import threading
import time
import os
# This script regenerates its results into the same folders on purpose:
# granflow refuses a folder holding a finished run unless told so.
os.environ.setdefault("GRANFLOW_OVERWRITE", "1")

import numpy as np
from scipy import optimize, stats

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from granflow_outputs import read_csv, read_summary  # noqa: E402

# Re-exported: the stages read every output through this module.
READERS = (read_csv, read_summary)

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
RHO_P = 6.0 / math.pi
# The chute law of intruder/README.md (scenes/chute.prm): mu_s = tan 20.94,
# mu_2 = tan 32.76 deg, I0 = 0.723.
DEFAULT_LAW = dict(mu_s=0.382663, dmu=0.260805, I0=0.723)

LOCK = threading.Lock()


def log(msg):
    with LOCK:
        print(msg, flush=True)


def run(cmd, cwd, logfile, nice=False):
    """Runs cmd, returns wall seconds; raises with the log tail on failure."""
    if nice:
        cmd = ["nice", "-n", "10"] + cmd
    t0 = time.time()
    with open(logfile, "w") as f:
        r = subprocess.run(cmd, cwd=cwd, stdout=f, stderr=subprocess.STDOUT)
    wall = time.time() - t0
    if r.returncode != 0:
        with open(logfile) as f:
            tail = f.read()[-3000:]
        raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}):\n{tail}")
    return wall


def run_scene(args, scene, sets, d):
    """`granflow scenes/SCENE.prm --set ...` with its output in d (created);
    returns the wall seconds (the log is d/log.txt)."""
    os.makedirs(d, exist_ok=True)
    cmd = [os.path.join(args.build, "granflow"), os.path.join(ROOT, "scenes", scene + ".prm")]
    for st in sets + [f"Output/Directory={d}"]:
        cmd += ["--set", st]
    return run(cmd, ROOT, os.path.join(d, "log.txt"))


# Steps (10 time units) between the checkpoints of a dpm_chute run: a run
# killed on the way (the end of a working session) continues from its last
# one under --reuse, with the same output files as a straight run
# (ctest dem.chute_scene_restart).
CHECKPOINT_EVERY = 100000


def run_dpm_chute(args, d, spec, steps, start, voronoi, theta=None, data=None):
    """One `granflow scenes/dpm_chute.prm` run from the repository's flowing state (or the
    LAMMPS data file `data`) into d
    (intruders `spec`, averaged from step `start`, Voronoi every `voronoi`
    steps, 0: none; theta: the inclination, None: the scene's 22 deg), or
    its recorded wall time under --reuse; under --reuse a run that was
    interrupted continues from its checkpoint (its wall time is then the
    continued part's, scaled to all the steps)."""
    os.makedirs(d, exist_ok=True)
    ck = os.path.join(d, "checkpoint.bin")
    data = data or args.state
    cmd = [os.path.join(args.build, "granflow"), os.path.join(ROOT, "scenes", "dpm_chute.prm"),
           "--set", f"Particles/Data file={data}",
           "--set", f"Particles/Steps={steps}", "--set", f"Intruders/Intruders={spec}",
           "--set", f"Measurements/Start step={start}", "--set", f"Measurements/Voronoi interval={voronoi}",
           "--set", f"Checkpoint/Every={CHECKPOINT_EVERY}", "--set", f"Output/Directory={d}",
           "--set", "Output/Snapshot every=0"]  # no particle VTUs: timed, long runs
    if theta is not None:
        cmd += ["--set", f"Chute/Inclination={theta}"]
    n = data_file_particles(data)

    def go():
        resumed = args.reuse and os.path.exists(ck)
        logfile = os.path.join(d, "log.txt")
        wall = run(cmd + (["--set", f"Particles/Restart from={ck}"] if resumed else []), ROOT, logfile,
                   nice=args.nice)
        if resumed:
            with open(logfile) as f:
                m = re.search(r"restarted from .* at step (\d+)", f.read())
            at = int(m.group(1)) if m else 0
            log(f"  {os.path.basename(d)}: continued from its checkpoint at step {at}")
            wall *= steps / max(steps - at, 1)
        if not args.keep and os.path.exists(ck):
            os.remove(ck)
        return wall

    return cached(args, os.path.join(d, "wall_seconds.txt"), go, units=steps * n)


def read_intruder_summary(path):
    """The dpm_chute scene's long-format intruders.csv, one dict per
    intruder in id order: id, S, M, z0 and q = {quantity: (mean, ci95,
    batch_lag1)} (NaN where the scene leaves a field empty)."""
    m = read_csv(path)
    out = []
    for i in sorted(set(int(v) for v in m["intruder"])):
        rows = [j for j in range(len(m["intruder"])) if int(m["intruder"][j]) == i]
        q = {m["quantity"][j]: (tofloat(m["mean"][j]), tofloat(m["ci95"][j]), tofloat(m["batch_lag1"][j]))
             for j in rows}
        j0 = rows[0]
        out.append(dict(id=i, S=float(m["S"][j0]), M=float(m["M"][j0]), z0=float(m["z0"][j0]), q=q))
    return out


def widened(ci, r1):
    """CI of correlated batch means widened by the AR(1) effective-sample-size
    factor sqrt((1 + r1)/(1 - r1)) (r1 < 0: unchanged; r1 capped at 0.95)."""
    if not np.isfinite(r1) or r1 <= 0:
        return ci
    r1 = min(r1, 0.95)
    return ci * math.sqrt((1 + r1) / (1 - r1))


def tofloat(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


REPORT_ONLY = [False]  # --report-only: a run or part not finished is an error, never started
RUNS_DONE = [0]  # runs cached() actually ran in this invocation
RUNS_REUSED = [0]  # and those it took from an earlier one (--reuse)


def cached(args, stamp, fn, units=0.0):
    """--reuse: a finished run (its stamp file holds the wall time) is not
    rerun. units: its DPM work in particle-steps (PROGRESS), 0: counted by
    its parts."""
    wall, fresh = _stamped(stamp, fn, units, args.reuse)
    with LOCK:
        (RUNS_DONE if fresh else RUNS_REUSED)[0] += 1
    return wall


def resumable(prefix, fn, units=0.0):
    """One chained part of a long run: PREFIX.wall holds its wall time once
    it has finished; then it is not run again. units: as cached()."""
    return _stamped(prefix + ".wall", fn, units, True)[0]


def _stamped(stamp, fn, units, reuse):
    """(wall seconds, whether fn ran): the stamp's wall time if reuse and it
    exists, else fn's, then stamped."""
    if reuse and os.path.exists(stamp):
        with open(stamp) as f:
            wall = float(f.read())
        PROGRESS.part(units, fresh=False)
        return wall, False
    not_finished(stamp)
    wall = fn()
    with open(stamp, "w") as f:
        f.write(f"{wall}\n")
    PROGRESS.part(units, fresh=True)
    return wall, True


def not_finished(stamp):
    if REPORT_ONLY[0]:
        raise RuntimeError(f"--report-only: {os.path.dirname(stamp)} has not finished "
                           f"(no {os.path.basename(stamp)}); run without --report-only to run it")


def data_file_particles(path):
    """The particle count in a LAMMPS data file's header ('N atoms')."""
    with open(path) as f:
        for line in f:
            w = line.split()
            if len(w) == 2 and w[1] == "atoms":
                return int(w[0])
    raise RuntimeError(f"{path}: no 'N atoms' line")


class Progress:
    """The DPM work of one invocation in particle-steps, for the progress
    lines of a long (--full) run. Every job (one pool task: a base flow, an
    intruder run, ...) is planned with the least and the most work it can
    take (a spin-up until steady runs 1 to max_chunks chunks, so the ETA is
    a range); its parts report their work as they finish, from the thread
    that runs the job. The rate is that of the parts run in this invocation
    (reused ones cost nothing), over the wall time since the first job
    started; parts still running are not counted, so the first ETAs are
    high."""

    EVERY = 300.0  # seconds between the lines printed as parts finish

    def __init__(self):
        self.jobs = {}
        self.local = threading.local()
        self.t0 = None
        self.fresh = 0.0
        self.last = 0.0

    def plan(self, key, lo, hi=None):
        with LOCK:
            self.jobs[key] = dict(lo=float(lo), hi=float(lo if hi is None else hi), done=0.0, reused=0.0)

    def run(self, key, fn, *a):
        """Runs fn(*a) as job key (a pool task); ends it when fn returns."""
        with LOCK:
            if self.t0 is None:
                self.t0 = time.time()
        self.local.key = key
        try:
            return fn(*a)
        finally:
            self.local.key = None
            self.replan(0.0, key)
            self.report(force=True)

    def part(self, units, fresh):
        key = getattr(self.local, "key", None)
        if key is None or key not in self.jobs or units <= 0:
            return
        with LOCK:
            j = self.jobs[key]
            j["done"] += units
            if fresh:
                self.fresh += units
            else:
                j["reused"] += units
        self.report()

    def replan(self, remaining, key=None):
        """The job's remaining work is now known exactly (a spin-up's end)."""
        key = key if key is not None else getattr(self.local, "key", None)
        if key in self.jobs:
            with LOCK:
                j = self.jobs[key]
                j["lo"] = j["hi"] = j["done"] + remaining

    def state(self, now=None):
        """(done, remaining lo, remaining hi, reused, ETA lo, ETA hi) in
        particle-steps and seconds (ETA NaN before a fresh part)."""
        with LOCK:
            done = sum(j["done"] for j in self.jobs.values())
            reused = sum(j["reused"] for j in self.jobs.values())
            rem_lo = sum(max(j["lo"] - j["done"], 0.0) for j in self.jobs.values())
            rem_hi = sum(max(j["hi"] - j["done"], 0.0) for j in self.jobs.values())
            fresh, t0 = self.fresh, self.t0
        el = (now if now is not None else time.time()) - t0 if t0 is not None else 0.0
        rate = fresh / el if fresh > 0 and el > 0 else float("nan")
        return done, rem_lo, rem_hi, reused, rem_lo / rate, rem_hi / rate

    def report(self, force=False):
        if not self.jobs or self.t0 is None:
            return
        now = time.time()
        if not force and now - self.last < self.EVERY:
            return
        self.last = now
        done, rem_lo, rem_hi, reused, eta_lo, eta_hi = self.state(now)
        share = f"{100 * done / (done + rem_hi):.0f}" if done + rem_hi > 0 else "100"
        if rem_lo < rem_hi:
            share = f"{100 * done / (done + rem_hi):.0f}-{100 * done / (done + rem_lo):.0f}"
        eta = "n/a (no part run in this invocation yet)" if not math.isfinite(eta_hi) else (
            _hours(eta_hi) if eta_lo >= eta_hi * 0.95 else f"{_hours(eta_lo)} to {_hours(eta_hi)}")
        log(f"  progress: {share} % of the DPM work done ({done:.3g} particle-steps, "
            f"{reused:.3g} of them reused), {_hours(now - self.t0)} elapsed, ETA {eta}")


def _hours(s):
    return f"{s / 3600:.1f} h" if s >= 5400 else f"{s / 60:.0f} min"


PROGRESS = Progress()


def ci95(samples):
    """Mean and 95 % half-width of independent samples (Student t)."""
    a = np.asarray(samples, dtype=float)
    n = len(a)
    if n < 2:
        return float(a.mean()), float("nan")
    return float(a.mean()), float(stats.t.ppf(0.975, n - 1) * a.std(ddof=1) / math.sqrt(n))


def block_ci(x, n_blocks=8):
    """Mean and 95 % half-width of a correlated time series from the means of
    n_blocks consecutive blocks (Student t, n_blocks - 1 dof), and the lag-1
    correlation of those block means. The tethered intruders' forces stay
    correlated over several time units (their height wanders with the local
    packing), so the longest blocks that still give a usable t quantile are
    taken (Flyvbjerg-Petersen blocking at its last level)."""
    a = np.asarray(x, dtype=float)
    b = len(a) // n_blocks
    m = a[:b * n_blocks].reshape(n_blocks, b).mean(axis=1)
    r1 = float(np.corrcoef(m[:-1], m[1:])[0, 1]) if n_blocks > 2 else float("nan")
    half = float(stats.t.ppf(0.975, n_blocks - 1) * m.std(ddof=1) / math.sqrt(n_blocks))
    return float(a.mean()), half, r1


def intruder_blocks(ts, intruder, start_step, keys):
    """block_ci of the columns `keys` of a dpm_chute intruder_timeseries.csv
    (read_csv) for one intruder from start_step on: {key: (mean, ci95, r1)}."""
    sel = (ts["intruder"] == intruder) & (ts["step"] >= start_step)
    return {k: block_ci(ts[k][sel]) for k in keys}


def fmt(m, c, digits=4):
    if c is None or not np.isfinite(c):
        return f"{m:.{digits}g}"
    return f"{m:.{digits}g} ± {c:.2g}"


def smooth_slope(z, u, half=1.0):
    """|du/dz| by a least-squares line over z +- half (one d_b): the plain
    central difference of a short-run CG profile is noisy, and the mean of
    its absolute value is biased upward."""
    out = np.empty_like(u)
    for k in range(len(z)):
        sel = np.abs(z - z[k]) <= half + 1e-9
        out[k] = abs(np.polyfit(z[sel], u[sel], 1)[0]) if sel.sum() >= 3 else np.nan
    return out


def mu_law(I, mu_s, dmu, I0):
    return mu_s + dmu / (I0 / I + 1.0)


def inverse_law(mu, mu_s, dmu, I0):
    return I0 * (mu - mu_s) / (mu_s + dmu - mu)


def power_law_fit(S, y, ci95):
    """y = A S^n by weighted least squares (sigma = ci95/1.96, taken as
    known), the way a lift's size scaling is read off runs at several S:
    returns (A, n, 95 % half-width of n, chi^2 per degree of freedom; above
    CHI2_POWER_LAW the points scatter beyond their intervals or the law is
    no power law).
    Fitted on y itself, not log y, so points whose interval contains 0 count
    with their weight instead of being dropped."""
    S, y, sig = (np.asarray(v, dtype=float) for v in (S, y, ci95))
    sig = sig / 1.96
    ok = np.isfinite(S) & np.isfinite(y) & np.isfinite(sig) & (sig > 0) & (S > 0)
    S, y, sig = S[ok], y[ok], sig[ok]
    if len(S) < 3:
        return float("nan"), float("nan"), float("nan"), float("nan")
    # Start from the log-space fit of the points that are clearly one-signed.
    sgn = np.sign(np.sum(y / sig ** 2)) or 1.0
    good = sgn * y > sig
    n0 = np.polyfit(np.log(S[good]), np.log(sgn * y[good]), 1)[0] if good.sum() >= 2 else 1.0
    A0 = float(np.sum(y * S ** n0 / sig ** 2) / np.sum(S ** (2 * n0) / sig ** 2))
    (A, n), cov = optimize.curve_fit(lambda s, a, b: a * s ** b, S, y, p0=[A0, n0], sigma=sig,
                                     absolute_sigma=True, maxfev=10000)
    chi2 = float(np.sum(((y - A * S ** n) / sig) ** 2) / (len(S) - 2))
    return float(A), float(n), float(1.96 * math.sqrt(cov[1, 1])), chi2


CHI2_POWER_LAW = 4.0  # chi^2/dof above which the points are no power law


def size_scaling_line(what, S, y, ci95):
    """One report line on a lift's size scaling F = A S^n (power_law_fit):
    a viscosity-gradient lift at fixed fields grows as V_p ~ S^3, so a
    constant c_L means n = 3 and c_L ~ S^(n - 3) otherwise."""
    _, n, cn, chi2 = power_law_fit(S, y, ci95)
    Ss = ", ".join(f"{v:g}" for v in S)
    if not math.isfinite(chi2):
        return f"- {what}: too few points for a size scaling (S = {Ss})."
    if chi2 > CHI2_POWER_LAW:
        return (f"- {what}: no power law in S (chi^2/dof {chi2:.1f} for the best one; S = {Ss}): "
                "the points change sign or scatter beyond their intervals.")
    return (f"- {what}: ~ S^n with n = {fmt(n, cn, 3)} (S = {Ss}; chi^2/dof {chi2:.2f}), so "
            f"c_L ~ S^{n - 3:.2f} (a constant c_L is n = 3).")
