#!/usr/bin/env python3
"""`tempo check`'s estimated seconds per row against the seconds the committed results
measured (results/<experiment>/rows.csv), stage by stage.

    scripts/estimate-vs-actual.py [TEMPO] [EXPERIMENTS] [RESULTS]

For each stage it prints the median and the spread of measured / estimated over the rows, and
for the whole row the share of rows within a factor 2 and 5 of the estimate. Measured
columns: build_s, synth_s, check_s (audit_s on sampled rows of results written before
check_s existed; absent on their growth-bound rows), sim_s.
"""
import csv
import glob
import os
import statistics
import subprocess
import sys

tempo = sys.argv[1] if len(sys.argv) > 1 else "target/release/tempo"
experiments = sys.argv[2] if len(sys.argv) > 2 else "experiments"
results = sys.argv[3] if len(sys.argv) > 3 else "results"


def estimates(path):
    """Row label -> (total, [build, synth, check, mc]) from `tempo check`."""
    out = subprocess.run([tempo, "check", path, "--force"], capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(out.stderr)
    lines = out.stdout.splitlines()
    rows = {}
    header = None
    for i, line in enumerate(lines):
        if line.startswith("row ") and "est. s" in line:
            header = line
            dashes = lines[i + 1]
            # Column spans from the dashes line.
            spans, start = [], None
            for k, ch in enumerate(dashes + " "):
                if ch == "-" and start is None:
                    start = k
                elif ch == " " and start is not None:
                    spans.append((start, k))
                    start = None
            names = [header[a:b].strip() for a, b in spans]
            continue
        if header is None or not line.strip() or line.startswith("---"):
            if not line.strip():
                header = None
            continue
        if line.startswith("warning") or line.startswith("+ ") or line.startswith("shard"):
            continue
        cells = {}
        for n, (a, b) in zip(names, spans):
            cells[n] = line[a:b].strip()
        # The label may be wider than its column's dashes: fall back to splitting.
        label = cells.get("label", "")
        stages = [float(v) for v in cells["build/synth/check/MC s"].split("/")]
        rows[label] = (float(cells["est. s"]), stages)
    return rows


ratios = {
    "build (growth bound)": [],
    "build (sampled)": [],
    "synth": [],
    "check": [],
    "mc": [],
    "total": [],
}
for path in sorted(glob.glob(os.path.join(experiments, "*.toml"))):
    name = os.path.splitext(os.path.basename(path))[0]
    csv_path = os.path.join(results, name, "rows.csv")
    if not os.path.exists(csv_path):
        continue
    est = estimates(path)
    for r in csv.DictReader(open(csv_path)):
        if r["quick"] == "true" or r["row"] not in est:
            continue
        total, (b, s, c, m) = est[r["row"]]
        check = r.get("check_s") or (r["audit_s"] if r["method"] == "sampled" else "")
        measured = {
            "build": float(r["build_s"]),
            "synth": float(r["synth_s"]),
            "check": float(check) if check else None,
            "mc": float(r["sim_s"]),
        }
        build = "build (sampled)" if r["method"] == "sampled" else "build (growth bound)"
        for key, stage, e in zip(
            [build, "synth", "check", "mc"], ["build", "synth", "check", "mc"], [b, s, c, m]
        ):
            if measured[stage] is not None and e > 0:
                ratios[key].append((measured[stage] / e, name, r["row"]))
        actual = sum(v for v in measured.values() if v is not None)
        shown = b + s + m + (c if measured["check"] is not None else 0.0)
        if shown > 0:
            ratios["total"].append((actual / shown, name, r["row"]))

worst = sorted(ratios["total"], key=lambda t: abs(__import__("math").log(t[0])))[-5:]
for key, values in ratios.items():
    if not values:
        continue
    v = sorted(x for x, _, _ in values)
    within2 = sum(1 for x in v if 0.5 <= x <= 2) / len(v)
    within5 = sum(1 for x in v if 0.2 <= x <= 5) / len(v)
    print(
        f"{key:20} rows {len(v):4}  measured/estimated: median {statistics.median(v):.2f}, "
        f"10% {v[len(v) // 10]:.2f}, 90% {v[(9 * len(v)) // 10]:.2f}; "
        f"within 2x {100 * within2:.0f}%, within 5x {100 * within5:.0f}%"
    )
print("farthest from the estimate (measured/estimated):")
for ratio, name, row in reversed(worst):
    print(f"  {ratio:8.2f}  {name} [{row}]")
