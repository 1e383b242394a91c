#!/usr/bin/python3
"""Faults a hostile user provokes (ctest faults.*): each bad input or broken
environment must end with a nonzero exit, a message that names what to fix
(the entry, the file or the folder), and the earlier results in the output
folder intact, byte for byte.

usage: fault_suite.py CASE GRANFLOW MPIEXEC SCENES_DIR STATE_FILE WORK_DIR

CASE: protected_folder, lock, record_kept, checkpoint_kept, failed_write,
truncated_data, atoms_outside_box, time_step, restart_physics, rank_count,
continuum_inputs, messages, foreign_files, overwrite_keeps_previous,
unusual_inputs, battery_two. The DPM cases run the dpm_chute scene from STATE_FILE
(the flowing chute state, ~6000 spheres) for a few hundred steps (~1 s per
run; rank_count also on 2 ranks); continuum_inputs a 3 s couette run."""
import fcntl
import os
import shutil
import subprocess
import sys
import time

case, granflow, mpiexec, scenes, state, work = sys.argv[1:7]
work = os.path.join(os.path.abspath(work), case)
# The suite checks the folder protection itself: no blanket overwrite.
ENV = {k: v for k, v in os.environ.items() if k != "GRANFLOW_OVERWRITE"}
ENV.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
           OMPI_MCA_rmaps_base_oversubscribe="1")
failures = []


def check(ok, what):
    print(("ok: " if ok else "FAILED: ") + what)
    if not ok:
        failures.append(what)


def chute(out, *sets, steps=400, every=200, data=None):
    """The dpm_chute command: `steps` steps from the chute state into `out`."""
    cmd = [granflow, os.path.join(scenes, "dpm_chute.prm"),
           "--set", "Particles/Data file=" + (data or state),
           "--set", f"Particles/Steps={steps}", "--set", f"Checkpoint/Every={every}",
           "--set", "Output/Snapshot every=0", "--set", "Output/Progress every=0",
           "--set", "Measurements/Start step=0", "--set", "Output/Directory=" + out]
    for s in sets:
        cmd += ["--set", s] if "=" in s else [s]
    return cmd


def run(cmd, expect_ok, ranks=0):
    if ranks:
        cmd = [mpiexec, "-np", str(ranks)] + cmd
    t0 = time.time()
    r = subprocess.run(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    log = r.stdout + r.stderr
    if expect_ok and r.returncode != 0:
        print(log[-3000:])
        sys.exit(f"FAIL: a run that must succeed exited {r.returncode}: {' '.join(cmd)}")
    print(f"  ({time.time() - t0:.1f} s, exit {r.returncode})")
    return r.returncode, r.stderr


def files(d):
    """Every file of folder d (its lock file aside), name -> bytes."""
    out = {}
    for n in sorted(os.listdir(d)):
        p = os.path.join(d, n)
        if os.path.isfile(p) and n != ".granflow.lock":
            with open(p, "rb") as f:
                out[n] = f.read()
    return out


def refused(rc, err, *names):
    """Nonzero exit, and the message names each of `names`."""
    message = err.strip().splitlines()[-1] if err.strip() else ""
    print("  message: " + message)
    check(rc != 0, f"nonzero exit ({rc})")
    for n in names:
        check(n in err, f"the message names {n!r}")


def intact(before, d, what="the earlier results"):
    after = files(d)
    changed = sorted(n for n in set(before) | set(after) if before.get(n) != after.get(n))
    check(not changed, f"{what} in {d} intact" + (f" (changed: {changed})" if changed else ""))


shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
d = os.path.join(work, "run")

if case == "protected_folder":
    # The same command again into the folder of a finished run.
    run(chute(d), True)
    before = files(d)
    check("run_complete" in before, "a finished run leaves run_complete")
    rc, err = run(chute(d), False)
    refused(rc, err, d, "finished run", "--overwrite", "Output/Directory")
    intact(before, d)
    check(not os.path.exists(os.path.join(d, ".granflow.lock")), "the refused run left no lock")
    # A restart from the folder's own checkpoint continues it.
    run(chute(d, "Particles/Restart from=" + os.path.join(d, "checkpoint.bin"), steps=600), True)
    # --overwrite replaces it; the continued run (its checkpoint at step 600
    # is later than the new run's) moves to previous_run/, not destroyed.
    later = files(d)
    rc, err = run(chute(d, "--overwrite"), True)
    check(os.path.exists(os.path.join(d, "run_complete")), "--overwrite runs anew")
    kept = files(os.path.join(d, "previous_run"))
    check(kept == later and "moved to " + os.path.join(d, "previous_run") in err,
          "the replaced run (checkpoint at step 600 included) is kept whole in previous_run/, "
          "with a message")

elif case == "lock":
    run(chute(d), True)
    before = files(d)
    lock = os.path.join(d, ".granflow.lock")
    # Another run holds the folder (its lock, as granflow takes it).
    with open(lock, "w") as held:
        held.write(f"granflow pid {os.getpid()} host test\n")
        held.flush()
        fcntl.flock(held, fcntl.LOCK_EX)
        rc, err = run(chute(d, "--overwrite"), False)
        refused(rc, err, "in use", str(os.getpid()), lock)
    intact(before, d)
    # A lock left by a killed run: its process is gone, the lock is taken over.
    dead = subprocess.Popen(["true"])
    dead.wait()
    with open(lock, "w") as stale:
        stale.write(f"granflow pid {dead.pid} host test\n")
    rc, err = run(chute(d, "--overwrite"), True)
    check("taking over the stale lock" in err and str(dead.pid) in err,
          "a stale lock is taken over with a message naming its process")
    check(not os.path.exists(lock), "the run removes its lock at the end")

elif case == "record_kept":
    # Rejected inputs (--overwrite given) do not rewrite parameters.prm or
    # anything else beside the finished run's results.
    run(chute(d), True)
    before = files(d)
    rc, err = run(chute(d, "--overwrite", "Particles/Time step=0.002"), False)
    refused(rc, err, "Particles/Time step")
    intact(before, d, "parameters.prm and the results")
    rc, err = run(chute(d, "--overwrite", data=os.path.join(work, "none.data")), False)
    refused(rc, err, "Particles/Data file", "none.data")
    intact(before, d, "parameters.prm and the results")
    rc, err = run(chute(d, "--overwrite", "Intruders/Intruders=S=2,mode=tethered,k=20,z=80"),
                  False)
    refused(rc, err, "Intruders/Intruders")
    intact(before, d, "parameters.prm and the results")

elif case == "checkpoint_kept":
    run(chute(d, steps=3000, every=1000), True)
    before = files(d)
    # The same command again into the finished folder: refused, untouched.
    rc, err = run(chute(d, steps=3000, every=1000), False)
    refused(rc, err, "finished run")
    intact(before, d)
    # The folder of a run killed after its last checkpoint (no run_complete):
    # the same command again, killed after its first checkpoint.
    os.remove(os.path.join(d, "run_complete"))
    ckpt = os.path.join(d, "checkpoint.bin")
    p = subprocess.Popen(chute(d, steps=3000, every=1000), env=ENV, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while not os.path.exists(ckpt + ".step1000") and p.poll() is None and time.time() - t0 < 60:
        time.sleep(0.02)
    p.kill()
    _, err = p.communicate()
    print("  message: " + (err.strip().splitlines() or [""])[-1])
    with open(ckpt, "rb") as f:
        same = f.read() == before["checkpoint.bin"]
    check(same, "checkpoint.bin still holds step 3000 (not replaced by the re-run's step 1000)")
    check("holds a later checkpoint (step 3000)" in err and "checkpoint.bin.step1000" in err,
          "the re-run says where its own earlier checkpoint went")
    # It continues: a restart from it starts at step 3000.
    rc, err = run(chute(d, "Particles/Restart from=" + ckpt, steps=3200), True)

elif case == "failed_write":
    # A full disk under flow.csv (a stream written during the run).
    os.makedirs(d)
    os.symlink("/dev/full", os.path.join(d, "flow.csv"))
    rc, err = run(chute(d), False)
    refused(rc, err, os.path.join(d, "flow.csv"), "failed")
    check(not os.path.exists(os.path.join(d, "run_complete")), "no run_complete after it")
    # An Output/Directory that cannot be a folder (under a regular file).
    blocker = os.path.join(work, "file")
    open(blocker, "w").close()
    rc, err = run(chute(os.path.join(blocker, "out")), False)
    refused(rc, err, os.path.join(blocker, "out"), "Output/Directory")
    # A full disk under a result file written whole (intruders.csv): the
    # temporary fails, the file named; written files are never half there.
    e = os.path.join(work, "whole")
    os.makedirs(e)
    os.symlink("/dev/full", os.path.join(e, "intruders.csv.tmp"))
    rc, err = run(chute(e), False)
    refused(rc, err, os.path.join(e, "intruders.csv.tmp"), "failed")

elif case == "truncated_data":
    with open(state) as f:
        lines = f.readlines()
    v = next(i for i, l in enumerate(lines) if l.startswith("Velocities"))
    cut = os.path.join(work, "cut.data")
    with open(cut, "w") as f:  # cut inside the Velocities section, at a line end
        f.writelines(lines[:v + 2 + 1000])
    rc, err = run(chute(d, data=cut), False)
    refused(rc, err, "Particles/Data file", cut, "Velocities", "1000")
    check(not os.path.exists(os.path.join(d, "parameters.prm")), "no parameters.prm written")
    half = os.path.join(work, "half.data")
    with open(half, "w") as f:  # and inside a line
        f.writelines(lines[:v + 2 + 1000])
        f.write(lines[v + 2 + 1000][:20])
    rc, err = run(chute(d, data=half), False)
    refused(rc, err, half, "id vx vy vz")

elif case == "atoms_outside_box":
    with open(state) as f:
        lines = f.readlines()
    a = next(i for i, l in enumerate(lines) if l.startswith("Atoms"))
    fields = lines[a + 2].split()
    fields[6] = "80.5"  # z above zhi
    lines[a + 2] = " ".join(fields) + "\n"
    bad = os.path.join(work, "outside.data")
    with open(bad, "w") as f:
        f.writelines(lines)
    run(chute(d), True)
    before = files(d)
    rc, err = run(chute(d, "--overwrite", data=bad), False)
    refused(rc, err, "Particles/Data file", bad, f"atom {fields[0]}", "outside the box", "80.5")
    intact(before, d)

elif case == "time_step":
    rc, err = run(chute(d, "Particles/Time step=0.001"), False)
    refused(rc, err, "Particles/Time step", "0.001", "t_c = 0.005", "Contact/Contact duration")
    check(not os.path.exists(os.path.join(d, "parameters.prm")), "no parameters.prm written")
    # The same check in the cells with a species table (plate shear).
    rc, err = run([granflow, os.path.join(scenes, "dpm_plate_shear_2d.prm"),
                   "--set", "Particles/Time step=0.01", "--set", "Output/Directory=" + d], False)
    refused(rc, err, "Particles/Time step = 0.01", "too large", "t_c = 0.005")
    check(not os.path.exists(os.path.join(d, "parameters.prm")), "no parameters.prm written")

elif case == "restart_physics":
    run(chute(d), True)
    before = files(d)
    ckpt = os.path.join(d, "checkpoint.bin")
    rc, err = run(chute(d, "Particles/Restart from=" + ckpt, "Chute/Inclination=25",
                        "Contact/Friction=0.4", steps=600), False)
    refused(rc, err, "Chute/Inclination = 25", "22", "Contact/Friction = 0.4", ckpt)
    intact(before, d)
    # Measurement entries the checkpoint's run fixed are not silently ignored.
    rc, err = run(chute(d, "Particles/Restart from=" + ckpt, "Measurements/Start step=100",
                        steps=600), False)
    refused(rc, err, "Measurements/Start step = 100", ckpt)
    intact(before, d)
    # ... nor a run that would end before the checkpoint's step.
    rc, err = run(chute(d, "Particles/Restart from=" + ckpt, steps=300), False)
    refused(rc, err, "Particles/Steps = 300", "400")
    intact(before, d)

elif case == "rank_count":
    # A one-rank checkpoint on two ranks, and a two-rank one on one rank
    # (by its common path and by one rank's file): refused, no crash.
    run(chute(d), True)
    one = os.path.join(d, "checkpoint.bin")
    before = files(d)
    rc, err = run(chute(d, "Particles/Restart from=" + one, steps=600), False, ranks=2)
    refused(rc, err, one, "one rank", "2 ranks")
    intact(before, d)
    e = os.path.join(work, "two")
    run(chute(e, steps=200, every=200), True, ranks=2)
    two = os.path.join(e, "checkpoint.bin")
    before = files(e)
    rc, err = run(chute(e, "Particles/Restart from=" + two, steps=400), False)
    refused(rc, err, two, "2 ranks", "mpirun -np 2")
    rc, err = run(chute(e, "Particles/Restart from=" + two + ".rank0", steps=400), False)
    refused(rc, err, two + ".rank0", "one rank's file")
    check(rc not in (-11, 139), "no segmentation fault")
    intact(before, e)
    # One rank's file lost: named as missing, not as another rank count.
    os.rename(two + ".rank1", two + ".rank1.away")
    rc, err = run(chute(e, "Particles/Restart from=" + two, steps=400), False, ranks=2)
    refused(rc, err, two + ".rank1", "missing")
    os.rename(two + ".rank1.away", two + ".rank1")

elif case == "continuum_inputs":
    # A continuum scene (couette, ~3 s): a mesh that cannot fit in memory,
    # and an input the scene itself refuses once running; the record and the
    # finished run's marker stay as they were.
    couette = [granflow, os.path.join(scenes, "couette.prm"), "--set", "Output/Directory=" + d]
    run(couette, True)
    before = files(d)
    rc, err = run(couette + ["--overwrite", "--set", "Solver/Global refinements=11"], False)
    refused(rc, err, "Solver/Global refinements = 11", "does not fit in memory", "GB")
    intact(before, d)
    rc, err = run(couette + ["--overwrite", "--set", "Geometry/Inner radius=0.2"], False)
    refused(rc, err, "Inner radius")
    intact(before, d)
    # A full disk under a result file of the continuum scene.
    e = os.path.join(work, "full")
    os.makedirs(e)
    os.symlink("/dev/full", os.path.join(e, "profile.csv"))
    rc, err = run([granflow, os.path.join(scenes, "couette.prm"), "--set", "Output/Directory=" + e],
                  False)
    refused(rc, err, os.path.join(e, "profile.csv"), "failed")
    check(not os.path.exists(os.path.join(e, "run_complete")), "no run_complete after it")
    # ... and under a VTU deal.II writes (its ExcIO names no file).
    v = os.path.join(work, "vtu")
    os.makedirs(v)
    os.symlink("/dev/full", os.path.join(v, "solution_0.0.vtu"))
    rc, err = run([granflow, os.path.join(scenes, "couette.prm"), "--set", "Output/Directory=" + v],
                  False)
    refused(rc, err, "Output/Directory " + v, "disk full")

elif case == "messages":
    # Inputs refused before the run, each message naming the entry to fix.
    chute_state = os.path.dirname(state)
    cases = [
        (["Output/Directory="], None, ["Output/Directory is empty"]),
        ([], chute_state, ["Particles/Data file", "is a folder"]),
        (["Particles/Restart from=" + state], None,
         ["Particles/Restart from", "not a granflow checkpoint"]),
        (["Particles/Restart from=" + chute_state], None, ["Particles/Restart from", "is a folder"]),
        (["Intruders/Intruders=S=2,mode=sideways"], None, ["Intruders/Intruders", "sideways"]),
        (["Checkpoint/File=" + os.path.join(work, "none", "c.bin")], None,
         ["Checkpoint/File", os.path.join(work, "none")]),
        (["Output/State file=" + os.path.join(work, "none", "s.data")], None,
         ["Output/State file", os.path.join(work, "none")]),
    ]
    for sets, data, names in cases:
        rc, err = run(chute(d, *sets, data=data), False)  # a later --set wins
        refused(rc, err, *names)
        check(not os.path.exists(os.path.join(d, "parameters.prm")), "no parameters.prm written")
    # An entry set twice in one scene file (ParameterHandler would keep the
    # last without a word): refused, naming the file, the line and the entry.
    twice = os.path.join(work, "twice.prm")
    with open(twice, "w") as f:
        f.write("set Scene = couette\nsubsection Geometry\n  set Inner radius = 0.05\n"
                "  set Inner radius = 0.08\nend\n")
    rc, err = run([granflow, twice, "--set", "Output/Directory=" + d], False)
    refused(rc, err, twice + ":4", "Geometry/Inner radius", "line 3")
    check(not os.path.exists(os.path.join(d, "parameters.prm")), "no parameters.prm written")
    # The plate-shear cell's own checks, under the entries a user sets.
    for setting, entry in (("Particles/Polydispersity=1.5", "Particles/Polydispersity"),
                           ("Cell/Length x=2", "Cell/Length x")):
        rc, err = run([granflow, os.path.join(scenes, "dpm_plate_shear_2d.prm"), "--set", setting,
                       "--set", "Output/Directory=" + d], False)
        refused(rc, err, entry + ": ")
        check(not os.path.exists(os.path.join(d, "parameters.prm")), "no parameters.prm written")

elif case == "foreign_files":
    # Output files named outside Output/Directory that hold another run's
    # results, and a split-bottom intruder the stage would refuse.
    run(chute(d), True)
    before = files(d)
    e = os.path.join(work, "other")
    for entry, name in (("Checkpoint/File", "checkpoint.bin"), ("Output/State file", "profile.csv")):
        rc, err = run(chute(e, f"{entry}={os.path.join(d, name)}"), False)
        refused(rc, err, entry, os.path.join(d, name), "--overwrite")
    intact(before, d, "the other run's results")
    # A split-bottom intruder that the stage would refuse is refused before the flow.
    sb = os.path.join(work, "sb")
    rc, err = run([granflow, os.path.join(scenes, "split_bottom.prm"),
                   "--set", "Intruders/Size ratio=0", "--set", "Output/Directory=" + sb], False)
    refused(rc, err, "Intruders/Size ratio")
    check(not os.path.exists(os.path.join(sb, "run_complete")), "no run_complete")
    # So is one outside the dissertation buoyancy fit's 1 <= S <= 3.2: before
    # the solve writes its first file.
    sb = os.path.join(work, "sb_range")
    rc, err = run([granflow, os.path.join(scenes, "split_bottom.prm"),
                   "--set", "Intruders/Size ratio=0.5", "--set", "Output/Directory=" + sb], False)
    refused(rc, err, "Intruders (Size ratio = 0.5", "lies outside [1, 3.2]",
            "Intruders/Force model = northwestern")
    check(not os.path.exists(os.path.join(sb, "mesh_convergence.csv")), "refused before the solve")

elif case == "overwrite_keeps_previous":
    # --overwrite leaves no file of the old run beside the new results, and
    # a new run killed half-way leaves the finished one whole.
    run(chute(d), True)
    with open(os.path.join(d, "notes_of_the_old_run.txt"), "w") as f:
        f.write("written beside the first run\n")
    first = files(d)
    run(chute(d, "--overwrite", steps=200), True)
    check("notes_of_the_old_run.txt" not in files(d), "no file of the old run beside the new one")
    check(files(os.path.join(d, "previous_run")) == first, "the old run whole in previous_run/")
    second = files(d)
    # The same again, killed after its first checkpoint: the second run
    # (finished) is whole in previous_run/, the folder holds no run_complete.
    p = subprocess.Popen(chute(d, "--overwrite", steps=200000, every=100), env=ENV,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    # (Its first checkpoint: the old one has moved away, the new one is there.)
    while (os.path.exists(os.path.join(d, "run_complete")) or
           not os.path.exists(os.path.join(d, "checkpoint.bin"))) and time.time() - t0 < 60:
        time.sleep(0.02)
    p.kill()
    p.communicate()
    check(files(os.path.join(d, "previous_run")) == second,
          "after a killed --overwrite the finished run is whole in previous_run/ (run_complete too)")
    check(not os.path.exists(os.path.join(d, "run_complete")), "the killed run is not complete")
    # A data file read from the folder itself stays where it is.
    kept = os.path.join(d, "kept_state.data")
    shutil.copy(state, kept)
    run(chute(d, "--overwrite", steps=200, data=kept), True)  # a finished run to replace
    run(chute(d, "--overwrite", steps=200, data=kept), True)
    check(os.path.exists(kept), "the data file the run reads from its own folder stays there")

elif case == "unusual_inputs":
    # Inputs found by a hostile battery: each refused with what to change.
    sb = [granflow, os.path.join(scenes, "split_bottom.prm"), "--set", "Output/Directory=" + d]
    rc, err = run([granflow, scenes], False)
    refused(rc, err, scenes, "is a folder", "parameters.prm")
    rc, err = run(sb + ["--set", "Geometry/Fill height=5"], False)
    refused(rc, err, "Fill height", "H/R_s")
    rc, err = run(sb + ["--set", "Geometry/Radial cells=2000000000"], False)
    refused(rc, err, "coarse mesh does not fit in memory", "Geometry cell counts")
    rc, err = run([granflow, os.path.join(scenes, "dpm_split_bottom.prm"), "--set",
                   "Cell/Fill height=1e6", "--set", "Output/Directory=" + d], False)
    refused(rc, err, "Cell/Fill height", "GB")
    rc, err = run(chute(d, "Chute/Length x=40"), False)
    refused(rc, err, "Chute/Length x", "Particles/Data file", "20")
    check(not os.path.exists(os.path.join(d, "parameters.prm")), "no parameters.prm written")
    for name, text, names in (
            ("twice.json", '{"Scene": "couette", "Rheology": {"Model": "mu_I", "Model": "mu_e"}}',
             ["Rheology/Model", "twice"]),
            ("array.json", '{"Scene": "couette", "Rheology": {"Model": ["mu_I"]}}',
             ["Rheology/Model", "JSON array"])):
        path = os.path.join(work, name)
        with open(path, "w") as f:
            f.write(text)
        rc, err = run([granflow, path, "--set", "Output/Directory=" + d], False)
        refused(rc, err, path, *names)
    # A plate that never carries the load: no mu = NaN with exit 0.
    rc, err = run([granflow, os.path.join(scenes, "dpm_plate_shear_2d.prm"),
                   "--set", "Particles/Settling steps=0", "--set", "Particles/Steps=30",
                   "--set", "Measurements/Start step=0", "--set", "Measurements/Sample interval=1",
                   "--set", "Output/Directory=" + os.path.join(work, "plate")], False)
    refused(rc, err, "no load", "Particles/Settling steps")
    check(not os.path.exists(os.path.join(work, "plate", "run_complete")), "no run_complete")
    # Two runs naming one checkpoint file outside their folders.
    shared = os.path.join(work, "shared.bin")
    p = subprocess.Popen(chute(os.path.join(work, "a"), "Checkpoint/File=" + shared,
                               steps=200000), env=ENV, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    t0 = time.time()
    while not os.path.exists(shared + ".granflow.lock") and time.time() - t0 < 60:
        time.sleep(0.02)
    rc, err = run(chute(os.path.join(work, "b"), "Checkpoint/File=" + shared), False)
    p.kill()
    p.communicate()
    refused(rc, err, "Checkpoint/File", shared, "in use by another granflow run")
    # A restart that ends at its checkpoint's step keeps the last row of flow.csv.
    e = os.path.join(work, "zero")
    run(chute(e, steps=450, every=100000) + ["--set", "Output/Flow sample every=100"], True)
    flow = files(e)["flow.csv"]
    run(chute(e, "Particles/Restart from=" + os.path.join(e, "checkpoint.bin"), steps=450,
              every=100000) + ["--set", "Output/Flow sample every=100"], True)
    check(files(e)["flow.csv"] == flow, "a zero-step restart leaves flow.csv as it was")

elif case == "battery_two":
    # The second hostile battery's findings: each refused, naming what to change.
    sb = [granflow, os.path.join(scenes, "split_bottom.prm"), "--set", "Output/Directory=" + d]
    for value, names in (("", ["Output/Profile heights", "end with 1"]),       # was a segfault
                         ("0.5, 0.5", ["Output/Profile heights", "increasing"]),  # a false Surface line
                         ("0", ["Output/Profile heights"])):
        rc, err = run(sb + ["--set", "Output/Profile heights=" + value], False)
        refused(rc, err, *names)
    rc, err = run(sb + ["--set", "Geometry/Fill height=0.001"], False)    # ran 15x slower
    refused(rc, err, "Fill height", "two grain diameters", "Material/Particle diameter")
    couette = [granflow, os.path.join(scenes, "couette.prm"), "--set", "Output/Directory=" + d]
    rc, err = run(couette + ["--set", "Geometry/Height=0"], False)
    refused(rc, err, "Height must be positive")
    rc, err = run(couette + ["--set", "Geometry/Radial grading=1e6"], False)
    refused(rc, err, "Radial grading")
    # Exit 0 with a 131 % error against its own reference: now an error.
    rc, err = run(couette + ["--set", "Driving/Inner angular velocity=1e-9"], False)
    refused(rc, err, "semi-analytic reference", "Driving/Inner angular velocity")
    check(not os.path.exists(os.path.join(d, "run_complete")), "no run_complete")
    rc, err = run([granflow, os.path.join(scenes, "dpm_plate_shear.prm"),
                   "--set", "Cell/Gravity angle=180", "--set", "Output/Directory=" + d], False)
    refused(rc, err, "Cell/Gravity angle")
    # Output files over the run's own files or its input (lost results before).
    for sets, names in ((["Output/State file=flow.csv"], ["Output/State file", "flow.csv"]),
                        (["Checkpoint/File=parameters.prm"], ["Checkpoint/File", "parameters.prm"])):
        rc, err = run(chute(d, *sets), False)
        refused(rc, err, *names, "choose another file")
    e = os.path.join(work, "own_input")
    os.makedirs(e)
    start = os.path.join(e, "start.data")
    shutil.copy(state, start)
    rc, err = run(chute(e, "Output/State file=start.data", data=start), False)
    refused(rc, err, "Output/State file", "Particles/Data file")
    check(open(start, "rb").read() == open(state, "rb").read(), "the input data file untouched")
    # Scene files: an old entry name beside its new one, a byte-order mark,
    # JSON from --print-parameters, JSON cut short, a misspelled section,
    # a null value, --set without its argument.
    with open(os.path.join(scenes, "chute.prm")) as f:
        text = f.read()
    both = os.path.join(work, "both_names.prm")
    with open(both, "w") as f:
        f.write(text.replace("set Solids fraction", "set Solid fraction = 0.6\n  set Solids fraction", 1))
    rc, err = run([granflow, both, "--set", "Output/Directory=" + d], False)
    refused(rc, err, both, "Solids fraction", "set a second time")
    bom = os.path.join(work, "bom.prm")
    with open(bom, "w", encoding="utf-8-sig") as f:
        f.write(open(os.path.join(scenes, "couette.prm")).read())
    run([granflow, bom, "--set", "Output/Directory=" + os.path.join(work, "bom")], True)
    full = os.path.join(work, "full.json")
    with open(full, "w") as f:
        f.write(subprocess.run([granflow, "--print-parameters", "couette", "--format", "json"],
                               capture_output=True, text=True, check=True).stdout)
    run([granflow, full, "--set", "Output/Directory=" + os.path.join(work, "json")], True)
    for name, text, names in (
            ("cut.json", open(full).read()[:300], ["line", "valid JSON"]),
            ("section.json", '{"Scene": "couette", "Geomtry": {"Height": "0.01"}}', ["Geomtry/Height"]),
            ("null.json", '{"Scene": "couette", "Geometry": {"Height": null}}', ["Geometry/Height", "null"])):
        path = os.path.join(work, name)
        with open(path, "w") as f:
            f.write(text)
        rc, err = run([granflow, path, "--set", "Output/Directory=" + d], False)
        refused(rc, err, path, *names)
    rc, err = run([granflow, os.path.join(scenes, "chute.prm"), "--set"], False)
    refused(rc, err, "--set needs an argument")
    # A link in the folder to a file outside it is named as a link.
    f = os.path.join(work, "linked")
    os.makedirs(f)
    outside = os.path.join(work, "outside.data")
    with open(outside, "w") as o:
        o.write("another run's state\n")
    os.symlink(outside, os.path.join(f, "state.data"))
    rc, err = run(chute(f, "Output/State file=state.data"), False)
    refused(rc, err, "Output/State file", "symbolic link", outside)
    check(open(outside).read() == "another run's state\n", "the linked file untouched")
    # Intruders the DPM chute cannot hold, and a split-bottom release point
    # whose sphere touches the bottom: refused before any run.
    rc, err = run(chute(d, "Intruders/Intruders=S=2,mode=tethered,k=20,z=-5"), False)
    refused(rc, err, "Intruders/Intruders", "rough base")
    rc, err = run(chute(d, "Intruders/Intruders=S=10,mode=tethered,k=20,z=15"), False)
    refused(rc, err, "Intruders/Intruders", "periodic box", "Chute/Length x")
    t0 = time.time()
    rc, err = run(sb + ["--set", "Intruders/Release points=0.07 0.001"], False)
    refused(rc, err, "Intruders/Release points", "Intruders/Size ratio")
    check(time.time() - t0 < 5., "refused before the flow solve")
    # A plate run killed after a checkpoint and restarted: the same
    # plate_timeseries.csv as a straight run (rows past the checkpoint were
    # appended twice before).
    plate = [granflow, os.path.join(scenes, "dpm_plate_shear_2d.prm"), "--set", "Particles/Steps=60000",
             "--set", "Measurements/Start step=20000", "--set", "Checkpoint/Every=20000",
             "--set", "Output/Snapshot every=0"]
    straight, killed = os.path.join(work, "plate_straight"), os.path.join(work, "plate_killed")
    run(plate + ["--set", "Output/Directory=" + straight], True)
    p = subprocess.Popen(plate + ["--set", "Output/Directory=" + killed], env=ENV,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    t0 = time.time()
    while not os.path.exists(os.path.join(killed, "checkpoint.bin")) and time.time() - t0 < 60:
        time.sleep(0.01)
    time.sleep(0.3)
    p.kill()
    p.wait()
    run(plate + ["--set", "Output/Directory=" + killed,
                 "--set", "Particles/Restart from=" + os.path.join(killed, "checkpoint.bin")], True)
    for name in ("plate_timeseries.csv", "summary.csv"):
        check(files(killed).get(name) == files(straight).get(name),
              f"{name} after kill and restart equals the straight run's")
    # Another scene's checkpoint: the message says so.
    rc, err = run(chute(d, "Particles/Restart from=" + os.path.join(straight, "checkpoint.bin")),
                  False)
    refused(rc, err, "Particles/Restart from", "another scene")

else:
    sys.exit("unknown case " + case)

if failures:
    sys.exit(f"FAIL: {len(failures)} check(s) of {case} failed")
print(f"PASS: {case}")
