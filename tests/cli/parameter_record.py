#!/usr/bin/env python3
"""OUTPUT/parameters.prm, the record a run writes, repeats the run from any
working directory.

1. scenes/couette.prm (2 global refinements), given relative to the working
   directory A, Output/Directory relative to A: parameters.prm's first line
   carries the version, its Output/Directory is absolute.
2. That parameters.prm run from another working directory B: it runs, writes
   into the same absolute folder (the files of run 1 again, identical
   entries), and nothing into B.
3. The DPM scenes' scene-relative file entries (Particles/Data file,
   Particles/Restart from) are written absolute, resolved against the scene
   file's folder; Checkpoint/File stays relative to the output folder (short
   dpm_chute runs of 10 steps from a copy of the chute state, then from
   their checkpoint).
4. A rejected input writes no record: a missing Particles/Data file stops
   the run before parameters.prm is written.

usage: parameter_record.py GRANFLOW SCENES_DIR VERSION WORK_DIR [STATE_FILE]
"""
import os
import re
import shutil
import subprocess
import sys


def fail(msg):
    sys.exit("FAIL: " + msg)


def run(args, cwd, expect_ok=True):
    r = subprocess.run(args, cwd=cwd, capture_output=True, text=True)
    if expect_ok and r.returncode != 0:
        fail(f"{' '.join(args)} (in {cwd}) exited {r.returncode}:\n{r.stdout[-3000:]}\n{r.stderr}")
    return r


def entries(path):
    """{"Section/Sub/Entry": value} of a ShortPRM file."""
    out, stack = {}, []
    with open(path) as f:
        for line in f:
            t = line.split("#", 1)[0].strip()
            if t.startswith("subsection "):
                stack.append(t[len("subsection "):].strip())
            elif t == "end":
                stack.pop()
            elif t.startswith("set "):
                name, _, value = t[4:].partition("=")
                out["/".join(stack + [name.strip()])] = value.strip()
    return out


def check_first_line(path, version):
    with open(path) as f:
        first = f.readline().rstrip("\n")
    pattern = (r"^# granflow " + re.escape(version) +
               r" \(commit [^)]+\), written \d{4}-\d\d-\d\d \d\d:\d\d:\d\d UTC$")
    if not re.match(pattern, first):
        fail(f"{path}: first line {first!r} does not match {pattern!r}")
    return first


def main():
    granflow, scenes, version, work = sys.argv[1:5]
    granflow, scenes, work = (os.path.abspath(p) for p in (granflow, scenes, work))
    shutil.rmtree(work, ignore_errors=True)
    cwd_a, cwd_b, cwd_c, scene_dir = (os.path.join(work, n) for n in ("a", "b", "c", "scene"))
    for d in (cwd_a, cwd_b, cwd_c, scene_dir):
        os.makedirs(d)

    # 1. The couette scene, the scene file and the output folder relative to A.
    couette = os.path.relpath(os.path.join(scenes, "couette.prm"), cwd_a)
    run([granflow, couette, "--set", "Solver/Global refinements=2",
         "--set", "Output/Directory=run"], cwd_a)
    out_dir = os.path.join(cwd_a, "run")
    record = os.path.join(out_dir, "parameters.prm")
    first = check_first_line(record, version)
    e1 = entries(record)
    if e1.get("Output/Directory") != out_dir:
        fail(f"Output/Directory in {record} is {e1.get('Output/Directory')!r}, not {out_dir!r}")
    if e1.get("Solver/Global refinements") != "2":
        fail("the --set override is not in the record")
    files1 = {n: open(os.path.join(out_dir, n), "rb").read() for n in os.listdir(out_dir)
              if os.path.isfile(os.path.join(out_dir, n)) and n != "parameters.prm"}
    if not files1:
        fail(f"run 1 wrote nothing but parameters.prm into {out_dir}")
    print(f"run 1: {first}; output {sorted(files1)} in {out_dir}")

    # 2. The record, run from B: the same folder, the same files and entries.
    saved = os.path.join(work, "parameters_run1.prm")
    shutil.copy(record, saved)
    for n in files1:
        os.remove(os.path.join(out_dir, n))
    run([granflow, saved], cwd_b)
    if os.listdir(cwd_b):
        fail(f"the re-run wrote into its working directory: {os.listdir(cwd_b)}")
    files2 = {n: open(os.path.join(out_dir, n), "rb").read() for n in os.listdir(out_dir)
              if os.path.isfile(os.path.join(out_dir, n)) and n != "parameters.prm"}
    if sorted(files2) != sorted(files1):
        fail(f"the re-run wrote {sorted(files2)} into {out_dir}, run 1 {sorted(files1)}")
    check_first_line(record, version)
    if entries(record) != e1:
        fail("the re-run's parameters.prm has other entries than run 1's")
    same = [n for n in files1 if files1[n] == files2[n]]
    print(f"run 2 (from {cwd_b}): {len(files2)} files again in {out_dir}, "
          f"{len(same)} byte-identical ({', '.join(sorted(same))})")

    # 3. Scene-relative entries, resolved against the scene file's folder.
    state = sys.argv[5] if len(sys.argv) > 5 else os.path.join(scenes, "..", "data",
                                                                "chute_t20.data")
    os.makedirs(os.path.join(scene_dir, "data"))
    os.makedirs(os.path.join(scene_dir, "state"))
    shutil.copy(state, os.path.join(scene_dir, "data", "state.data"))
    copy = os.path.join(scene_dir, "dpm_chute.prm")
    shutil.copy(os.path.join(scenes, "dpm_chute.prm"), copy)
    short = ["--set", "Particles/Steps=10", "--set", "Checkpoint/Every=1000",
             "--set", "Measurements/Start step=0",
             "--set", "Output/Snapshot every=0", "--set", "Output/Progress every=0"]
    cases = [("Particles/Data file", "data/state.data", "out_data"),
             ("Particles/Restart from", "state/checkpoint.bin", "out_restart")]
    for entry, value, out in cases:
        overrides = short + ["--set", f"{entry}={value}", "--set", f"Output/Directory={out}"]
        if entry != "Particles/Restart from":
            overrides += ["--set", "Particles/Restart from="]
        run([granflow, os.path.relpath(copy, cwd_c)] + overrides, cwd_c)
        rec = os.path.join(cwd_c, out, "parameters.prm")
        e = entries(rec)
        want = os.path.join(scene_dir, value)
        if e.get(entry) != want:
            fail(f"{entry} in the record is {e.get(entry)!r}, not {want!r}")
        if e.get("Output/Directory") != os.path.join(cwd_c, out):
            fail(f"Output/Directory is {e.get('Output/Directory')!r}")
        if e.get("Checkpoint/File") != "checkpoint.bin":
            fail(f"Checkpoint/File is {e.get('Checkpoint/File')!r}, not relative")
        if entry != "Particles/Restart from" and e.get("Particles/Restart from") != "":
            fail(f"an empty Restart from became {e.get('Particles/Restart from')!r}")
        print(f"dpm_chute: {entry} = {e[entry]}, Checkpoint/File = {e['Checkpoint/File']}")
        # The first run's checkpoint is the second one's restart.
        shutil.copy(os.path.join(cwd_c, out, "checkpoint.bin"),
                    os.path.join(scene_dir, "state", "checkpoint.bin"))

    # 4. A rejected input: no record.
    r = run([granflow, os.path.relpath(copy, cwd_c), "--set", "Particles/Data file=data/none.data",
             "--set", "Particles/Restart from=", "--set", "Output/Directory=out_missing"],
            cwd_c, expect_ok=False)
    rec = os.path.join(cwd_c, "out_missing", "parameters.prm")
    if r.returncode == 0 or os.path.exists(rec):
        fail(f"a missing Particles/Data file: exit {r.returncode}, record written: "
             f"{os.path.exists(rec)}")
    print(f"missing data file: refused ({r.stderr.strip()[:120]}), no record written")
    print("all parameter-record checks passed")


if __name__ == "__main__":
    main()
