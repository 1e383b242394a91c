#!/usr/bin/env python3
"""The 3D plate-shear cell's contact-stress CG (scenes/dpm_plate_shear.prm,
`subsection Coarse graining`) against what the cell measures on its walls,
over the bulk (2.5 d from base and plate):
  sigma_xz: uniform and equal to the wall shear stress (no x gravity):
    within 3 % of (tau_top + tau_base)/2;
  -sigma_zz: the plate pressure plus the weight of the bulk above z, so
    between P_top and P_base, and at the profile's mid-height within 3 % of
    the balance computed from the CG density;
  mass: A x the integral of the CG density = the bulk mass within 1 %.

usage: plate_shear_cg.py GRANFLOW SCENE OUTDIR"""
import csv
import os
import subprocess
import sys

granflow, scene, out = sys.argv[1:4]
cmd = [granflow, scene, "--set", "Particles/Number=400", "--set", "Particles/Settling steps=30000",
       "--set", "Particles/Steps=30000", "--set", "Measurements/Start step=10000",
       "--set", "Coarse graining/Enable=true", "--set", "Coarse graining/Start step=10000",
       "--set", "Output/Progress every=0", "--set", f"Output/Directory={out}"]
r = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
print(r.stdout[-1500:])
if r.returncode != 0:
    sys.exit(f"FAIL: exit {r.returncode}")
with open(os.path.join(out, "summary.csv")) as f:
    s = {row["quantity"]: float(row["mean"]) for row in csv.DictReader(f)}
with open(os.path.join(out, "cg_profile.csv")) as f:
    cg = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
H = s["plate_z"]
dz = cg[1]["z"] - cg[0]["z"]
bulk = [c for c in cg if 2.5 < c["z"] < H - 2.5]
g = 1.0  # the scene's gravity, vertical
fails = []


def check(ok, what):
    print(("ok: " if ok else "FAILED: ") + what)
    if not ok:
        fails.append(what)


tau = 0.5 * (s["tau_top"] + s["tau_base"])
sxz = sum(c["s_xz"] for c in bulk) / len(bulk)
check(abs(sxz / tau - 1) < 0.03, f"bulk sigma_xz {sxz:.4g} vs wall shear stress {tau:.4g}")
szz = [-c["s_zz"] for c in bulk]
check(all(s["P_top"] * 0.97 < v < s["P_base"] * 1.03 for v in szz),
      f"-sigma_zz in [{min(szz):.4g}, {max(szz):.4g}] within P_top {s['P_top']:.4g} .. P_base {s['P_base']:.4g}")
mid = min(bulk, key=lambda c: abs(c["z"] - 0.5 * H))
above = sum(c["rho"] for c in cg if c["z"] > mid["z"]) * dz * g + 0.5 * mid["rho"] * dz * g
bal = s["P_top"] + above
check(abs(-mid["s_zz"] / bal - 1) < 0.03, f"-sigma_zz at z = {mid['z']:.2f}: {-mid['s_zz']:.4g} vs "
      f"P_top + weight above {bal:.4g}")
mass = sum(c["rho"] for c in cg) * dz * s["area"]
check(abs(mass / s["bulk_mass"] - 1) < 0.01, f"CG mass {mass:.4g} vs bulk mass {s['bulk_mass']:.4g}")
if fails:
    sys.exit(1)
print("PASS")
