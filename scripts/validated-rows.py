#!/usr/bin/env python3
"""Reruns the committed growth-bound rows under `[integration] method = "validated"` and
writes, row by row, what changes against the committed rows.csv: transitions, domain,
target cells and the guarantee.

    scripts/validated-rows.py [--tempo target/release/tempo] [--out target/validated-rows]
                              [--results results] [--skip aircraft,...] [--reuse] [FILE ...]

A row is rerun when the validated mode can build it: a growth-bound row (under `ignore`
or `avoid`), on a grid without periodic states, at the default growth-bound scope. Each file's eligible rows are copied into a file of their own, each row with
`integration = { method = "validated" }`, and run with the file's full settings (its figures
left out, since they name rows by index). Rows that
are not eligible are listed with the reason. Files with tune or sensitivity sections are
left out (their rows are generated, not written). The table goes to `<out>/validated-rows.md`.
"""

import argparse
import csv
import re
import subprocess
import sys
import time
import tomllib
from pathlib import Path


def why_not(row, config):
    """Why the validated mode cannot build a row, or None."""
    if "sweep" in row:
        return "a sweep (its rows vary between_samples or the scope)"
    method = row.get("method", config.get("method", {}).get("kind", "growth_bound"))
    if method != "growth_bound":
        return f"method {method}"
    if config.get("state", {}).get("periodic"):
        return "periodic states"
    file_scope = config["system"].get("growth_bound", "global")
    if isinstance(file_scope, dict):
        file_scope = file_scope.get("scope", "given")
    if row.get("growth_bound", file_scope) != "global":
        return f"growth_bound {row.get('growth_bound', file_scope)}"
    return None


def row_blocks(text):
    """The `[[rows]]` blocks of a file's text: (start, end) offsets, in order. A block ends
    at the next table header or at the end of the file."""
    headers = [m.start() for m in re.finditer(r"(?m)^\[", text)]
    blocks = []
    for m in re.finditer(r"(?m)^\[\[rows\]\]\s*$", text):
        later = [h for h in headers if h > m.start()]
        blocks.append((m.start(), later[0] if later else len(text)))
    return blocks


def validated_copy(text, eligible):
    """The file's text with only the eligible rows, each made validated."""
    blocks = row_blocks(text)
    head = text[: blocks[0][0]] if blocks else text
    kept = []
    for k, (start, end) in enumerate(blocks):
        if k in eligible:
            block = text[start:end].replace(
                "[[rows]]", '[[rows]]\nintegration = { method = "validated" }', 1
            )
            kept.append(block)
    # Tables after the first row ([[figures]]) name rows by index, which the copy changes:
    # they are left out.
    return head + "".join(kept)


def read_rows(path):
    with open(path, newline="") as f:
        return {r["row"]: r for r in csv.DictReader(f)}


COLUMNS = ["transitions", "domain_cells", "target_cells", "guarantee"]


def rounded(value, digits):
    """A number of a rows.csv cell to `digits` decimals; other text as it is."""
    try:
        return f"{float(value):.{digits}f}"
    except ValueError:
        return value


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("files", nargs="*", help="experiment files (default: experiments/*.toml)")
    p.add_argument("--tempo", default="target/release/tempo", help="the tempo binary")
    p.add_argument("--out", default="target/validated-rows", help="scratch and report folder")
    p.add_argument("--results", default="results", help="the committed results")
    p.add_argument("--skip", default="", help="comma-separated file stems to leave out")
    p.add_argument(
        "--reuse",
        action="store_true",
        help="tabulate the runs already in --out instead of running a file again",
    )
    a = p.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    skip = set(filter(None, a.skip.split(",")))
    files = [Path(f) for f in a.files] or sorted(Path("experiments").glob("*.toml"))
    lines = [
        "| file | row | transitions (rk4 / validated) | domain | targets | guarantee | "
        "escaping pairs | unsafe samples | build s |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    skipped = []
    for file in files:
        name = file.stem
        text = file.read_text()
        config = tomllib.loads(text)
        if name in skip:
            skipped.append(f"`{name}`: left out by --skip")
            continue
        if "tune" in config or "sensitivity" in config:
            skipped.append(f"`{name}`: generated rows (tune or sensitivity)")
            continue
        rows = config.get("rows", [])
        eligible = set()
        for k, row in enumerate(rows):
            reason = why_not(row, config)
            label = row.get("label", f"row {k}")
            if reason:
                skipped.append(f"`{name}` `{label}`: {reason}")
            else:
                eligible.add(k)
        if not eligible:
            continue
        copy = out / f"{name}.toml"
        copy.write_text(validated_copy(text, eligible))
        if not (a.reuse and (out / "runs" / name / "rows.csv").exists()):
            started = time.time()
            run = subprocess.run(
                [a.tempo, "run", str(copy), "--out", str(out / "runs")],
                capture_output=True,
                text=True,
            )
            seconds = time.time() - started
            if run.returncode != 0:
                print(run.stderr, file=sys.stderr)
                skipped.append(f"`{name}`: the validated run failed (see above)")
                continue
            print(f"{name}: {len(eligible)} rows in {seconds:.0f} s", file=sys.stderr)
        committed = read_rows(Path(a.results) / name / "rows.csv")
        rerun = read_rows(out / "runs" / name / "rows.csv")
        for label, new in rerun.items():
            old = committed.get(label)
            if old is None:
                lines.append(f"| {name} | {label} | no committed row | | | | |")
                continue

            def pair(c, digits=None):
                o, n = old.get(c, ""), new.get(c, "")
                if digits is not None:
                    o, n = rounded(o, digits), rounded(n, digits)
                if c == "guarantee":
                    o, n = o or "infeasible", n or "infeasible"
                return f"{o} / {n}" if o != n else f"{o} (same)"

            lines.append(
                f"| {name} | {label} | {pair('transitions')} | {pair('domain_cells')} | "
                f"{pair('target_cells')} | {pair('guarantee', 2)} | {pair('escaping_pairs')} | "
                f"{pair('escape_unsafe_samples')} | "
                f"{rounded(old.get('build_s', ''), 2)} / {rounded(new.get('build_s', ''), 2)} |"
            )
    report = "\n".join(lines) + "\n\nNot rerun:\n\n" + "\n".join(f"- {s}" for s in skipped)
    (out / "validated-rows.md").write_text(report + "\n")
    print(report)


if __name__ == "__main__":
    main()
