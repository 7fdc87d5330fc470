//! A probabilistic certificate for a controller synthesized on a sampled abstraction: an
//! upper confidence bound on the probability that a run leaves the abstraction's
//! predictions before it reaches the target.
//!
//! Evidence: for every controller pair `(q, C(q))` the runs from the start cells can visit
//! (the cells reachable from them in the abstract closed loop), `m_q` fresh samples uniform
//! in `q`, of which `k_q` miss (end outside the successors, or cross an obstacle under
//! `avoid`). The sample counts are fixed before any sample is drawn.
//!
//! 1. Per pair, a one-sided Clopper-Pearson upper bound `p_q+` on the miss probability
//!    `p_q`, at level `1 - delta / |R|` (Bonferroni over the `|R|` pairs), so that all of them
//!    hold together with probability at least `1 - delta`.
//! 2. As long as a run stays within the predictions it follows a path of the abstract closed
//!    loop, on which values strictly decrease (so paths are finite and the graph acyclic).
//!    The probability that it leaves at some step is at most the sum over its steps of the
//!    probability of a miss at that step (union bound), hence at most the largest sum of
//!    `p_q+` along any abstract path from the start cells: a longest-path sum computed in
//!    value order. The union bound needs no independence between the steps; a product form
//!    `1 - prod (1 - p_q)` would, and a run's steps are not independent (see the
//!    one-dimensional drift of `tests/pac_certificate.rs`, where it falls below the truth).
//!
//! Assumption (README): at every step the state is uniform within its cell, the distribution
//! the samples were drawn from. A run that has entered a cell through a particular face is
//! not uniform in it; the bound then speaks of the sampling distribution, not of the run.
//! The first step can do better where the start set is known: when I does not fill a start
//! cell, that cell's first step has fresh samples of its own, uniform in I and the cell
//! (`first_step` evidence, one more Clopper-Pearson bound each in the Bonferroni count).
//! When I is a single point there is nothing to bound: the one trajectory from it is
//! followed instead ([`super::sampled`]), and the per-cell bound is kept beside it for what
//! it is, a bound for states uniform in I's cells.

use crate::abstraction::Abstraction;
use crate::grid::CellId;
use crate::spec::AbstractSpec;
use crate::stats::clopper_pearson_upper;
use crate::synthesis::Solution;

/// Fresh samples and misses of one controller pair.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct PairEvidence {
    pub samples: u64,
    pub misses: u64,
}

impl std::ops::Add for PairEvidence {
    type Output = PairEvidence;
    fn add(self, other: PairEvidence) -> PairEvidence {
        PairEvidence {
            samples: self.samples + other.samples,
            misses: self.misses + other.misses,
        }
    }
}

/// Where the runs a certificate speaks of start.
#[derive(Clone, Copy, Debug)]
pub enum StartCells<'a> {
    /// Anywhere in these cells: the bound is the largest over them.
    Worst(&'a [CellId]),
    /// In a uniformly drawn one of these cells: the bound is the mean over them.
    Uniform(&'a [CellId]),
}

impl<'a> StartCells<'a> {
    fn cells(self) -> &'a [CellId] {
        match self {
            StartCells::Worst(c) | StartCells::Uniform(c) => c,
        }
    }
}

/// What the certificate says of a controller.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PacCertificate {
    /// `1 - delta`: the probability that every per-pair bound holds.
    pub confidence: f64,
    /// The most steps a run from the start cells takes in the abstract closed loop.
    pub steps: u64,
    /// Controller pairs reachable from the start cells (the Bonferroni count).
    pub pairs: u64,
    /// Fresh samples and misses over those pairs.
    pub samples: u64,
    pub misses: u64,
    /// Upper bound on the probability that a run from the start cells leaves the
    /// predictions.
    pub violation_upper: f64,
    /// Start cells whose first step was bounded from samples uniform in I and the cell
    /// rather than in the whole cell (0: the bound assumes a uniform state in I's cells).
    #[serde(default)]
    pub first_step_pairs: u64,
    /// Their fresh samples and misses (also counted in `samples` and `misses`).
    #[serde(default)]
    pub first_step_samples: u64,
    #[serde(default)]
    pub first_step_misses: u64,
    /// The same union bound on the observed miss shares, without the confidence correction:
    /// what more fresh samples alone could bring the bound down to, about.
    #[serde(default)]
    pub observed: f64,
}

/// Why no certificate can be given.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PacError {
    #[error("the controller has no finite value on every start cell")]
    Infeasible,
    #[error("confidence {0} is not in (0, 1)")]
    BadConfidence(f64),
    #[error("no evidence for the controller pair of cell {0}")]
    MissingEvidence(u32),
}

/// The certificate of `solution`'s controller on `abs` for runs from `starts`, from
/// `evidence[q]` of each cell `q` (`None` where no samples were drawn). `first_step[q]`,
/// where given, is the evidence of a start cell's first step drawn from the start set
/// within the cell; it replaces the cell's own evidence for that step.
pub fn certificate(
    abs: &Abstraction,
    spec: &AbstractSpec,
    solution: &Solution,
    evidence: &[Option<PairEvidence>],
    confidence: f64,
    starts: StartCells<'_>,
    first_step: Option<&[Option<PairEvidence>]>,
) -> Result<PacCertificate, PacError> {
    if !(confidence > 0.0 && confidence < 1.0) {
        return Err(PacError::BadConfidence(confidence));
    }
    if starts.cells().is_empty()
        || starts
            .cells()
            .iter()
            .any(|&c| !solution.value(c).is_finite())
    {
        return Err(PacError::Infeasible);
    }
    let reach = reachable(abs, spec, solution, starts.cells());
    let pairs = reach.len() as u64;
    let first: Vec<(CellId, PairEvidence)> = first_step
        .map(|f| {
            starts
                .cells()
                .iter()
                .filter(|c| !spec.is_target(**c))
                .filter_map(|&c| Some((c, f[c.index()]?)))
                .collect()
        })
        .unwrap_or_default();
    // Every bound of the certificate, the pairs' and the first steps', holds together.
    let bounds = pairs + first.len() as u64;
    let per_pair = 1.0 - (1.0 - confidence) / bounds.max(1) as f64;
    let (mut samples, mut misses) = (0u64, 0u64);
    let mut upper = vec![0.0f64; abs.num_cells()];
    let mut share = vec![0.0f64; abs.num_cells()];
    for &q in &reach {
        let e = evidence[q.index()].ok_or(PacError::MissingEvidence(q.0))?;
        samples += e.samples;
        misses += e.misses;
        upper[q.index()] = clopper_pearson_upper(e.misses, e.samples, per_pair);
        share[q.index()] = if e.samples == 0 {
            1.0
        } else {
            e.misses as f64 / e.samples as f64
        };
    }
    let mut first_upper = vec![None; abs.num_cells()];
    let mut first_share = vec![None; abs.num_cells()];
    for &(c, e) in &first {
        samples += e.samples;
        misses += e.misses;
        first_upper[c.index()] = Some(clopper_pearson_upper(e.misses, e.samples, per_pair));
        first_share[c.index()] = Some(if e.samples == 0 {
            1.0
        } else {
            e.misses as f64 / e.samples as f64
        });
    }
    let (observed, _) = violation_along_paths(
        abs,
        spec,
        solution,
        starts,
        reach.clone(),
        |q| share[q.index()],
        |q| first_share[q.index()],
    );
    let (violation_upper, steps) = violation_along_paths(
        abs,
        spec,
        solution,
        starts,
        reach,
        |q| upper[q.index()],
        |q| first_upper[q.index()],
    );
    Ok(PacCertificate {
        confidence,
        steps,
        pairs,
        samples,
        misses,
        violation_upper,
        first_step_pairs: first.len() as u64,
        first_step_samples: first.iter().map(|(_, e)| e.samples).sum(),
        first_step_misses: first.iter().map(|(_, e)| e.misses).sum(),
        observed,
    })
}

/// The union bound on leaving the predictions along the worst abstract path from `starts`
/// when the controller pair of each cell `q` misses with probability `miss(q)` (capped at
/// 1), and the most steps of such a path. `reach` is [`reachable`] from `starts`. A start
/// cell's first step misses with probability `first_miss(q)` where that is given.
pub fn violation_along_paths(
    abs: &Abstraction,
    spec: &AbstractSpec,
    solution: &Solution,
    starts: StartCells<'_>,
    reach: Vec<CellId>,
    miss: impl Fn(CellId) -> f64,
    first_miss: impl Fn(CellId) -> Option<f64>,
) -> (f64, u64) {
    // Cells in increasing value: every successor of a cell comes first (values strictly
    // decrease along the closed loop).
    let mut order = reach;
    order.sort_by(|a, b| {
        solution
            .value(*a)
            .total_cmp(&solution.value(*b))
            .then(a.cmp(b))
    });
    let mut leave = vec![0.0f64; abs.num_cells()];
    // The worst `leave` of a cell's successors: what comes after its first step.
    let mut after = vec![0.0f64; abs.num_cells()];
    let mut steps = vec![0u64; abs.num_cells()];
    for &q in &order {
        let action = solution
            .action(q)
            .expect("a reachable non-target cell has an action");
        let (mut later, mut most) = (0.0f64, 0u64);
        for s in abs.successors(q, action).iter() {
            if !spec.is_target(s) {
                later = later.max(leave[s.index()]);
                most = most.max(steps[s.index()]);
            }
        }
        leave[q.index()] = (miss(q) + later).min(1.0);
        after[q.index()] = later;
        steps[q.index()] = 1 + most;
    }
    let open = || starts.cells().iter().filter(|c| !spec.is_target(**c));
    let from = |c: &CellId| match first_miss(*c) {
        Some(p) => (p + after[c.index()]).min(1.0),
        None => leave[c.index()],
    };
    let violation = match starts {
        StartCells::Worst(_) => open().map(from).fold(0.0, f64::max),
        StartCells::Uniform(cells) => open().map(from).sum::<f64>() / cells.len() as f64,
    };
    (
        violation,
        open().map(|c| steps[c.index()]).max().unwrap_or(0),
    )
}

/// The non-target cells a run from `starts` can visit in the abstract closed loop.
pub fn reachable(
    abs: &Abstraction,
    spec: &AbstractSpec,
    solution: &Solution,
    starts: &[CellId],
) -> Vec<CellId> {
    let mut seen = vec![false; abs.num_cells()];
    let mut stack: Vec<CellId> = starts
        .iter()
        .copied()
        .filter(|c| !spec.is_target(*c))
        .collect();
    for c in &stack {
        seen[c.index()] = true;
    }
    let mut out = Vec::new();
    while let Some(q) = stack.pop() {
        out.push(q);
        let Some(action) = solution.action(q) else {
            continue;
        };
        for s in abs.successors(q, action).iter() {
            if !spec.is_target(s) && !seen[s.index()] {
                seen[s.index()] = true;
                stack.push(s);
            }
        }
    }
    out.sort();
    out
}

/// Fresh samples per pair that make the bound at most `target` when none of them misses:
/// with `K` steps and `R` pairs, `K (1 - (delta / R)^(1/m)) <= target`.
pub fn samples_for_target(steps: u64, pairs: u64, confidence: f64, target: f64) -> Option<u64> {
    if !(target > 0.0 && target < 1.0) || steps == 0 {
        return None;
    }
    let per_step = target / steps as f64;
    let alpha = (1.0 - confidence) / pairs.max(1) as f64;
    Some(((alpha.ln() / (1.0 - per_step).ln()).ceil() as u64).max(1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::abstraction::ActionId;
    use rand::rngs::Xoshiro256PlusPlus;
    use rand::{RngExt, SeedableRng};

    /// A chain 0 -> 1 -> ... -> n (the target) with one action per cell.
    fn chain(n: u32) -> (Abstraction, AbstractSpec, Solution) {
        let cells = n as usize + 1;
        let counts = (0..cells).map(|q| u32::from(q < n as usize));
        let succ = (1..=n).map(CellId).collect();
        let abs = Abstraction::from_counts(cells, 1, vec![0], counts, succ);
        let mut target = vec![false; cells];
        target[n as usize] = true;
        let spec = AbstractSpec {
            initial: vec![CellId(0)],
            target,
            obstacle: vec![false; cells],
        };
        let solution = Solution {
            value: (0..=n).map(|q| f64::from(n - q)).collect(),
            controller: (0..=n).map(|q| (q < n).then_some(ActionId(0))).collect(),
        };
        (abs, spec, solution)
    }

    fn binomial(rng: &mut Xoshiro256PlusPlus, m: u64, p: f64) -> u64 {
        (0..m).filter(|_| rng.random::<f64>() < p).count() as u64
    }

    #[test]
    fn the_bound_covers_the_true_violation_probability_at_its_confidence() {
        let n = 8u32;
        let (abs, spec, solution) = chain(n);
        let p: Vec<f64> = (0..n).map(|q| 0.002 * f64::from(q % 3 + 1)).collect();
        let truth = 1.0 - p.iter().map(|pq| 1.0 - pq).product::<f64>();
        let (m, confidence, seeds) = (400u64, 0.9, 500);
        let (mut covered, mut naive_covered) = (0, 0);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(1);
        for _ in 0..seeds {
            let mut evidence = vec![None; n as usize + 1];
            let mut naive = 0.0;
            for q in 0..n as usize {
                let misses = binomial(&mut rng, m, p[q]);
                naive += misses as f64 / m as f64;
                evidence[q] = Some(PairEvidence { samples: m, misses });
            }
            let c = certificate(
                &abs,
                &spec,
                &solution,
                &evidence,
                confidence,
                StartCells::Worst(&spec.initial),
                None,
            )
            .unwrap();
            assert_eq!((c.steps, c.pairs), (u64::from(n), u64::from(n)));
            covered += usize::from(c.violation_upper >= truth);
            // The uncorrected union bound is the certificate's `observed`.
            assert!(
                (c.observed - naive.min(1.0)).abs() < 1e-12,
                "{} {naive}",
                c.observed
            );
            assert!(c.observed <= c.violation_upper);
            naive_covered += usize::from(naive >= truth);
        }
        let share = covered as f64 / seeds as f64;
        let naive_share = naive_covered as f64 / seeds as f64;
        assert!(share >= confidence, "coverage {share} below {confidence}");
        // Without the confidence correction (the observed miss shares) it fails.
        assert!(
            naive_share < confidence,
            "uncorrected coverage {naive_share}"
        );
    }

    /// The bound on the chain of `n` pairs when each has `m` fresh samples and no miss.
    fn no_miss_bound(n: u32, m: u64) -> f64 {
        let (abs, spec, solution) = chain(n);
        let evidence: Vec<_> = (0..=n)
            .map(|q| {
                (q < n).then_some(PairEvidence {
                    samples: m,
                    misses: 0,
                })
            })
            .collect();
        let starts = StartCells::Worst(&spec.initial);
        certificate(&abs, &spec, &solution, &evidence, 0.95, starts, None)
            .unwrap()
            .violation_upper
    }

    #[test]
    fn with_no_miss_the_bound_falls_as_samples_grow() {
        let mut last = f64::INFINITY;
        for m in [10u64, 30, 100, 300, 1000, 3000] {
            let bound = no_miss_bound(5, m);
            assert!(bound < last, "{m}: {bound} after {last}");
            last = bound;
        }
        // The sample budget for a target is what the bound then meets.
        let m = samples_for_target(5, 5, 0.95, 0.01).unwrap();
        let (at, below) = (no_miss_bound(5, m), no_miss_bound(5, m - 1));
        assert!(at <= 0.01 + 1e-12 && below > 0.01, "{m}: {at} {below}");
    }

    #[test]
    fn an_infeasible_controller_or_a_bad_confidence_is_refused() {
        let (abs, spec, mut solution) = chain(3);
        let evidence = vec![
            Some(PairEvidence {
                samples: 10,
                misses: 0
            });
            4
        ];
        let certify = |solution: &Solution, confidence| {
            let starts = StartCells::Worst(&spec.initial);
            certificate(&abs, &spec, solution, &evidence, confidence, starts, None)
        };
        assert_eq!(certify(&solution, 1.0), Err(PacError::BadConfidence(1.0)));
        solution.value[0] = f64::INFINITY;
        assert_eq!(certify(&solution, 0.95), Err(PacError::Infeasible));
    }
}
