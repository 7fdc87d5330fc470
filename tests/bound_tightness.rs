//! How close the derived growth bound comes to the true sup of each Jacobian entry: on
//! SCOTS's aircraft, and over random systems. The sup is estimated from a dense sample, so
//! it is at most the true one: a bound below it would be unsound, and a ratio of bound to
//! it overstates the true ratio, never understates it.

use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use std::collections::BTreeMap;
use std::path::Path;
use tempo::equations::{Equations, Model};
use tempo::interval::Interval;
use tempo::plan::Experiment;

/// The largest `df_i/dx_i` (diagonal) and `|df_i/dx_j|` over a grid of `per_dim` points a
/// side and as many random points, at input `u`.
fn sampled_sup(model: &Model, x: &[Interval], u: &[f64], per_dim: usize, seed: u64) -> Vec<f64> {
    let n = x.len();
    let mut sup = vec![f64::NEG_INFINITY; n * n];
    let mut take = |p: &[f64]| {
        let j = model.jacobian_at(p, u);
        for a in 0..n {
            for b in 0..n {
                let v = if a == b { j[a][b] } else { j[a][b].abs() };
                if v.is_finite() {
                    sup[a * n + b] = sup[a * n + b].max(v);
                }
            }
        }
    };
    let total = per_dim.pow(n as u32);
    for k in 0..total {
        let mut rest = k;
        let p: Vec<f64> = x
            .iter()
            .map(|s| {
                let i = rest % per_dim;
                rest /= per_dim;
                s.lo + (s.hi - s.lo) * i as f64 / (per_dim - 1) as f64
            })
            .collect();
        take(&p);
    }
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    for _ in 0..total {
        let p: Vec<f64> = x.iter().map(|s| rng.random_range(s.lo..=s.hi)).collect();
        take(&p);
    }
    sup
}

fn aircraft() -> (Model, Vec<Interval>, Experiment) {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/aircraft.toml");
    let exp = Experiment::load(&file).unwrap();
    let model = exp.config.system.equations().unwrap();
    let x = exp
        .config
        .state
        .lower
        .iter()
        .zip(&exp.config.state.upper)
        .map(|(&a, &b)| Interval::new(a, b))
        .collect();
    (model, x, exp)
}

/// `d(gamma')/dv` was derived 1.69x above its sup at alpha = 0: the quotient rule's form,
/// enclosed over the whole box, takes `v_hi` in its numerator and `v_lo` in its
/// denominator. Subdivision brings it within 5% at every input of SCOTS's grid.
#[test]
fn the_aircraft_entry_of_gamma_in_v_is_within_five_percent_of_its_sup() {
    let (model, x, _) = aircraft();
    for thrust in [0.0, 32000.0] {
        for k in 0..8 {
            let alpha = k as f64 * 0.019634954084936207;
            let u = [thrust, alpha];
            let point = [Interval::point(thrust), Interval::point(alpha)];
            let bound = model.growth_bound(&x, &point).unwrap()[1][0];
            let sup = sampled_sup(&model, &x[..], &u, 40, k)[3];
            assert!(bound >= sup, "unsound at {u:?}: {bound} < {sup}");
            assert!(bound <= 1.05 * sup, "at {u:?}: {bound} vs sup {sup}");
            let before = model.growth_bound_unrefined(&x, &point).unwrap()[1][0];
            assert!(before >= bound);
            println!(
                "thrust {thrust}, alpha {alpha:.4}: d(gamma')/dv bound {bound:.4e} (one \
                 enclosure over X: {before:.4e}), sampled sup {sup:.4e}"
            );
        }
    }
}

/// A random expression over the states `x0`, `x1` and the input `u`.
fn random_expr(rng: &mut Xoshiro256PlusPlus, depth: u32) -> String {
    let leaf = |rng: &mut Xoshiro256PlusPlus| match rng.random_range(0..4) {
        0 => "x0".to_string(),
        1 => "x1".to_string(),
        2 => "u".to_string(),
        _ => format!("{:.2}", rng.random_range(-2.0..2.0)),
    };
    if depth == 0 || rng.random_range(0.0..1.0) < 0.2 {
        return leaf(rng);
    }
    match rng.random_range(0..10) {
        0..=3 => {
            let op = ["+", "-", "*", "/"][rng.random_range(0..4)];
            format!(
                "({} {op} {})",
                random_expr(rng, depth - 1),
                random_expr(rng, depth - 1)
            )
        }
        4..=7 => {
            let f = ["sin", "cos", "exp", "atan", "tanh", "sqrt", "log"][rng.random_range(0..7)];
            format!("{f}({})", random_expr(rng, depth - 1))
        }
        8 => format!(
            "{}({}, {})",
            ["min", "max"][rng.random_range(0..2)],
            random_expr(rng, depth - 1),
            random_expr(rng, depth - 1)
        ),
        _ => format!(
            "({})^{}",
            random_expr(rng, depth - 1),
            rng.random_range(2..4)
        ),
    }
}

/// Over random systems of two states, bound / sampled sup of every entry whose sampled sup
/// is positive: never below 1, and at most 1.5 at the 90th percentile.
#[test]
fn random_systems_get_bounds_close_to_their_sup() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let states = vec!["x0".to_string(), "x1".to_string()];
    let inputs = vec!["u".to_string()];
    let (parameters, definitions) = (BTreeMap::new(), BTreeMap::new());
    let (mut ratios, mut before, mut systems) = (Vec::new(), Vec::new(), 0);
    while systems < 150 {
        let f = [random_expr(&mut rng, 3), random_expr(&mut rng, 3)];
        let lo: Vec<f64> = (0..2).map(|_| rng.random_range(-2.0..1.0)).collect();
        let x: Vec<Interval> = lo
            .iter()
            .map(|&a| Interval::new(a, a + rng.random_range(0.2..2.0)))
            .collect();
        let u = rng.random_range(-1.0..1.0);
        let Ok(model) = Model::new(&Equations {
            states: &states,
            inputs: &inputs,
            parameters: &parameters,
            definitions: &definitions,
            f: &f,
        }) else {
            continue;
        };
        let point = [Interval::point(u)];
        if model.check_over(&x, &point).is_err() {
            continue;
        }
        systems += 1;
        let bound = model.growth_bound(&x, &point).unwrap();
        let plain = model.growth_bound_unrefined(&x, &point).unwrap();
        let sup = sampled_sup(&model, &x, &[u], 60, systems);
        for (k, &s) in sup.iter().enumerate() {
            let (i, j) = (k / 2, k % 2);
            let b = bound[i][j];
            let slack = 1e-9 * (1.0 + s.abs());
            assert!(
                b >= s - slack,
                "f = {f:?} over {x:?} at u = {u}: entry ({i}, {j}) bound {b} below sampled {s}"
            );
            if s > 1e-6 {
                ratios.push(b / s);
                before.push(plain[i][j] / s);
            }
        }
    }
    let pct = |v: &mut Vec<f64>, p: f64| {
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * p).round() as usize]
    };
    let (p50, p90, p99) = (
        pct(&mut ratios, 0.5),
        pct(&mut ratios, 0.9),
        pct(&mut ratios, 0.99),
    );
    let (b50, b90, b99) = (
        pct(&mut before, 0.5),
        pct(&mut before, 0.9),
        pct(&mut before, 0.99),
    );
    println!(
        "{} entries of {systems} systems: bound / sampled sup median {p50:.3}, 90th {p90:.3}, \
         99th {p99:.3} (one enclosure over X: {b50:.3}, {b90:.3}, {b99:.3})",
        ratios.len()
    );
    assert!(p90 <= 1.5, "90th percentile {p90}");
}

/// `grid = "scots"`: the aircraft's cells are SCOTS's 362 x 67 x 335 points, and the row at
/// 1.5 x eta SCOTS's 2,428,470; the file's box is SCOTS's `[lb, ub]`, unchanged.
#[test]
fn the_aircraft_file_has_scots_grid_points_as_cells() {
    let (_, _, exp) = aircraft();
    assert_eq!(
        exp.config.state.lower,
        vec![58.0, -3.0 * std::f64::consts::PI / 180.0, 0.0]
    );
    let rows = tempo::plan::estimate::row_summaries(&exp, false).unwrap();
    let cells: Vec<u64> = rows.iter().map(|r| r.cells).collect();
    assert_eq!(cells[0], 362 * 67 * 335);
    let coarse = rows
        .iter()
        .find(|r| r.label.contains("1.5 eta"))
        .expect("the row at 1.5 x eta");
    assert_eq!(coarse.cells, 2_428_470);
}

/// A box that holds no multiple of the cell size has no SCOTS grid: refused by name.
#[test]
fn a_scots_grid_without_points_is_refused() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/aircraft.toml"),
    )
    .unwrap()
    .replace("upper = [83.0, 0.0, 56.0]", "upper = [58.05, 0.0, 56.0]")
    .replace(
        "lower = [58.0, -0.05235987755982988, 0.0]",
        "lower = [58.02, -0.05235987755982988, 0.0]",
    );
    let exp = Experiment::parse(Path::new("experiments/aircraft.toml"), &text).unwrap();
    let e = tempo::plan::validate(&exp, false, true)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("state.lower") && e.contains("no multiple"),
        "{e}"
    );
}
