#!/usr/bin/env bash
# granflow set-up on Debian 12, as root: install what is missing (Debian
# packages only), build in Release, then either run the main job or the
# test suite.
#   bash setup.sh run    # build + main job (output in output/)
#   bash setup.sh test   # build + ctest
set -euo pipefail
mode=${1:-run}
here=$(cd "$(dirname "$0")" && pwd)
build=${GRANFLOW_BUILD_DIR:-$here/build}

packages=(libdeal.ii-dev libeigen3-dev libcgal-dev cmake g++ make ccache libgtest-dev libboost-dev
          openmpi-bin python3 python3-numpy python3-scipy python3-matplotlib)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "granflow setup: installing ${missing[*]}"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

start=$(date +%s)
cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j"$(nproc)"
echo "granflow setup: build took $(( $(date +%s) - start )) s"

case "$mode" in
  run)
    # Main job: the split-bottom cell (H/R_s = 0.235, mu_e), mesh-converged,
    # then three intruders released in the converged flow. Running it again
    # replaces the previous main job's results (--overwrite): that is what
    # the command is for.
    cd "$here"
    "$build/granflow" --overwrite scenes/split_bottom.prm
    ;;
  test)
    # Root in CI; ranks of the MPI tests yield when idle on shared cores.
    export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_mpi_yield_when_idle=1
    ctest --test-dir "$build" --output-on-failure -j"$(nproc)"
    ;;
  *)
    echo "usage: bash setup.sh run|test" >&2
    exit 2
    ;;
esac
