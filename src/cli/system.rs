//! `tempo system FILE`: what tempo derives from a system written as equations, to look at
//! before running: the Jacobian, the growth bound `L(u)` over X at the corners of the input
//! box, the invariant dimensions, and the sampled-Jacobian check, run on the spot.

use anyhow::{Result, bail};
use std::path::Path;
use tempo::audit::jacobian_violation;
use tempo::geometry::Hyperbox;
use tempo::interval::Interval;
use tempo::plan::{Experiment, SystemTask, with_system};
use tempo::system::ControlSystem;

/// Sampled (state, input) pairs of the on-the-spot Jacobian check, over X and over each of
/// a few sub-boxes.
const SAMPLES: usize = 20_000;

pub fn system(file: &Path) -> Result<()> {
    let exp = Experiment::load(file)?;
    let Some(model) = exp.config.system.equations() else {
        bail!(
            "{}: the system is the built-in {}; `tempo system` shows what is derived from a \
             system written as equations (`[system] kind = \"ode\"`)",
            file.display(),
            exp.config.system.name()
        );
    };
    let model = model?;
    let c = &exp.config;
    let boxed = |lo: &[f64], hi: &[f64]| -> Vec<Interval> {
        lo.iter()
            .zip(hi)
            .map(|(&a, &b)| Interval::new(a, b))
            .collect()
    };
    let x = boxed(&c.state.lower, &c.state.upper);
    let u = boxed(&c.input.lower, &c.input.upper);
    println!(
        "{}: {} states, {} inputs",
        file.display(),
        model.states.len(),
        model.inputs.len()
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
            .map(|(n, v)| format!("{n} = {v}"))
            .collect();
        println!("  {}:", named.join(", "));
        match model.growth_bound(&x, &point) {
            Ok(l) => {
                for row in l {
                    let cells: Vec<String> = row.iter().map(|v| format!("{v:>12.6}")).collect();
                    println!("    [{} ]", cells.join(""));
                }
            }
            Err(e) => println!("    undefined over X: {e}"),
        }
    }
    println!(
        "\nSampled-Jacobian check (central differences of f against L(u), over X and over sub-boxes):"
    );
    struct Check<'a> {
        exp: &'a Experiment,
    }
    impl SystemTask for Check<'_> {
        type Output = Vec<String>;
        fn run<S, const N: usize, const M: usize>(self, system: &S) -> Vec<String>
        where
            S: ControlSystem<N, M>,
        {
            let c = &self.exp.config;
            let (Ok(lo), Ok(hi), Ok(ulo), Ok(uhi)) = (
                <[f64; N]>::try_from(&c.state.lower[..]),
                <[f64; N]>::try_from(&c.state.upper[..]),
                <[f64; M]>::try_from(&c.input.lower[..]),
                <[f64; M]>::try_from(&c.input.upper[..]),
            ) else {
                return vec!["the state or input box has the wrong dimension".into()];
            };
            let (Ok(states), Ok(inputs)) = (Hyperbox::new(lo, hi), Hyperbox::new(ulo, uhi)) else {
                return vec!["the state or input box is empty".into()];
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
                .map(|(k, b)| match jacobian_violation(system, b, &inputs, SAMPLES, k as u64 + 1) {
                    None => format!("  over {b}: holds at {SAMPLES} samples"),
                    Some(v) => format!(
                        "  over {b}: FAILS: df_{}/dx_{} = {} at x = {:?}, u = {:?}, above L = {}",
                        v.row, v.col, v.sampled, v.state, v.input, v.bound
                    ),
                })
                .collect()
        }
    }
    for line in with_system(&exp.config.system, Check { exp: &exp }) {
        println!("{line}");
    }
    if let Some(section) = tempo::output::reference_bound::reference_bound_section(&exp.config) {
        println!("\n{section}");
    }
    Ok(())
}
