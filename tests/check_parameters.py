#!/usr/bin/env python3
"""Every parameter a user can read, in every scene (issue "a clone is all a
user needs"):

1. `granflow --print-parameters SCENE` documents every entry; a
   floating-point entry (Double or a list of Doubles) says its unit in square
   brackets at the start or the end of its documentation ("[m]", "[d_b]",
   "[-]" for dimensionless). Integers (counts, steps), booleans, selections,
   file names and other text need no unit. The pattern of each entry comes
   from `granflow --print-parameters SCENE --format json`.
2. One name per concept: no scene declares a name of SYNONYMS below (the
   names the concepts had before, or near variants).
3. Old names still read: each rename of app/parameter_aliases.cc, written
   with its old name in a .prm file and in --set, is accepted with the rename
   message and resolves (OUTPUT/parameters.prm) to the same value under the
   new name (granflow SCENE.prm --print-resolved: the parameters a run would
   write to OUTPUT/parameters.prm, without running).

usage: check_parameters.py GRANFLOW SOURCE_DIR SCRATCH_DIR
Prints PASS (and exits 0) when every check holds; otherwise names each
failure and exits 1.
"""
import json
import os
import re
import shutil
import subprocess
import sys

SCENES = ["couette", "split_bottom", "chute", "dpm_chute", "dpm_plate_shear",
          "dpm_split_bottom", "chute_intruders", "plane_shear_intruders"]

# Canonical name -> names that must not appear in any scene (compared
# case-insensitively with the entry's own name, the last part of its path).
SYNONYMS = {
    "Particle diameter": ["Grain diameter", "Diameter", "Bulk diameter", "Grain size",
                          "Particle size"],
    "Particle density": ["Density", "Grain density", "Material density"],
    "Solids fraction": ["Solid fraction", "Packing fraction", "Volume fraction",
                        "Insertion packing fraction", "Settled packing fraction"],
    "dmu": ["Delta mu", "Delta_mu", "mu_2"],
    "Azimuthal cells": ["Circumferential cells"],
    "Angular velocity": ["Omega", "Rotation rate"],
    "Sample interval": ["Interval", "Sampling interval"],
    "Length x": ["Length"],
    "Contact duration": ["Contact time", "Collision time", "Collision duration"],
    "Restitution": ["Coefficient of restitution", "Restitution coefficient"],
    "Friction": ["Friction coefficient", "Coulomb friction", "Sliding friction"],
    "Directory": ["Output directory", "Output folder", "Folder"],
    "Progress every": ["Progress interval", "Print every", "Report every"],
    "Seed": ["Random seed", "RNG seed"],
}
# Substrings that mark a synonym anywhere in a name ("Insertion packing
# fraction"): the concept is the solids fraction.
SYNONYM_PARTS = {"packing fraction": "solids fraction", "solid fraction": "solids fraction"}

failures = []


def fail(msg):
    failures.append(msg)
    print("FAIL: " + msg, flush=True)


def run(cmd):
    return subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          universal_newlines=True, timeout=120)


def parse_prm(text):
    """{path: (value, documentation)} of granflow's PRM listing: the comment
    lines right above a `set` line are its documentation."""
    entries, path, doc = {}, [], []
    for line in text.splitlines():
        t = line.strip()
        if t.startswith("subsection "):
            path.append(t[len("subsection "):].strip())
            doc = []
        elif t == "end":
            path.pop()
            doc = []
        elif t.startswith("#"):
            doc.append(t[1:].strip())
        elif t.startswith("set "):
            name, _, value = t[4:].partition("=")
            value = value.split(" # default:")[0].strip()
            entries["/".join(path + [name.strip()])] = (value, " ".join(doc).strip())
            doc = []
        else:
            doc = []
    return entries


def parse_json(tree, prefix=""):
    """{path: pattern_description} of granflow's JSON listing."""
    out = {}
    for k, v in tree.items():
        if isinstance(v, dict) and "pattern_description" in v and "value" in v:
            out[prefix + k] = v["pattern_description"]
        elif isinstance(v, dict):
            out.update(parse_json(v, prefix + k + "/"))
    return out


def read_resolved(path):
    """{path: value} of a resolved parameters.prm (deal.II's short PRM)."""
    values, section = {}, []
    for line in open(path):
        t = line.split("#")[0].strip()
        if t.startswith("subsection "):
            section.append(t[len("subsection "):].strip())
        elif t == "end":
            section.pop()
        elif t.startswith("set "):
            k, _, v = t[4:].partition("=")
            values["/".join(section + [k.strip()])] = v.strip()
    return values


UNIT = re.compile(r"^\[[^\[\]=]{1,40}\]")
UNIT_END = re.compile(r"\[[^\[\]=]{1,40}\]\.?$")


def needs_unit(pattern):
    return pattern.startswith("[Double") or pattern.startswith("[List of <[Double")


def variant(default, pattern):
    """A valid value other than the default, for the alias checks."""
    if pattern.startswith("[Integer"):
        return str(int(default) + 1)
    x = float(default)
    return "0.5" if x == 0.0 else repr(round(x * 0.9, 10))


def main():
    granflow, source, scratch = sys.argv[1:4]
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)

    # ------------------------------------------------ 1. documentation, units
    declared, patterns, n_entries = {}, {}, 0
    for scene in SCENES:
        r = run([granflow, "--print-parameters", scene])
        rj = run([granflow, "--print-parameters", scene, "--format", "json"])
        if r.returncode != 0 or rj.returncode != 0:
            fail(f"{scene}: --print-parameters failed: {r.stderr.strip()} {rj.stderr.strip()}")
            continue
        entries = parse_prm(r.stdout)
        pat = parse_json(json.loads(rj.stdout))
        if set(entries) != set(pat):
            fail(f"{scene}: the PRM and JSON listings differ in "
                 f"{sorted(set(entries) ^ set(pat))}")
        declared[scene], patterns[scene] = entries, pat
        n_entries += len(entries)
        for path, (value, doc) in sorted(entries.items()):
            p = pat.get(path, "")
            if not doc:
                fail(f"{scene}: '{path}' has no documentation")
            elif needs_unit(p) and not (UNIT.search(doc) or UNIT_END.search(doc)):
                fail(f"{scene}: '{path}' ({p}) gives no unit in brackets at the start or end "
                     f"of its documentation ('[m]', '[d_b]', '[-]' ...): '{doc}'")
    print(f"documentation: {n_entries} entries in {len(declared)} scenes checked", flush=True)

    # ----------------------------------------------- 2. one name per concept
    forbidden = {s.lower(): canon for canon, syns in SYNONYMS.items() for s in syns}
    for scene, entries in declared.items():
        for path in entries:
            name = path.split("/")[-1]
            low = name.lower()
            if low in forbidden:
                fail(f"{scene}: '{path}' is a synonym of '{forbidden[low]}' (one name per "
                     "concept in every scene)")
            for part, canon in SYNONYM_PARTS.items():
                if part in low:
                    fail(f"{scene}: '{path}' says '{part}': the concept is '{canon}'")
    print("names: no synonyms of " + ", ".join(sorted(SYNONYMS)), flush=True)

    # ---------------------------------------------------- 3. old names read
    table = open(os.path.join(source, "app", "parameter_aliases.cc")).read()
    aliases = re.findall(r'\{"([^"]+)",\s*"([^"]+)",\s*"([^"]+)"\}', table)
    if not aliases:
        fail("no alias found in app/parameter_aliases.cc")
    n_checked = 0
    for section, old, new in aliases:
        old_path, new_path = f"{section}/{old}", f"{section}/{new}"
        users = [s for s in declared if new_path in declared[s]]
        if not users:
            fail(f"alias {old_path} -> {new_path}: no scene declares {new_path}")
        for s in declared:
            if old_path in declared[s]:
                fail(f"alias {old_path} -> {new_path}: {s} still declares {old_path}")
        for scene in users:
            value = variant(declared[scene][new_path][0], patterns[scene][new_path])
            results = {}
            for how in ("prm", "set"):
                out = os.path.join(scratch, f"{scene}_{how}_{re.sub('[^A-Za-z0-9]', '_', old)}")
                prm = os.path.join(scratch, os.path.basename(out) + ".prm")
                levels = section.split("/")
                lines = [f"set Scene = {scene}"]
                lines += [f"{'  ' * i}subsection {lv}" for i, lv in enumerate(levels)]
                if how == "prm":
                    lines.append(f"{'  ' * len(levels)}set {old} = {value}   # the old name")
                line_no = len(lines)
                lines += [f"{'  ' * i}end" for i in reversed(range(len(levels)))]
                with open(prm, "w") as f:
                    f.write("\n".join(lines) + "\n")
                cmd = [granflow, prm, "--set", "Output/Directory=" + out]
                if how == "set":
                    cmd += ["--set", f"{old_path}={value}"]
                cmd.append("--print-resolved")
                r = run(cmd)
                where = (f"line {line_no} of {prm}" if how == "prm" else
                         f"--set '{old_path}={value}'")
                message = (f"granflow: '{old_path}' is now '{new_path}'; please rename it "
                           f"({where})")
                if message not in r.stderr.splitlines():
                    fail(f"{scene}, {old_path} in {how}: no line '{message}' in stderr:\n"
                         f"{r.stderr.strip()}")
                if r.returncode != 0 or os.path.exists(out):
                    fail(f"{scene}: {' '.join(cmd)} exited {r.returncode} (or wrote {out}): "
                         f"{r.stderr.strip()}")
                    continue
                resolved = out + ".resolved.prm"
                with open(resolved, "w") as f:
                    f.write(r.stdout)
                vals = read_resolved(resolved)
                results[how] = vals.get(new_path)
                if old_path in vals:
                    fail(f"{scene}: resolved parameters still hold {old_path}")
            if results.get("prm") != value or results.get("set") != value:
                fail(f"{scene}: {old_path} = {value} resolved to {new_path} = "
                     f"{results.get('prm')} (.prm) and {results.get('set')} (--set)")
            n_checked += 1
    print(f"aliases: {len(aliases)} renames, {n_checked} (rename, scene) pairs read from a .prm "
          "and from --set", flush=True)

    if failures:
        print(f"{len(failures)} failure(s)")
        return 1
    print("PASS")
    return 0


if __name__ == "__main__":
    sys.exit(main())
