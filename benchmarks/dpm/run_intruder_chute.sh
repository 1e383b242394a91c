#!/usr/bin/env bash
# Tethered intruders in the 22-degree chute (dissertation chapter 2,
# docs/physics.md 6-7): an S = 2 and an S = 1 (control) intruder, both D = 1, M = 1,
# k_s = 20, z0 = 15, at x = 5 and x = 15 of the Lx = 20 box, started from the
# flowing t = 20 state data/chute_t20.data. Prints <F_c>/F_gz, F_b/F_gz (Voronoi
# definition, Eq. 2.5), F_L/F_gz = (F_c - F_b)/F_gz, the lag, phi_p, Z and the
# contact probability, each with its 95 % batch-means interval.
#
# Usage: benchmarks/dpm/run_intruder_chute.sh [STEPS=150000] [START=30000] [OUT=folder]
#   STEPS  steps in total (dt = 1e-4); START: first averaged step (skips
#   the closing of the cavity the insertion leaves and the spring transient).
# Environment: GRANFLOW_DEM_CHUTE (driver, default build/dem/granflow_dem_chute),
#   STATE (default data/chute_t20.data),
#   INTRUDERS (space-separated --intruder specs, default the S = 2 and S = 1 pair).
set -euo pipefail
# Regenerates its results into the same folders on purpose (granflow refuses
# a folder holding a finished run unless told so).
export GRANFLOW_OVERWRITE="${GRANFLOW_OVERWRITE:-1}"
steps=${1:-150000}
start=${2:-30000}
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
out=${3:-$(mktemp -d /tmp/granflow_intruder_chute.XXXXXX)}
driver=${GRANFLOW_DEM_CHUTE:-$repo/build/dem/granflow_dem_chute}
state=${STATE:-$repo/data/chute_t20.data}
[ -x "$driver" ] || { echo "no granflow driver at $driver (build target granflow_dem_chute)" >&2; exit 1; }
intruders=${INTRUDERS:-"S=2,D=1,M=1,mode=tethered,k=20,x=5,z=15 S=1,D=1,M=1,mode=tethered,k=20,x=15,z=15"}
intruder_args=()
for spec in $intruders; do intruder_args+=(--intruder "$spec"); done
mkdir -p "$out"
echo "steps=$steps start=$start out=$out"
"$driver" "$state" "$steps" --every 5000 --csv "$out/flow.csv" \
  "${intruder_args[@]}" \
  --start "$start" --sample-interval 10 --voronoi-interval 1000 \
  --measure "$out/measurements.csv" --profile "$out/profile.csv" \
  --timeseries "$out/timeseries.csv" \
  --checkpoint "$out/chute.ckpt" --checkpoint-every 50000 2> "$out/log.txt"
cat "$out/log.txt"

python3 - "$out/measurements.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
by = {}
for r in rows:
    by.setdefault(r['intruder'], {})[r['quantity']] = r
def cell(d, q, fmt='%.3f'):
    r = d[q]
    return (fmt + ' ± ' + fmt) % (float(r['mean']), float(r['ci95']))
print()
print('| S | <z_p> | <F_c>/F_gz | F_nz/F_gz | F_tz/F_gz | F_b/F_gz | F_L/F_gz | <F_sp>/F_gz | lag λ_x | φ_p | φ (bulk) | Z | P(contact) | samples |')
print('|---|---|---|---|---|---|---|---|---|---|---|---|---|---|')
for k, d in sorted(by.items()):
    g = float(d['F_gz']['mean'])
    norm = lambda q: '%.3f ± %.3f' % (float(d[q]['mean']) / g, float(d[q]['ci95']) / g)
    print('| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |' % (
        d['z']['S'], cell(d, 'z', '%.3f'), cell(d, 'F_c_over_F_gz'), norm('F_nz'), norm('F_tz'),
        cell(d, 'F_b_over_F_gz'), cell(d, 'F_L_over_F_gz'), norm('F_sp'),
        cell(d, 'lag_x', '%.4f'), cell(d, 'phi_p'), cell(d, 'phi_bulk'), cell(d, 'Z', '%.2f'),
        cell(d, 'contact'), d['z']['n_samples']))
print()
print('batch-mean diagnostics (n_batches, batch size, lag-1 autocorrelation of the batch means):')
for k, d in sorted(by.items()):
    for q in ('F_cz', 'lag_x', 'z', 'phi_p'):
        r = d[q]
        print('  S=%s %-6s B=%s b=%s r1=%s' % (d['z']['S'], q, r['n_batches'], r['batch_size'], r['batch_lag1'][:6]))
    b = d['balance_F_cz_plus_F_sp_minus_F_gz']
    print('  S=%s balance <F_cz> + <F_sp> - F_gz = %.3f ± %.3f (zero in steady state)' % (d['z']['S'], float(b['mean']), float(b['ci95'])))
PY
