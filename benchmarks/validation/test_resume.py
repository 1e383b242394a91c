#!/usr/bin/python3
"""An interrupted base flow continues where it stopped (ctest
`validation_resume`, ~10 s): a short spin-up until steady at 23 deg plus
three CG segments, once straight through and once interrupted after each
possible part (the DPM run of that part fails, as a killed job would leave
it), then continued with --reuse. Every continued run must end with the
same CG profiles, byte for byte, as the straight one (the chained restarts
are bit-identical, dem/checkpoint.h), and no finished part may run twice.

Usage: test_resume.py BUILD_DIR PEERS_DIR"""
import filecmp
import os
import sys
import tempfile
import types

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import run_validation as rv  # noqa: E402

MODE = dict(segments=3, seg_steps=300, cg_every=50, dz=0.5,
            spinup=dict(chunk=300, tol=0.02, max_chunks=4))


class Interrupted(Exception):
    pass


def base_flow(work, build, peers, fail_at=None):
    """run_base_flow with DPM run number `fail_at` (0-based) failing;
    returns the number of DPM runs started."""
    calls = [0]
    real = rv.run

    def run(cmd, cwd, logfile, nice=False):
        calls[0] += 1
        if fail_at is not None and calls[0] - 1 == fail_at:
            raise Interrupted()
        return real(cmd, cwd, logfile, nice)

    args = types.SimpleNamespace(build=build, peers=peers, reuse=True, keep=False, nice=False)
    rv.run = run
    try:
        rv.run_base_flow(args, MODE, 23.0, work)
    except Interrupted:
        pass
    finally:
        rv.run = real
    return calls[0]


def main(build, peers):
    fails = []
    with tempfile.TemporaryDirectory() as tmp:
        ref = os.path.join(tmp, "ref")
        n_parts = base_flow(ref, build, peers)
        print(f"straight run: {n_parts} parts")
        for k in range(n_parts):
            d = os.path.join(tmp, f"cut{k}")
            base_flow(d, build, peers, fail_at=k)
            rerun = base_flow(d, build, peers)
            same = all(filecmp.cmp(os.path.join(ref, f"seg{j}_profile.csv"), os.path.join(d, f"seg{j}_profile.csv"),
                                   shallow=False) for j in range(MODE["segments"]))
            ok = same and rerun == n_parts - k
            print(("ok: " if ok else "FAILED: ") + f"interrupted at part {k + 1}: continued with "
                  f"{rerun} parts (expected {n_parts - k}), CG profiles identical: {same}")
            if not ok:
                fails.append(k)
    if fails:
        sys.exit(1)
    print("all resume checks passed")


if __name__ == "__main__":
    main(os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2]))
