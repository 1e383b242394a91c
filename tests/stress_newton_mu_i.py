#!/usr/bin/python3
"""Velocity-stress Newton (Solver/Newton/Jacobian = stress, the default;
continuum/flow_solver.cc): the split-bottom cell with the mu(I) law, on the
first mesh (no adaptive cycles), once with the stress linearisation and once
with the primal (exact) one.

Both must converge to the same field: the surface band centre agrees to
1e-4 of R_s (the two differ only in the Jacobian, not in the residual). The
stress linearisation must do what it is for: no eps_hat stage needs more
than 12 Newton iterations, and the continuation takes at least 1.3 times
fewer iterations than with the primal Jacobian (measured: 38 against 66).
The answer is physics too: (R_s - R_c)/R_s within 30 % of the experiments'
(H/R_s)^(5/2) (docs/physics.md 4.2; mu(I) gives ~0.030 against 0.027).

usage: stress_newton_mu_i.py GRANFLOW SCENE OUTDIR"""
import csv
import re
import subprocess
import sys

granflow, scene, out = sys.argv[1:4]
fails = []


def run(jacobian):
    folder = f"{out}/{jacobian}"
    r = subprocess.run([granflow, scene, "--set", "Rheology/Model=mu_I",
                        "--set", "Solver/Adaptive cycles=0",
                        "--set", f"Solver/Newton/Jacobian={jacobian}",
                        "--set", "Intruders/Release points=",
                        "--set", "Output/VTU=false", "--set", f"Output/Directory={folder}"],
                       stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    print(f"--- Jacobian = {jacobian}\n" + r.stdout[-1500:])
    if r.returncode != 0:
        fails.append(f"Jacobian = {jacobian}: granflow exited with {r.returncode}")
        return None, None
    m = re.search(r"Surface: \(R_s - R_c\)/R_s = ([0-9.eE+-]+) \(experiments, Eq. 6.3: "
                  r"\(H/R_s\)\^\(5/2\) = ([0-9.eE+-]+)\)", r.stdout)
    if not m:
        fails.append(f"Jacobian = {jacobian}: no surface band centre printed")
        return None, None
    # Newton iterations per stage: the largest iteration index of each stage.
    per_stage = {}
    with open(f"{folder}/newton_history.csv") as f:
        for row in csv.DictReader(f):
            per_stage[(row["stage"], row["stage_name"])] = int(row["iteration"])
    return (float(m.group(1)), float(m.group(2))), per_stage


stress, stress_its = run("stress")
exact, exact_its = run("exact")
if stress and exact:
    n_stress, n_exact = sum(stress_its.values()), sum(exact_its.values())
    worst = max(n for (stage, name), n in stress_its.items() if name.startswith("eps_hat"))
    print(f"Newton iterations: stress {n_stress}, exact {n_exact}; "
          f"most in one eps_hat stage (stress): {worst}")
    print(f"surface centre: stress {stress[0]:.6f}, exact {exact[0]:.6f}, "
          f"(H/R_s)^(5/2) = {stress[1]:.6f}")
    if abs(stress[0] - exact[0]) > 1e-4:
        fails.append(f"the two linearisations give different fields: surface centre "
                     f"{stress[0]:.6f} against {exact[0]:.6f}")
    if worst > 12:
        fails.append(f"an eps_hat stage needed {worst} Newton iterations (at most 12)")
    if not n_exact >= 1.3 * n_stress:
        fails.append(f"the stress linearisation took {n_stress} iterations against the "
                     f"primal {n_exact}: not 1.3 times fewer")
    if abs(stress[0] - stress[1]) > 0.3 * stress[1]:
        fails.append(f"(R_s - R_c)/R_s = {stress[0]:.4f} is not within 30 % of {stress[1]:.4f}")
if fails:
    sys.exit("FAIL: " + "; ".join(fails))
print("PASS")
