#!/usr/bin/python3
"""The continuation's step control in eps_hat (continuum/flow_solver.cc,
descend_eps): the nonlocal split-bottom cell at H = 0.03 m (H/R_s = 0.35),
whose fixed ten-fold eps_hat steps stalled in the last stage, converges:
stages that fail are retried from the last converged state with smaller
steps. The answer is physics, not only convergence: the surface band centre
(R_s - R_c)/R_s lies within 30 % of the experiments' (H/R_s)^(5/2), which
the nonlocal model is known to follow (docs/physics.md 4.2).

With --first-stage, the same cell from the mu_e scene with only
Rheology/Model = nonlocal: its first stage (the driving stage at
eps_hat start = 1) fails and is retried from a Stokes start at eps_hat = 10.

usage: continuation_step_control.py GRANFLOW SCENE OUTDIR [--first-stage]"""
import re
import subprocess
import sys

granflow, scene, out = sys.argv[1:4]
first_stage = "--first-stage" in sys.argv[4:]
sets = ["--set", "Geometry/Fill height=0.03", "--set", f"Output/Directory={out}",
        "--set", "Output/VTU=false"]
if first_stage:
    sets += ["--set", "Rheology/Model=nonlocal", "--set", "Intruders/Release points="]
r = subprocess.run([granflow, scene] + sets,
                   stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
print(r.stdout[-3000:])
fails = []
if r.returncode != 0:
    fails.append(f"granflow exited with {r.returncode}")
expected = ("the first stage failed: from a Stokes start again" if first_stage else
            "back to the converged eps_hat")
if expected not in r.stdout:
    fails.append(f"no '{expected}' in the output (the case no longer needs the control)")
m = re.search(r"Surface: \(R_s - R_c\)/R_s = ([0-9.eE+-]+) \(experiments, Eq. 6.3: \(H/R_s\)\^\(5/2\) = "
              r"([0-9.eE+-]+)\)", r.stdout)
if not m:
    fails.append("no surface band centre printed")
else:
    got, law = float(m.group(1)), float(m.group(2))
    print(f"surface centre {got:.4f} against (H/R_s)^(5/2) = {law:.4f}")
    if abs(got - law) > 0.3 * law:
        fails.append(f"(R_s - R_c)/R_s = {got:.4f} is not within 30 % of {law:.4f}")
if fails:
    sys.exit("FAIL: " + "; ".join(fails))
print("PASS")
