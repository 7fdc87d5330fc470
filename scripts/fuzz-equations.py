#!/usr/bin/env python3
"""Fuzz the equation front end: hostile and random systems through `tempo system` and
`tempo check`.

Every file is run with a time limit. A run fails the fuzz when it
  - panics (exit 101) or dies by a signal (a stack overflow aborts),
  - takes longer than the limit (10 s by default) on a file under 100 kB,
  - accepts a file that must be refused (a constant that is not a number, an expression
    undefined somewhere on its box, an impossible box, a wrong type), or
  - `tempo system` and `tempo check` disagree on whether the file is acceptable.

Usage: scripts/fuzz-equations.py [--tempo target/release/tempo] [--random 300]
       [--seed 1] [--timeout 10] [--keep DIR]
Exit status 1 when any run fails; the failures are listed with their files.
"""

import argparse
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time

TEMPLATE = """title = "fuzz"
[system]
kind = "ode"
states = [{states}]
inputs = ["u"]
f = [{f}]
{extra}
[state]
lower = [{lower}]
upper = [{upper}]
cell_size = [{cells}]
[input]
lower = [-1.0]
upper = [1.0]
[integration]
max_substep = 0.02
[spec]
constrains = [0]
initial = {{ lower = [{i_lo}], upper = [{i_hi}] }}
targets = [{{ lower = [{t_lo}], upper = [{t_hi}] }}]
[cost]
kind = "time"
[[rows]]
timesteps = [0.2]
input_step = [1.0]
"""


def system_file(f, lower=(-1.0,), upper=(1.0,), extra="", states=("x",), raw_f=False):
    """A one-row experiment over the states, `f` a list of expressions (quoted unless raw)."""
    fs = f if raw_f else ", ".join(toml_string(e) for e in f)
    lo, hi = lower, upper
    span = [(b - a) if isinstance(a, float) and isinstance(b, float) else 1.0 for a, b in zip(lo, hi)]
    cells = [max(w / 10.0, 1e-9) if math.isfinite(w) and w > 0 else 0.1 for w in span]
    a0, b0 = (lo[0], hi[0]) if all(isinstance(v, float) and math.isfinite(v) for v in (lo[0], hi[0])) else (0.0, 1.0)
    return TEMPLATE.format(
        states=", ".join(toml_string(s) for s in states),
        f=fs,
        extra=extra,
        lower=", ".join(num(v) for v in lo),
        upper=", ".join(num(v) for v in hi),
        cells=", ".join(num(c) for c in cells),
        i_lo=num(a0 + 0.1 * (b0 - a0)),
        i_hi=num(a0 + 0.2 * (b0 - a0)),
        t_lo=num(a0 + 0.6 * (b0 - a0)),
        t_hi=num(a0 + 0.9 * (b0 - a0)),
    )


def num(v):
    if isinstance(v, str):
        return v
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return repr(float(v))


def toml_string(s):
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def hostile_cases():
    """(name, file text, expectation): "refuse", "accept" or "any"."""
    n = 10_000
    out = []
    add = lambda name, text, expect: out.append((name, text, expect))
    # Nesting beyond any stack.
    add("parens", system_file(["(" * n + "x" + ")" * n]), "refuse")
    add("sin_nest", system_file(["sin(" * n + "x" + ")" * n]), "refuse")
    add("unary_minus", system_file(["-" * n + "x"]), "refuse")
    add("sum_10000", system_file([" + ".join(["x"] * n)]), "refuse")
    add("power_tower", system_file(["x" + "^1" * n]), "refuse")
    add("min_nest_250", system_file(["min(x, " * 250 + "x" + ")" * 250]), "accept")
    # Long products: linear work, not quadratic.
    for k in (25, 50, 100, 200, 250):
        add(f"product_{k}", system_file([" * ".join(["(1 + 0.001*x)"] * k)]), "accept")
    for k in (1000, 3000):
        add(f"product_{k}", system_file([" * ".join(["(1 + 0.001*x)"] * k)]), "refuse")
    # Definitions that stand for trees of 2^k nodes.
    defs = {"d0": "x"}
    for k in range(1, 90):
        p = f"d{k-1}"
        defs[f"d{k}"] = f"({p} + 0.01*x) * ({p} - 0.01*x) / (2 + {p}*{p})"
    extra = "definitions = { " + ", ".join(f"{k} = {toml_string(v)}" for k, v in defs.items()) + " }"
    add("definitions_dag", system_file(["d89 + u"], (-0.5,), (0.5,), extra), "accept")
    big = " + ".join(f"{(k % 7) * 0.001} * sin(x + {k})" for k in range(280))
    add("sum_of_280_sines", system_file([big]), "accept")
    # Nearly 100 kB of definitions: 1,500 terms summed in chunks of 10 ...
    terms = {f"t{k:04d}": f"0.0001 * sin(x + {k}) * cos(0.5 * x - {k})" for k in range(1500)}
    chunks = {f"s{j:03d}": " + ".join(f"t{10 * j + i:04d}" for i in range(10)) for j in range(150)}
    wide = {**terms, **chunks}
    extra = "definitions = { " + ", ".join(f"{k} = {toml_string(v)}" for k, v in wide.items()) + " }"
    add("definitions_100kB", system_file([" + ".join(chunks) + " + u"], extra=extra), "accept")
    # ... and a chain of 2,000 definitions, each using the next (the last ready first in
    # the file's order): refused for its depth, at once.
    chain = {f"c{k:04d}": f"c{k + 1:04d} + 0.001" for k in range(2000)}
    chain["c2000"] = "x"
    extra = "definitions = { " + ", ".join(f"{k} = {toml_string(v)}" for k, v in chain.items()) + " }"
    add("definitions_chain_2000", system_file(["c0000"], extra=extra), "refuse")
    # Constants that are not numbers, wherever they stand.
    for name, e in [
        ("min_log_neg", "min(x, log(-1))"),
        ("max_sqrt_neg", "x + max(0, sqrt(-1))"),
        ("zero_over_zero", "x + 0/0"),
        ("one_over_zero", "x + 1/0"),
        ("exp_overflow", "x * exp(1000)"),
        ("neg_base_root", "x + (-8)^0.5"),
        ("huge_literal", "x + 1e999"),
        ("acos_two", "x + acos(2)"),
    ]:
        add(name, system_file([e]), "refuse")
    # Undefined somewhere over X, also where folding drops it.
    for name, e in [
        ("sqrt_over_zero", "sqrt(x)"),
        ("log_over_zero", "log(x)"),
        ("inverse_over_zero", "1/x"),
        ("asin_out", "asin(2*x)"),
        ("tan_pole", "tan(2*x)"),
        ("zero_times_log", "x + 0*log(x)"),
        ("zero_over_x", "x + 0/x"),
        ("power_zero_sqrt", "x + sqrt(x)^0"),
        ("fractional_power_neg", "x^0.5"),
    ]:
        add(name, system_file([e]), "refuse")
    # Boxes.
    add("inverted_box", system_file(["x"], (1.0,), (-1.0,)), "refuse")
    add("nan_box", system_file(["x"], (float("nan"),), (1.0,)), "refuse")
    add("inf_box", system_file(["x"], (float("-inf"),), (1.0,)), "refuse")
    add("float_wide_box", system_file(["-x + u"], (-1e308,), (1e308,)), "refuse")
    add("far_narrow_box", system_file(["sin(x) + u"], (1e8,), (1e8 + 0.5,)), "accept")
    # Types and names.
    add("f_text", system_file(['"x"'], raw_f=True).replace('f = ["x"]', 'f = "x"'), "refuse")
    add("f_numbers", system_file(["1, 2"], raw_f=True), "refuse")
    add("parameter_text", system_file(["x"], extra='parameters = { a = "1" }'), "refuse")
    add("parameter_nan", system_file(["a*x"], extra="parameters = { a = nan }"), "refuse")
    add("state_named_sin", system_file(["sin"], states=("sin",)), "refuse")
    add("empty_expression", system_file([""]), "refuse")
    add("garbage", system_file(["x $ 2"]), "refuse")
    add("unicode", system_file(["x + ∞"]), "refuse")
    add("unknown_name", system_file(["y"]), "refuse")
    add("wrong_arity", system_file(["min(x)"]), "refuse")
    add("circular_definitions", system_file(["a"], extra='definitions = { a = "b", b = "a" }'), "refuse")
    add("too_few_f", system_file(["x"], (-1.0, -1.0), (1.0, 1.0), states=("x", "y")), "refuse")
    # Periodic states: the field must repeat over the period, which must be the box.
    pi = math.pi
    circle = lambda f, period: periodic(system_file(f, (-pi,), (pi,)), period)
    add("periodic_sin", circle(["sin(x) + u"], f"[{num(-pi)}, {num(pi)}]"), "accept")
    add("periodic_not_repeating", circle(["x + u"], f"[{num(-pi)}, {num(pi)}]"), "refuse")
    add("periodic_half_frequency", circle(["sin(x / 2)"], f"[{num(-pi)}, {num(pi)}]"), "refuse")
    add("periodic_short", circle(["sin(x)"], "[-3.14159, 3.14159]"), "refuse")
    add("periodic_nan", circle(["sin(x)"], "[nan, 3.0]"), "refuse")
    add("periodic_reversed", circle(["sin(x)"], f"[{num(pi)}, {num(-pi)}]"), "refuse")
    add("periodic_text", circle(["sin(x)"], '["a", "b"]'), "refuse")
    add("periodic_not_a_list", circle(["sin(x)"], "1.0"), "refuse")
    add("periodic_three_ends", circle(["sin(x)"], f"[{num(-pi)}, 0.0, {num(pi)}]"), "refuse")
    add("periodic_unknown_state", periodic(system_file(["sin(x)"], (-pi,), (pi,)), f"[{num(-pi)}, {num(pi)}]", "y"), "refuse")
    add("periodic_wide", periodic(system_file(["sin(x)"], (-1e300,), (1e300,)), "[-1e300, 1e300]"), "refuse")
    return out


def periodic(text, period, state="x"):
    """`text` with `[state] periodic = { state = period }`."""
    return text.replace("[input]", f"periodic = {{ {state} = {period} }}\n[input]", 1)


FUNCS = ["sin", "cos", "atan", "exp", "tanh", "sqrt", "log", "abs", "asin", "cosh"]


def random_expr(rng, depth, names):
    if depth == 0 or rng.random() < 0.25:
        return rng.choice(names + ["u", str(round(rng.uniform(-3, 3), 3))])
    pick = rng.random()
    if pick < 0.45:
        op = rng.choice("+-*/")
        return f"({random_expr(rng, depth - 1, names)} {op} {random_expr(rng, depth - 1, names)})"
    if pick < 0.8:
        return f"{rng.choice(FUNCS)}({random_expr(rng, depth - 1, names)})"
    if pick < 0.9:
        return f"{rng.choice(['min', 'max'])}({random_expr(rng, depth - 1, names)}, {random_expr(rng, depth - 1, names)})"
    return f"({random_expr(rng, depth - 1, names)})^{rng.choice([2, 3, -1, 0.5])}"


def python_value(expr, env):
    """The expression's value in Python floats, or None where it is undefined."""
    table = {
        "sin": math.sin, "cos": math.cos, "atan": math.atan, "exp": math.exp,
        "tanh": math.tanh, "sqrt": math.sqrt, "log": math.log, "abs": abs,
        "asin": math.asin, "cosh": math.cosh, "min": min, "max": max,
    }
    try:
        v = eval(expr.replace("^", "**"), {"__builtins__": {}}, {**table, **env})
    except (ValueError, ZeroDivisionError, OverflowError, TypeError):
        return None
    if isinstance(v, complex) or not math.isfinite(v):
        return None
    return v


def random_cases(count, seed):
    """Random systems: refused where a sampled point shows the expression undefined."""
    rng = random.Random(seed)
    out = []
    for k in range(count):
        names = ["x", "y"]
        fs = [random_expr(rng, 3, names) for _ in names]
        lo = [round(rng.uniform(-2, 1), 2) for _ in names]
        hi = [round(a + rng.uniform(0.2, 2), 2) for a in lo]
        undefined = False
        for _ in range(200):
            env = {n: rng.uniform(a, b) for n, a, b in zip(names, lo, hi)}
            env["u"] = rng.uniform(-1, 1)
            if any(python_value(e, env) is None for e in fs):
                undefined = True
                break
        text = system_file(fs, tuple(map(float, lo)), tuple(map(float, hi)), states=tuple(names))
        out.append((f"random_{k:03d}", text, "refuse" if undefined else "any"))
    return out


def run(tempo, command, path, timeout):
    start = time.monotonic()
    try:
        p = subprocess.run([tempo, command, path], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timeout", time.monotonic() - start, ""
    elapsed = time.monotonic() - start
    if p.returncode == 101 or "panicked" in p.stderr:
        return "panic", elapsed, p.stderr[-400:]
    if p.returncode < 0 or p.returncode >= 128:
        return f"signal {p.returncode}", elapsed, p.stderr[-400:]
    return ("accepted" if p.returncode == 0 else "refused"), elapsed, p.stderr[-400:]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tempo", default="target/release/tempo", help="the tempo binary")
    ap.add_argument("--random", type=int, default=300, help="random systems to add")
    ap.add_argument("--seed", type=int, default=1, help="seed of the random systems")
    ap.add_argument("--timeout", type=float, default=10.0, help="seconds per run")
    ap.add_argument("--keep", help="write the files here and keep them")
    args = ap.parse_args()
    if not os.path.exists(args.tempo):
        sys.exit(f"{args.tempo}: no such binary; build it with cargo build --release")
    cases = hostile_cases() + random_cases(args.random, args.seed)
    directory = args.keep or tempfile.mkdtemp(prefix="tempo-fuzz-")
    os.makedirs(directory, exist_ok=True)
    failures, slowest, refused = [], (0.0, ""), 0
    for name, text, expect in cases:
        path = os.path.join(directory, f"{name}.toml")
        with open(path, "w") as f:
            f.write(text)
        outcomes = {}
        for command in ("system", "check"):
            outcome, elapsed, stderr = run(args.tempo, command, path, args.timeout)
            outcomes[command] = outcome
            slowest = max(slowest, (elapsed, f"{command} {name}"))
            if outcome not in ("accepted", "refused"):
                failures.append(f"{name}: `tempo {command}` {outcome} ({elapsed:.1f} s) {stderr.strip()[-200:]}")
            elif outcome == "accepted" and expect == "refuse":
                failures.append(f"{name}: `tempo {command}` accepted a file it must refuse")
            elif outcome == "refused" and expect == "accept":
                failures.append(f"{name}: `tempo {command}` refused a good file: {stderr.strip()[-200:]}")
        if outcomes.get("system") in ("accepted", "refused") and outcomes.get("check") in ("accepted", "refused"):
            refused += outcomes["check"] == "refused"
            if outcomes["system"] != outcomes["check"]:
                failures.append(f"{name}: `tempo system` {outcomes['system']}, `tempo check` {outcomes['check']}")
    print(f"{len(cases)} files ({len(cases) - args.random} hostile, {args.random} random), "
          f"{refused} refused by check; slowest run {slowest[0]:.2f} s ({slowest[1]})")
    for line in failures:
        print("FAIL", line)
    if not args.keep:
        shutil.rmtree(directory, ignore_errors=True)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
