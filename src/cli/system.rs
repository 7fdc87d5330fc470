//! `tempo system FILE`: what tempo derives from a system written as equations, to look at
//! before running: the Jacobian, the growth bound `L(u)` over X at the corners of the input
//! box, the invariant dimensions, and the sampled-Jacobian check, run on the spot.

use anyhow::{Result, bail};
use std::path::Path;
use tempo::audit::jacobian_violation;
use tempo::display::{count, significant};
use tempo::geometry::Hyperbox;
use tempo::interval::{Interval, intervals};
use tempo::plan::{Experiment, SystemTask, validate, with_system};
use tempo::system::ControlSystem;

/// Sampled (state, input) pairs of the on-the-spot Jacobian check, over X and over each of
/// a few sub-boxes, at most ...
const SAMPLES: usize = 20_000;

/// ... and at most this many operations of the vector field's tape per box (a long
/// expression gets fewer samples, never fewer than [`MIN_SAMPLES`]), so that the check
/// takes about a second whatever the file.
const TAPE_OPERATIONS: usize = 100_000_000;

const MIN_SAMPLES: usize = 1000;

pub fn system(file: &Path) -> Result<()> {
    let exp = Experiment::load(file)?;
    let model = exp.config.system.equations()?;
    // The checks `tempo check` and `tempo run` make: what they refuse, this refuses too,
    // after showing what it could derive.
    let refusal = validate(&exp, false, false).err();
    let c = &exp.config;
    let (lower, upper) = c.state.cell_box();
    let x = intervals(&lower, &upper);
    let u = intervals(&c.input.lower, &c.input.upper);
    println!(
        "{}: {} ({}), {} ({})",
        file.display(),
        count(model.states.len(), "state"),
        model.states.join(", "),
        count(model.inputs.len(), "input"),
        model.inputs.join(", ")
    );
    println!("\nf (definitions inlined, parameters folded):");
    for (i, f) in model.f.iter().enumerate() {
        println!("  d{}/dt = {}", model.states[i], model.show(f));
    }
    println!("\nJacobian df_i/dx_j (entries not shown are 0):");
    for (i, row) in model.jacobian.iter().enumerate() {
        for (j, d) in row.iter().enumerate() {
            if d.num() != Some(0.0) {
                println!(
                    "  d f_{} / d {} = {}",
                    model.states[i],
                    model.states[j],
                    model.show(d)
                );
            }
        }
    }
    if model.flow.is_some() {
        println!(
            "\nClosed-form flow from the start state (t the time; checked against f when \
             `tempo check` or a run reads the file):"
        );
        for (i, name) in model.states.iter().enumerate() {
            if let Some(text) = model.show_flow(i) {
                println!("  {name}(t) = {text}");
            }
        }
    }
    let invariant: Vec<&str> = model
        .invariant_dims()
        .iter()
        .zip(&model.states)
        .filter_map(|(&inv, s)| inv.then_some(s.as_str()))
        .collect();
    println!(
        "\nInvariant dimensions (read by neither f nor its Jacobian): {}",
        if invariant.is_empty() {
            "none".to_string()
        } else {
            invariant.join(", ")
        }
    );
    if !c.state.periodic.is_empty() {
        let periodic: Vec<String> = c
            .state
            .periodic
            .iter()
            .map(|(name, ends)| format!("{name} over {ends:?}"))
            .collect();
        println!(
            "\nPeriodic states (the field is tested to repeat over the period; L is taken over \
             one period): {}",
            periodic.join(", ")
        );
    }
    print_uncertainty_and_sets(&exp, &model.states);
    if let Some(e) = refusal {
        bail!("tempo check refuses this file, so nothing more is derived: {e}");
    }
    println!(
        "\nGrowth bound L(u) over X (L_ii = sup df_i/dx_i, L_ij = sup |df_i/dx_j|), at the corners of the input box:"
    );
    let corners = 1usize << u.len();
    for k in 0..corners.min(16) {
        let corner: Vec<f64> = u
            .iter()
            .enumerate()
            .map(|(d, iv)| if k >> d & 1 == 1 { iv.hi } else { iv.lo })
            .collect();
        let point: Vec<Interval> = corner.iter().map(|&v| Interval::point(v)).collect();
        let named: Vec<String> = model
            .inputs
            .iter()
            .zip(&corner)
            .map(|(n, v)| format!("{n} = {}", significant(*v, 12)))
            .collect();
        println!("  {}:", named.join(", "));
        match model.growth_bound(&x, &point) {
            Ok(l) => print!("{}", matrix(&l, "    ")),
            Err(e) => println!("    undefined over X: {e}"),
        }
    }
    println!(
        "\nSampled-Jacobian check (central differences of f against L(u), over X and over sub-boxes):"
    );
    // Each sample evaluates f twice per state dimension.
    let per_sample = model.field_operations().max(1) * 2 * model.states.len();
    let samples = (TAPE_OPERATIONS / per_sample).clamp(MIN_SAMPLES, SAMPLES);
    struct Check<'a> {
        exp: &'a Experiment,
        samples: usize,
    }
    impl SystemTask for Check<'_> {
        /// A line per box, and whether the check failed there.
        type Output = Vec<(String, bool)>;
        fn run<S, const N: usize, const M: usize>(self, system: &S) -> Vec<(String, bool)>
        where
            S: ControlSystem<N, M>,
        {
            let c = &self.exp.config;
            let (lower, upper) = c.state.cell_box();
            let (Ok(lo), Ok(hi), Ok(ulo), Ok(uhi)) = (
                <[f64; N]>::try_from(&lower[..]),
                <[f64; N]>::try_from(&upper[..]),
                <[f64; M]>::try_from(&c.input.lower[..]),
                <[f64; M]>::try_from(&c.input.upper[..]),
            ) else {
                return vec![(
                    "the state or input box has the wrong dimension".into(),
                    false,
                )];
            };
            let (Ok(states), Ok(inputs)) = (Hyperbox::new(lo, hi), Hyperbox::new(ulo, uhi)) else {
                return vec![("the state or input box is empty".into(), false)];
            };
            // X itself, then its halves along each dimension: bounds over smaller boxes are
            // tighter, so they are checked too.
            let mut boxes = vec![states];
            for d in 0..N {
                let mid = 0.5 * (states.lower[d] + states.upper[d]);
                let (mut a, mut b) = (states, states);
                a.upper[d] = mid;
                b.lower[d] = mid;
                boxes.extend([a, b]);
            }
            boxes
                .iter()
                .enumerate()
                .map(|(k, b)| match jacobian_violation(system, b, &inputs, self.samples, k as u64 + 1) {
                    None => (format!("  over {b}: holds at {} samples", self.samples), false),
                    Some(v) => (
                        format!(
                            "  over {b}: FAILS: df_{}/dx_{} = {} at x = {:?}, u = {:?}, above L = {}",
                            v.row, v.col, v.sampled, v.state, v.input, v.bound
                        ),
                        true,
                    ),
                })
                .collect()
        }
    }
    let lines = with_system(&exp.config.system, Check { exp: &exp, samples });
    let failed = lines.iter().filter(|(_, failed)| *failed).count();
    for (line, _) in lines {
        println!("{line}");
    }
    if let Some(section) = tempo::output::given_bound::given_bound_section(&exp.config, &[]) {
        println!("\n{section}");
    }
    if failed > 0 {
        bail!(
            "the sampled check found a Jacobian entry above the derived bound over {}",
            count(failed, "box")
        );
    }
    Ok(())
}

/// A number in a matrix cell: six significant digits, with an exponent when it is very
/// small or very large (so `6.713e-5` keeps its digits and no cell runs into the next).
fn cell(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-3..1e6).contains(&v.abs()) {
        significant(v, 6)
    } else {
        format!("{v:.5e}")
    }
}

/// The rows of a matrix with right-aligned columns.
fn matrix(rows: &[Vec<f64>], indent: &str) -> String {
    let cells: Vec<Vec<String>> = rows
        .iter()
        .map(|r| r.iter().map(|&v| cell(v)).collect())
        .collect();
    let width = cells.iter().flatten().map(String::len).max().unwrap_or(1);
    cells
        .iter()
        .map(|r| {
            let padded: Vec<String> = r.iter().map(|c| format!("{c:>width$}")).collect();
            format!("{indent}[ {} ]\n", padded.join("  "))
        })
        .collect()
}

/// The disturbance, the measurement error and the specification's sets, with their
/// `where` conditions.
fn print_uncertainty_and_sets(exp: &Experiment, states: &[String]) {
    let c = &exp.config;
    // A bound per state, or "none" where every one is 0.
    let per_state = |v: &[f64]| -> String {
        if v.iter().all(|&b| b == 0.0) {
            return "none".into();
        }
        v.iter()
            .zip(states)
            .map(|(w, s)| format!("{s} {}", significant(*w, 6)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match c.system.uncertainty_bounds() {
        Ok((w, z)) => {
            println!("\nDisturbance |d_i| <= w_i: {}", per_state(&w));
            println!("Measurement error |e_i| <= z_i: {}", per_state(&z));
        }
        Err((key, reason)) => println!("\n{key}: {reason}"),
    }
    let dims: Vec<usize> = c
        .spec
        .constrains
        .clone()
        .unwrap_or_else(|| (0..states.len()).collect());
    let set = |b: &tempo::plan::schema::BoxConfig| -> String {
        let sides: Vec<String> = b
            .lower
            .iter()
            .zip(&b.upper)
            .enumerate()
            .map(|(k, (lo, hi))| {
                let name = dims
                    .get(k)
                    .and_then(|&d| states.get(d))
                    .map_or("?", String::as_str);
                format!(
                    "{name} in [{}, {}]",
                    significant(*lo, 12),
                    significant(*hi, 12)
                )
            })
            .collect();
        let mut text = sides.join(", ");
        if !b.conditions.is_empty() {
            text.push_str(&format!(", where {}", b.conditions.join(" and ")));
        }
        text
    };
    println!("\nSets (the state box X holds every state):");
    println!("  I:  {}", set(&c.spec.initial));
    for (k, t) in c.spec.targets.iter().enumerate() {
        println!("  F{}: {}", k + 1, set(t));
    }
    for (k, o) in c.spec.obstacles.iter().enumerate() {
        println!("  O{}: {}", k + 1, set(o));
    }
}
