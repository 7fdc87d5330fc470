#!/usr/bin/env python3
"""Compares two results folders (say the committed results/ and a fresh reproduce --out DIR):

- every rows.csv column but the measured times (and which rows shared a build pass), row
  by row; columns the newer folder adds at the end are listed, not compared;
- tune.csv but its times;
- table.md, table.tex, witnesses.csv and every SVG figure, byte for byte;
- REPORT.md line by line, where a line may differ only in the cells of table columns that
  hold times (headers naming seconds: "build s", "solve s", ...).

run.json and rows.parquet hold provenance and times and are not compared. Prints every
difference and exits 1 if there is one.

    python3 scripts/compare-results.py results /tmp/fresh
"""
import csv
import glob
import os
import re
import sys

TIMINGS = {"build_s", "synth_s", "gb_build_s", "audit_s", "sim_s", "pass_build_s", "solve_s", "check_s", "certificate_s"}
# Which rows shared a build pass: how the run was done, not what it found.
PASS = {"build_shared_with"}
BYTE_FILES = ["table.md", "table.tex", "witnesses.csv"]


def read_csv(path):
    rows = list(csv.reader(open(path, newline="")))
    return rows[0], rows[1:]


def compare_csv(name, old, new, differences):
    (old_header, old_rows), (new_header, new_rows) = read_csv(old), read_csv(new)
    # Columns a newer version adds at the end are reported, not counted as differences;
    # a column that is gone or moved is.
    if new_header[: len(old_header)] != old_header:
        differences.append(f"{name}: columns differ")
        return
    added = new_header[len(old_header):]
    if added:
        print(f"{name}: new columns {added}")
    kept = [i for i, h in enumerate(old_header) if h not in TIMINGS | PASS]
    if len(old_rows) != len(new_rows):
        differences.append(f"{name}: {len(old_rows)} rows against {len(new_rows)}")
        return
    for a, b in zip(old_rows, new_rows):
        changed = [(old_header[i], a[i], b[i]) for i in kept if a[i] != b[i]]
        if changed:
            differences.append(f"{name} [{a[1]}]: {changed[:5]}")


def cells(line):
    return [c.strip() for c in line.strip().strip("|").split("|")]


def compare_report(old, new, differences):
    a, b = open(old).read().splitlines(), open(new).read().splitlines()
    if len(a) != len(b):
        differences.append(f"REPORT.md: {len(a)} lines against {len(b)}")
        return 0, 0
    header, changed, timing_only = None, 0, 0
    for k, (x, y) in enumerate(zip(a, b)):
        if x.startswith("| ---") and k > 0:
            header = cells(a[k - 1])
        elif not x.startswith("|"):
            header = None
        if x == y:
            continue
        changed += 1
        cx, cy = cells(x), cells(y)
        if header and len(cx) == len(cy) == len(header):
            columns = [header[i] for i in range(len(cx)) if cx[i] != cy[i]]
            if all(re.search(r"\bs\b|seconds", c) for c in columns):
                timing_only += 1
                continue
        differences.append(f"REPORT.md line {k + 1}:\n  - {x}\n  + {y}")
    return changed, timing_only


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    old, new = sys.argv[1], sys.argv[2]
    differences = []
    compared = 0
    for folder in sorted(glob.glob(os.path.join(old, "*/"))):
        name = os.path.basename(folder.rstrip("/"))
        other = os.path.join(new, name)
        if not os.path.isdir(other):
            differences.append(f"{name}: missing in {new}")
            continue
        for f in ["rows.csv", "tune.csv"]:
            if os.path.exists(os.path.join(folder, f)):
                compare_csv(f"{name}/{f}", os.path.join(folder, f), os.path.join(other, f),
                            differences)
        figures = [os.path.basename(p) for p in glob.glob(os.path.join(folder, "*.svg"))]
        for f in BYTE_FILES + figures:
            a, b = os.path.join(folder, f), os.path.join(other, f)
            if not os.path.exists(a):
                continue
            if not os.path.exists(b) or open(a, "rb").read() != open(b, "rb").read():
                differences.append(f"{name}/{f}: differs")
        compared += 1
    reports = [os.path.join(old, "REPORT.md"), os.path.join(new, "REPORT.md")]
    if all(os.path.exists(r) for r in reports):
        changed, timing_only = compare_report(*reports, differences)
        report = f"REPORT.md: {changed} lines differ, {timing_only} of them only in timing columns"
    else:
        # `tempo run` into a folder writes each experiment's report, not the joint one.
        report = "REPORT.md: not compared (" + ", ".join(r for r in reports if not os.path.exists(r)) + " missing)"
    for d in differences:
        print(d)
    print(f"{compared} experiments compared; {report}; {len(differences)} differences")
    sys.exit(1 if differences else 0)


if __name__ == "__main__":
    main()
