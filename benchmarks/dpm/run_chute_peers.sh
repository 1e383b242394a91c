#!/usr/bin/env bash
# granflow's DPM against LAMMPS (and optionally LIGGGHTS) on the 22-degree
# chute: the same state file (data/chute_t20.data: 6000 flowing + 39 base
# particles), contact law, dt = 1e-4 and number of steps, the codes
# alternated so that machine noise hits both alike. The peers' inputs are
# granflow's own files in benchmarks/dpm/peers/.
#
# Usage: benchmarks/dpm/run_chute_peers.sh [--ranks R] [STEPS] [REPEATS]
#   --ranks R  MPI ranks for both codes (default 1): LAMMPS as `mpirun -np R lmp`
#              (its input decomposes x and y), granflow as `mpirun -np R granflow
#              chute.prm` (deal.II ParticleHandler, z-slabs; build target granflow);
#              throughput is then also given per core (= per rank)
#   STEPS    timed steps per run (default 20000)
#   REPEATS  alternated runs per code (default 3)
# Environment: GRANFLOW_DEM_CHUTE (driver, default build/dem/granflow_dem_chute),
#   GRANFLOW (default build/granflow, for --ranks > 1),
#   STATE (default data/chute_t20.data), WITH_LIGGGHTS=1 to add LIGGGHTS,
#   KEEP=1 to keep the temporary folder.
set -euo pipefail
# Regenerates its results into the same folders on purpose (granflow refuses
# a folder holding a finished run unless told so).
export GRANFLOW_OVERWRITE="${GRANFLOW_OVERWRITE:-1}"
ranks=1
if [ "${1:-}" = --ranks ]; then ranks=$2; shift 2; fi
steps=${1:-20000}
repeats=${2:-3}
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
driver=${GRANFLOW_DEM_CHUTE:-$repo/build/dem/granflow_dem_chute}
state=${STATE:-$repo/data/chute_t20.data}
[ -f "$state" ] || { echo "no chute state $state (data/make_chute_state.sh writes it)" >&2; exit 1; }
granflow=${GRANFLOW:-$repo/build/granflow}
if [ "$ranks" = 1 ]; then
  [ -x "$driver" ] || { echo "no granflow driver at $driver (build target granflow_dem_chute)" >&2; exit 1; }
else
  [ -x "$granflow" ] || { echo "no granflow at $granflow (build target granflow)" >&2; exit 1; }
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
  # Waiting ranks yield the core (both codes): on a shared machine a rank
  # that spins in MPI while the other one waits for a core slows both by
  # 2-4x (measured, README). Set OMPI_MCA_mpi_yield_when_idle=0 to spin.
  export OMPI_MCA_mpi_yield_when_idle=${OMPI_MCA_mpi_yield_when_idle:-1}
fi
par() { if [ "$ranks" = 1 ]; then "$@"; else mpirun -np "$ranks" "$@"; fi; }
command -v lmp >/dev/null || { echo "lmp not found: apt-get install -y lammps" >&2; exit 1; }

work=$(mktemp -d /tmp/granflow_chute_peers.XXXXXX)
[ "${KEEP:-0}" = 1 ] || trap 'rm -rf "$work"' EXIT
cp "$here"/peers/in.chute.lmp "$here"/peers/in.chute.liggghts "$work"/
cp "$state" "$work"/chute_t20.data
cd "$work"
export OMP_NUM_THREADS=1

echo "steps=$steps repeats=$repeats ranks=$ranks work=$work yield_when_idle=${OMPI_MCA_mpi_yield_when_idle:-}"
cat > chute.prm <<PRM
set Scene = dpm_chute
subsection Particles
  set Data file = chute_t20.data
  set Steps     = $steps
end
subsection Intruders
  set Intruders =
end
subsection Checkpoint
  set Every = 0
end
subsection Output
  set Flow sample every = 1000
  set Snapshot every    = 0
end
PRM
# Both codes read the same data file, so both start without tangential-spring
# history and follow the same trajectory until chaos decorrelates them.
for r in $(seq 1 "$repeats"); do
  par lmp -in in.chute.lmp -var data chute_t20.data -var steps "$steps" \
      -log "lammps_$r.log" -screen none
  echo "run $r: lammps $(grep 'Loop time' "lammps_$r.log")"
  if [ "$ranks" = 1 ]; then
    "$driver" chute_t20.data "$steps" --every 1000 --csv "granflow_$r.csv" 2> "granflow_$r.txt"
  else
    par "$granflow" chute.prm --set "Output/Directory=gf_$r" > "granflow_$r.log" 2>&1
    cp "gf_$r/flow.csv" "granflow_$r.csv"
    # the scene prints the stepping time as '... in T s, ...'
    sed -n 's/^DPM chute: .* in \([0-9.eE+-]*\) s, .*/wall time \1/p' "granflow_$r.log" > "granflow_$r.txt"
  fi
  echo "run $r: granflow $(grep 'wall time' "granflow_$r.txt")"
  if [ "${WITH_LIGGGHTS:-0}" = 1 ]; then
    liggghts -in in.chute.liggghts -var data chute_t20.data -var steps "$steps" \
      -log "liggghts_$r.log" -screen none
    echo "run $r: liggghts $(grep 'Loop time' "liggghts_$r.log" | tail -1)"
  fi
done

/usr/bin/python3 - "$steps" "$repeats" "$ranks" <<'PY'
import csv, re, statistics as st, sys
steps, repeats, ranks = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
n_flow = 6000
n_atoms = None

def thermo(log):
    """Thermo rows 'step atoms kef rot vxm ztop cpu' of the last run in a LAMMPS log."""
    rows, loop = [], None
    for line in open(log):
        f = line.split()
        if len(f) == 7 and f[0].isdigit() and f[1].isdigit():
            rows.append([float(x) for x in f])
        m = re.match(r'Loop time of ([0-9.eE+-]+)', line)
        if m:
            loop = float(m.group(1))
    return rows, loop

def granflow(r):
    rows = [[float(x) for x in row] for row in list(csv.reader(open(f'granflow_{r}.csv')))[1:]]
    wall = float(re.search(r'wall time ([0-9.eE+-]+)', open(f'granflow_{r}.txt').read()).group(1))
    return rows, wall

lmp = [thermo(f'lammps_{r}.log') for r in range(1, repeats + 1)]
gf = [granflow(r) for r in range(1, repeats + 1)]
t_l = [loop for _, loop in lmp]
t_g = [w for _, w in gf]
fps = lambda t: n_flow * steps / t
print()
print('| code (%d rank(s)) | median wall s (%d steps) | flowing-particle-steps/s | per core | runs |' % (ranks, steps))
print('|---|---|---|---|---|')
print('| LAMMPS gran/hooke/history | %.3f | %.3e | %.3e | %s |' % (st.median(t_l), fps(st.median(t_l)), fps(st.median(t_l)) / ranks, ' '.join('%.2f' % t for t in t_l)))
print('| granflow DPM | %.3f | %.3e | %.3e | %s |' % (st.median(t_g), fps(st.median(t_g)), fps(st.median(t_g)) / ranks, ' '.join('%.2f' % t for t in t_g)))
try:
    t_lg = [thermo(f'liggghts_{r}.log')[1] for r in range(1, repeats + 1)]
    if all(t_lg):
        print('| LIGGGHTS hooke/stiffness | %.3f | %.3e | %s |' % (st.median(t_lg), fps(st.median(t_lg)), ' '.join('%.2f' % t for t in t_lg)))
except FileNotFoundError:
    pass
ratios = [b / a for a, b in zip(t_g, t_l)]
print('\ngranflow / LAMMPS throughput: median of medians %.2f, per alternated pair %s'
      % (st.median(t_l) / st.median(t_g), ' '.join('%.2f' % x for x in ratios)))

# physics: both codes start from the same data file (no tangential history),
# so they coincide until chaos decorrelates them (~0.3 time units);
# afterwards only statistics agree.
lrows = {int(r[0]): r for r in lmp[0][0]}
grows = {int(r[0]): r for r in gf[0][0]}
print('\n| step | LAMMPS <vx> | granflow <vx> | LAMMPS KE/N | granflow KE/N |')
print('|---|---|---|---|---|')
for s_ in sorted(grows):
    if s_ in lrows:
        print('| %d | %.4f | %.4f | %.4f | %.4f |' % (s_, lrows[s_][4], grows[s_][2], lrows[s_][2], grows[s_][3]))
early = [s_ for s_ in (1000, 2000) if s_ in lrows and s_ in grows]
early_dev = max([abs(grows[s_][2] / lrows[s_][4] - 1) for s_ in early] +
                [abs(grows[s_][3] / lrows[s_][2] - 1) for s_ in early] + [0.0])
mean = lambda xs: sum(xs) / len(xs)
cs = [s_ for s_ in sorted(grows) if s_ in lrows]
gv, gk = mean([grows[s_][2] for s_ in cs]), mean([grows[s_][3] for s_ in cs])
lv, lk = mean([lrows[s_][4] for s_ in cs]), mean([lrows[s_][2] for s_ in cs])
print('\nearly trajectories (steps %s), granflow vs LAMMPS: max relative difference %.1e' % (early, early_dev))
print('run means, 1000-step samples: <vx> LAMMPS %.4f granflow %.4f (%+.2f %%); KE/N %.4f vs %.4f (%+.2f %%)'
      % (lv, gv, 100 * (gv / lv - 1), lk, gk, 100 * (gk / lk - 1)))
ok = early_dev < 1e-3 and abs(gv / lv - 1) < 0.01 and abs(gk / lk - 1) < 0.015
print('agreement (early < 1e-3; run means within 1 %% in <vx>, 1.5 %% in KE): %s' % ('yes' if ok else 'NO'))
sys.exit(0 if ok else 3)
PY
