#!/usr/bin/python3
"""The nonlocal fluidity model in the quasi-static limit: the split-bottom
cell of scenes/split_bottom_nonlocal.prm (H = 0.02 m) on its first mesh (no
adaptive cycles), driven at Omega = 0.01 and at 0.001 rad/s.

At these inertial numbers (I ~ 1e-4 and 1e-5) the band is set by the
nonlocal term, not by the rate: the model is rate-independent as I -> 0, so
the surface band centre must agree between the two to 5 % (measured: 0.0372
and 0.0366 of R_s on this mesh, 0.0337 and 0.0344 on the adapted ones). Both runs must converge: with
an absolute eps inside the stress ratio, mu = sqrt(|gdot|^2 + eps^2) / g,
the slow one stalled below eps_hat = 1e-3 (continuum/flow_solver.cc says
why). (The first mesh puts the band 0.037 R_s inside the split; the
comparison with the experiments' (H/R_s)^(5/2) on the adapted mesh is
split_bottom_nonlocal_step_control's.)

usage: nonlocal_rate_independence.py GRANFLOW SCENE OUTDIR"""
import re
import subprocess
import sys

granflow, scene, out = sys.argv[1:4]
fails = []


def run(omega):
    folder = f"{out}/omega_{omega:g}"
    r = subprocess.run([granflow, scene, "--set", f"Driving/Angular velocity={omega:g}",
                        "--set", "Solver/Adaptive cycles=0",
                        "--set", "Output/VTU=false", "--set", f"Output/Directory={folder}"],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    print(f"--- Omega = {omega:g}\n" + r.stdout[-1200:])
    if r.returncode != 0:
        fails.append(f"Omega = {omega:g}: granflow exited with {r.returncode}")
        return None
    m = re.search(r"Surface: \(R_s - R_c\)/R_s = ([0-9.eE+-]+) \(experiments, Eq. 6.3: "
                  r"\(H/R_s\)\^\(5/2\) = ([0-9.eE+-]+)\)", r.stdout)
    if not m:
        fails.append(f"Omega = {omega:g}: no surface band centre printed")
        return None
    return float(m.group(1)), float(m.group(2))


fast, slow = run(0.01), run(0.001)
if fast and slow:
    print(f"surface centre (R_s - R_c)/R_s: Omega = 0.01 {fast[0]:.5f}, "
          f"Omega = 0.001 {slow[0]:.5f}, (H/R_s)^(5/2) = {fast[1]:.5f}")
    if abs(slow[0] - fast[0]) > 0.05 * fast[0]:
        fails.append(f"the band moved with the rate: {slow[0]:.5f} against {fast[0]:.5f} "
                     "(more than 5 %)")
if fails:
    sys.exit("FAIL: " + "; ".join(fails))
print("PASS")
