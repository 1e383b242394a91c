#!/bin/bash
# Chute study (not in ctest): the 22-degree chute from granflow's t = 20 state (data/chute_t20.data),
# run STEPS steps, coarse-grained (Heaviside, w = d_b/2) from step START every
# EVERY steps, then the profiles are analysed by analyse_cg_chute.py
# (Bagnold fit, phi, p, tau, I, mu; PNG + CSV) into benchmarks/dpm/results/.
# Usage: [CG_PREFIX=cg_chute] benchmarks/dpm/run_cg_chute.sh [STEPS=400000] [START=100000] [EVERY=100]
# The final state is saved as results/PREFIX_end.ckpt (not committed) so that
# a later run can continue with granflow_dem_cg_chute --restart.
# Needs build/dem/granflow_dem_cg_chute and build/coupling/granflow_cg_project
# (cmake --build build --target granflow_dem_cg_chute granflow_cg_project).
set -euo pipefail
# Regenerates its results into the same folders on purpose (granflow refuses
# a folder holding a finished run unless told so).
export GRANFLOW_OVERWRITE="${GRANFLOW_OVERWRITE:-1}"
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
steps=${1:-400000}
start=${2:-100000}
every=${3:-100}
data="${STATE:-$root/data/chute_t20.data}"
out="$here/results"
prefix="${CG_PREFIX:-cg_chute}"
mkdir -p "$out"
"$root/build/dem/granflow_dem_cg_chute" "$data" "$steps" --start "$start" --every "$every" \
  --kernel heaviside --width 0.5 --dz 0.1 --box-h 1.0 --voronoi-every 20000 \
  --sample-every 5000 --save "$out/${prefix}_end.ckpt" --out "$out/$prefix"
/usr/bin/python3 "$here/analyse_cg_chute.py" "$out/$prefix"
# The profiles on FE spaces (coupling/cg_projection.h): Q2 on 36 cells in z,
# and the 3D grid on a Q1 20 x 9 x 36 box mesh.
"$root/build/coupling/granflow_cg_project" "$out/${prefix}_profile.csv" 36 2
"$root/build/coupling/granflow_cg_project" "$out/${prefix}_box.csv" 20,9,36 1
