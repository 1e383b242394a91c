#!/usr/bin/env python3
"""The 3D plate-shear cell (scenes/dpm_plate_shear.prm, small) on 1 and on 2
MPI ranks: the same statistics within their confidence intervals, and the
plate's force balance P_top = P0 and the exact momentum bookkeeping on 2 ranks.

usage: plate_shear_ranks.py MPIEXEC GRANFLOW SCENE OUTDIR [--set ...]...

1 and 2 ranks sum forces in another order, so their trajectories part after
a few thousand steps (chaos); only the statistics must agree. Agreement: for
each quantity |m1 - m2| <= c1 + c2 (the sum of the two 95 % half-widths)."""
import csv, os, subprocess, sys

mpiexec, granflow, scene, out = sys.argv[1:5]
extra = sys.argv[5:]
env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1")


def run(ranks):
    d = os.path.join(out, f"ranks{ranks}")
    cmd = [mpiexec, "-np", str(ranks), granflow, scene, *extra,
           "--set", f"Output/Directory={d}"]
    r = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                       text=True)
    print(r.stdout[-3000:])
    if r.returncode != 0:
        sys.exit(f"FAIL: {ranks} rank(s) exited with {r.returncode}")
    if f"on {ranks} rank(s)" not in r.stdout:
        sys.exit(f"FAIL: the run did not report {ranks} rank(s)")
    with open(os.path.join(d, "summary.csv")) as f:
        summary = {row["quantity"]: row for row in csv.DictReader(f)}
    with open(os.path.join(d, "profile.csv")) as f:
        profile = list(csv.DictReader(f))
    with open(os.path.join(d, "plate_timeseries.csv")) as f:
        series = list(csv.DictReader(f))
    return summary, profile, series


s1, p1, t1 = run(1)
s2, p2, t2 = run(2)
failures = []


def half_width(row):
    """The 95 % half-width, widened where the batch means are still
    correlated (lag-1 autocorrelation r of the batch means: the variance of
    their mean grows by (1 + r) / (1 - r), the AR(1) factor). In these short
    runs the plate height and the velocity profile have modes slower than
    the batches (the bed's slow compaction and the wandering slip at the
    walls): their intervals need it, the stresses' do not (r ~ 0)."""
    c = float(row["ci95"])
    try:
        r = float(row["batch_lag1"])
    except (KeyError, ValueError):
        r = 0.0
    r = min(max(r if r == r else 0.0, 0.0), 0.9)
    return c * ((1 + r) / (1 - r)) ** 0.5


def agree(name, a, b, mean="mean"):
    m1, m2 = float(a[mean]), float(b[mean])
    c1, c2 = half_width(a), half_width(b)
    ok = abs(m1 - m2) <= c1 + c2
    print(f"{name:>14}: 1 rank {m1:.5g} +- {c1:.2g} (r1 {a['batch_lag1']}), "
          f"2 ranks {m2:.5g} +- {c2:.2g} (r1 {b['batch_lag1']}) {'ok' if ok else 'DISAGREE'}")
    if not ok:
        failures.append(name)


# Before chaos amplifies the round-off (the bed compacting under the plate,
# with contacts across the rank cut): the same trajectory to the CSV's
# 6 digits.
P0 = float(s2["P0"]["mean"])
early = [(a, b) for a, b in zip(t1, t2) if int(a["step"]) <= 5000]


def rel(a, b, key, scale=0.0):
    x, y = float(a[key]), float(b[key])
    return abs(x - y) / max(abs(x), abs(y), scale, 1e-300)


d_early = max(max(rel(a, b, "plate_z"), rel(a, b, "kinetic_energy"),
                  rel(a, b, "F_top_z", 1e-3)) for a, b in early)
print(f"first 5000 steps: largest relative difference of plate_z, kinetic_energy, "
      f"F_top_z between 1 and 2 ranks {d_early:.1e}")
if not (len(early) >= 100 and d_early < 2e-5):
    failures.append("1 and 2 ranks part before chaos can explain it")

for q in ("plate_z", "P_top", "tau_top", "P_base", "tau_base"):
    agree(q, s1[q], s2[q])
# Velocity profile, bins with at least one particle per sample in both runs.
z_plate = min(float(s1["plate_z"]["mean"]), float(s2["plate_z"]["mean"]))
n_bins = 0
for a, b in zip(p1, p2):
    if float(a["particles_per_sample"]) >= 1 and float(b["particles_per_sample"]) >= 1:
        n_bins += 1
        agree(f"u_x(z={float(a['z']):.1f})", a, b, "u_x")
        # Every bulk particle counted once (no ghost counted twice, none
        # lost): the same particles per bin up to the packing's fluctuation,
        # in the bins below the plate's rough layer (whose filling follows
        # the plate height).
        na, nb = float(a["particles_per_sample"]), float(b["particles_per_sample"])
        below_plate = float(a["z"]) + 2.0 < z_plate
        if below_plate and abs(na - nb) > 0.1 * max(na, nb):
            failures.append(f"particles per sample at z = {a['z']}: {na} vs {nb}")
if n_bins < 4:
    failures.append(f"only {n_bins} profile bins")

P, cP = float(s2["P_top"]["mean"]), float(s2["P_top"]["ci95"])
print(f"2 ranks: P_top = {P:.4g} +- {cP:.2g}, P0 = {P0}")
if not (abs(P - P0) <= 3 * cP and cP < 0.2 * P0):
    failures.append("P_top != P0 on 2 ranks")
res = float(s2["momentum_residual"]["mean"])
print(f"2 ranks: momentum bookkeeping residual {res:.2e} (P0 {P0})")
if not res < 1e-9 * P0:
    failures.append("momentum bookkeeping on 2 ranks")
if float(s1["n_bulk"]["mean"]) != float(s2["n_bulk"]["mean"]):
    failures.append("different bulk particle counts")
print("PASS" if not failures else "FAIL: " + ", ".join(failures))
sys.exit(1 if failures else 0)
