//! How wrong a sampled abstraction is: inclusion in the growth-bound abstraction, coverage,
//! held-out validation with fresh samples, concrete counterexamples, and whether its
//! controller can be certified on the sound abstraction after all.

use super::pac::{
    PacCertificate, PairEvidence, StartCells, certificate, reachable, samples_for_target,
};
use super::pair_flow::{PairFlow, Scratch};
use super::point::{PointOutcome, follow_point};
use crate::abstraction::sampled::{SampleNoise, stream_seed, uniform_in};
use crate::abstraction::{Abstraction, ActionId, ActionSet, GrowthBound, SampleStats, Sampled};
use crate::geometry::Hyperbox;
use crate::grid::{CellId, Grid};
use crate::integrate::Schedule;
use crate::safe_set::SafeSet;
use crate::spec::AbstractSpec;
use crate::stats::{clopper_pearson, clopper_pearson_upper};
use crate::synthesis::{Solution, evaluate_controller};
use crate::system::{ControlSystem, State};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

/// Settings of the held-out validation.
#[derive(Clone, Copy, Debug)]
pub struct ValidationOptions {
    /// `M`: fresh samples per validated pair.
    pub samples: u32,
    /// Pairs drawn uniformly (with replacement) among the available pairs.
    pub random_pairs: u32,
    /// Seed of the validation streams, independent of the build seed.
    pub seed: u64,
    /// At most this many counterexamples are kept (controller pairs first).
    pub max_witnesses: usize,
    /// Confidence of the probabilistic certificate ([`super::pac`]).
    pub pac_confidence: f64,
    /// Fresh samples per controller pair reachable from the initial set, drawn for the
    /// certificate on top of the `samples` of every controller pair.
    pub pac_samples: u32,
    /// The violation bound a user asks for: the certificate says how many fresh samples per
    /// controller pair would reach it with no miss.
    pub pac_target: f64,
    /// Whether the controller gets the certificate and the certification on the sound
    /// abstraction: both follow values that fall along every run to the target, so they
    /// apply to reach-avoid, not to a controller that holds a set.
    pub certify: bool,
}

/// Where a counterexample was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum WitnessSource {
    /// Fresh samples of the held-out validation.
    Validation,
    /// A closed-loop run of the concretized controller.
    ClosedLoop,
}

impl WitnessSource {
    pub fn name(self) -> &'static str {
        match self {
            WitnessSource::Validation => "validation",
            WitnessSource::ClosedLoop => "closed_loop",
        }
    }
}

/// A concrete counterexample: a state of the cell whose successor under the action is not
/// in the abstraction (or is outside the state box).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Witness {
    pub source: WitnessSource,
    pub cell: CellId,
    pub action: ActionId,
    /// Whether `action` is the controller's choice in `cell`.
    pub on_controller: bool,
    pub start: Vec<f64>,
    pub end: Vec<f64>,
    /// The cell reached, `None` outside the state box.
    pub reached: Option<CellId>,
    /// Under `avoid`: the first state between the sampling instants that met an obstacle or
    /// left the state box, when that is how the sample missed.
    #[serde(default)]
    pub between_samples: Option<Vec<f64>>,
}

/// Everything the audit measured.
#[derive(Clone, Debug, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct SampledAudit {
    /// Pairs with a sampled successor outside the growth-bound successors. Must be 0.
    pub inclusion_violations: u64,
    /// Sampled transitions / growth-bound transitions.
    pub coverage: f64,
    pub coverage_per_timestep: Vec<f64>,
    /// Random available pairs validated with `M` fresh samples each.
    pub validated_pairs: u64,
    pub validated_pairs_missed: u64,
    /// 95% Clopper-Pearson interval of the share of pairs with a miss.
    pub miss_share_interval: (f64, f64),
    /// The missing mass (probability that a uniform start point of a uniformly drawn
    /// available pair reaches a cell outside the abstraction): the first fresh sample of each
    /// random pair is one independent draw of that event, so `mass_misses` of
    /// `validated_pairs` draws missed, with a one-sided 95% Clopper-Pearson upper bound.
    pub mass_misses: u64,
    pub missing_mass_upper: f64,
    /// All fresh samples of the random pairs, and how many missed.
    pub validation_samples: u64,
    pub validation_misses: u64,
    /// The controller's own pairs `(q, C(q))`, each with `M` fresh samples.
    pub controller_pairs: u64,
    pub controller_pairs_missed: u64,
    pub controller_samples: u64,
    pub controller_misses: u64,
    /// Under `avoid`: fresh samples (random pairs, and controller pairs) that met an obstacle
    /// or left the state box between sampling instants, a miss class of its own (they are
    /// counted in the misses above too).
    #[serde(default)]
    pub validation_crossings: u64,
    #[serde(default)]
    pub controller_crossings: u64,
    /// Good-Turing estimate of the missing mass from the build samples alone.
    pub good_turing: f64,
    /// `max over initial cells` of the sampled controller's worst case on the growth-bound
    /// abstraction, when finite: a sound bound for the sampled controller.
    pub certified_guarantee: Option<f64>,
    /// The probabilistic certificate of the controller for runs from the initial set (none
    /// when it is infeasible).
    #[serde(default)]
    pub pac: Option<PacCertificate>,
    /// A one-point I: the one trajectory from it under the controller, followed step by step
    /// against the abstraction's predictions (then `pac` is the bound for states uniform in
    /// I's cells, kept beside it).
    #[serde(default)]
    pub from_point: Option<PointOutcome>,
    /// The certificate for runs from a uniformly drawn cell of the controller's domain.
    #[serde(default)]
    pub pac_domain: Option<PacCertificate>,
    /// Fresh samples per controller pair that would bound the violation by the target with
    /// no miss.
    #[serde(default)]
    pub pac_samples_needed: Option<u64>,
    /// The violation bound `pac_samples_needed` is for.
    #[serde(default = "default_pac_target")]
    pub pac_target: f64,
    /// Seconds spent on the certificate within the audit: its own samples, the point
    /// followed from a one-point I, and the bounds.
    #[serde(default)]
    pub certificate_s: f64,
    /// Share of the controller's cells where that worst case is finite.
    pub certified_share: f64,
    /// All misses found, and the first `max_witnesses` of them, controller pairs first.
    pub misses_found: u64,
    pub witnesses: Vec<Witness>,
}

impl SampledAudit {
    pub fn validation_miss_share(&self) -> f64 {
        ratio(self.validated_pairs_missed, self.validated_pairs)
    }

    pub fn missing_mass(&self) -> f64 {
        ratio(self.mass_misses, self.validated_pairs)
    }

    pub fn controller_miss_share(&self) -> f64 {
        ratio(self.controller_pairs_missed, self.controller_pairs)
    }
}

fn default_pac_target() -> f64 {
    0.05
}

/// The evidence of `samples` fresh samples of one pair.
fn evidence_of(samples: u32, r: &PairValidation) -> PairEvidence {
    PairEvidence {
        samples: u64::from(samples),
        misses: u64::from(r.misses),
    }
}

fn ratio(a: u64, b: u64) -> f64 {
    if b == 0 { 0.0 } else { a as f64 / b as f64 }
}

/// The fresh samples of one pair: misses and the first few witnesses.
struct PairValidation {
    misses: u32,
    /// Misses by a path that met an obstacle or left X between sampling instants.
    crossings: u32,
    /// Whether the first fresh sample missed: one independent draw per validated pair.
    first_missed: bool,
    witnesses: Vec<Witness>,
}

#[allow(clippy::too_many_arguments)]
fn validate_pair<S, const N: usize, const M: usize>(
    system: &S,
    grid: &Grid<N>,
    actions: &ActionSet<M>,
    schedule: &Schedule,
    sampled: &Abstraction,
    cell: CellId,
    action: ActionId,
    region: &Hyperbox<N>,
    on_controller: bool,
    samples: u32,
    stream: u64,
    keep: usize,
    safe: Option<&SafeSet<N>>,
) -> PairValidation
where
    S: ControlSystem<N, M>,
{
    let flow = PairFlow::new(system, actions, schedule, action, safe);
    let mut scratch = Scratch::default();
    let successors = sampled.successors(cell, action);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(stream);
    let mut out = PairValidation {
        misses: 0,
        crossings: 0,
        first_missed: false,
        witnesses: Vec::new(),
    };
    let uncertainty = system.uncertainty();
    for k in 0..samples {
        let x0: State<N> = uniform_in(&mut rng, region);
        let noise = SampleNoise::draw(&mut rng, &uncertainty);
        let (end, between_samples) = flow.end(&x0, &noise, &mut scratch);
        let reached = grid.cell_of(&noise.read(&end));
        let hit = reached.is_some_and(|c| successors.contains(c));
        out.crossings += u32::from(between_samples.is_some());
        if !hit || between_samples.is_some() {
            out.misses += 1;
            out.first_missed |= k == 0;
            if out.witnesses.len() < keep {
                out.witnesses.push(Witness {
                    source: WitnessSource::Validation,
                    cell,
                    action,
                    on_controller,
                    start: x0.to_vec(),
                    end: end.to_vec(),
                    reached,
                    between_samples,
                });
            }
        }
    }
    out
}

/// Audits a sampled abstraction against the growth-bound abstraction `growth` with the same
/// grid and actions, and against fresh samples.
#[allow(clippy::too_many_arguments)]
pub fn audit_sampled<S, const N: usize, const M: usize>(
    system: &S,
    grid: &Grid<N>,
    actions: &ActionSet<M>,
    builder: &Sampled,
    sampled: &Abstraction,
    stats: &SampleStats,
    growth: &Abstraction,
    spec: &AbstractSpec,
    initial: &Hyperbox<N>,
    cost: &(dyn Fn(CellId, ActionId) -> f64 + Sync),
    solution: &Solution,
    options: &ValidationOptions,
    safe: Option<&SafeSet<N>>,
) -> SampledAudit
where
    S: ControlSystem<N, M>,
{
    let schedule = Schedule::new(actions.timesteps(), builder.max_substep)
        .expect("the builder accepted these timesteps");
    let taus = actions.timesteps().len();

    // Inclusion: every sampled successor meets the growth-bound box of its pair. The box is
    // recomputed (centre flow and radius) so that pairs the growth bound declares
    // unavailable are checked too.
    let radii = GrowthBound::radii(system, grid, actions);
    let uncertainty = system.uncertainty();
    let z = uncertainty.measurement_error;
    let inclusion_violations: u64 = (0..grid.num_cells() as u32)
        .into_par_iter()
        .map(|c| {
            let cell = CellId(c);
            let centre = grid.centre(cell);
            let mut ends = vec![[0.0; N]; taus];
            let mut violations = 0u64;
            for (input, u) in actions.inputs().iter().enumerate() {
                let terms = system.input_terms(u);
                let mut integrated = false;
                for t in 0..taus {
                    let action = actions.action(input, t);
                    let succ = sampled.successors(cell, action);
                    if succ.is_empty() {
                        continue;
                    }
                    if !integrated {
                        schedule.flow(system, &terms, &centre, &mut ends);
                        integrated = true;
                    }
                    // As the growth-bound builder: the reading's error widens the box.
                    let radius = radii[action.index()];
                    let reach =
                        Hyperbox::around(&ends[t], &std::array::from_fn(|i| radius[i] + z[i]));
                    let range = grid.cells_meeting(&reach);
                    let inside = |s: CellId| range.is_some_and(|r| grid.block_contains(&r, s));
                    if !succ.iter().all(inside) {
                        violations += 1;
                    }
                }
            }
            violations
        })
        .sum();

    // Coverage, overall and per timestep.
    let sampled_stats = sampled.stats();
    let growth_stats = growth.stats();
    let coverage = ratio(sampled_stats.transitions, growth_stats.transitions);
    let coverage_per_timestep = (0..taus)
        .map(|t| {
            ratio(
                sampled_stats.per_timestep[t].transitions,
                growth_stats.per_timestep[t].transitions,
            )
        })
        .collect();

    // Held-out validation on the controller's own pairs.
    let validation_base = stream_seed(options.seed, CellId(u32::MAX), usize::MAX);
    let pair_stream =
        |cell: CellId, action: ActionId| stream_seed(validation_base, cell, action.index());
    let controller_cells: Vec<(CellId, ActionId)> = (0..grid.num_cells() as u32)
        .filter_map(|c| solution.action(CellId(c)).map(|a| (CellId(c), a)))
        .collect();
    let validate_with =
        |cell: CellId, action, region: &Hyperbox<N>, on_controller, stream, samples, keep| {
            validate_pair(
                system,
                grid,
                actions,
                &schedule,
                sampled,
                cell,
                action,
                region,
                on_controller,
                samples,
                stream,
                keep,
                safe,
            )
        };
    let validate = |cell: CellId, action, on_controller, stream| {
        validate_with(
            cell,
            action,
            &uncertainty.inflate(&grid.cell_box(cell)),
            on_controller,
            stream,
            options.samples,
            options.max_witnesses,
        )
    };
    let controller_results: Vec<PairValidation> = controller_cells
        .par_iter()
        .map(|&(cell, action)| validate(cell, action, true, pair_stream(cell, action)))
        .collect();

    // The certificate's own samples, on the pairs a run from I can visit, from a stream of
    // their own (so that they are independent of the validation's).
    let certificate_started = std::time::Instant::now();
    let pac_base = stream_seed(
        mix_seed(options.seed ^ 0x9ac0),
        CellId(u32::MAX),
        usize::MAX,
    );
    let from_initial = if options.certify && solution.guarantee(spec).is_some() {
        reachable(sampled, spec, solution, &spec.initial)
    } else {
        Vec::new()
    };
    let pac_results: Vec<(CellId, PairEvidence)> = from_initial
        .par_iter()
        .filter_map(|&cell| {
            let action = solution.action(cell)?;
            let stream = stream_seed(pac_base, cell, action.index());
            let region = uncertainty.inflate(&grid.cell_box(cell));
            let r = validate_with(cell, action, &region, true, stream, options.pac_samples, 0);
            Some((cell, evidence_of(options.pac_samples, &r)))
        })
        .collect();
    // Where I does not fill a start cell, that cell's first step gets fresh samples of its
    // own, uniform in I and the cell (a stream of their own again). A one-point I has one
    // trajectory, followed instead.
    let first_base = stream_seed(
        mix_seed(options.seed ^ 0xf157),
        CellId(u32::MAX),
        usize::MAX,
    );
    // Under a disturbance or a measurement error a point has many outcomes: it is then
    // sampled like any other part of I.
    let exact_point = initial.is_point() && uncertainty.is_none();
    let first_step: Vec<(CellId, PairEvidence)> = if exact_point {
        Vec::new()
    } else {
        from_initial
            .par_iter()
            .filter(|c| spec.initial.contains(c))
            .filter_map(|&cell| {
                let action = solution.action(cell)?;
                let cell_box = uncertainty.inflate(&grid.cell_box(cell));
                let region = initial.intersection(&cell_box)?;
                if region == cell_box && uncertainty.is_none() {
                    return None; // I fills the cell: its own samples are I's
                }
                let stream = stream_seed(first_base, cell, action.index());
                let r = validate_with(cell, action, &region, true, stream, options.pac_samples, 0);
                Some((cell, evidence_of(options.pac_samples, &r)))
            })
            .collect()
    };
    let from_point = (exact_point && solution.guarantee(spec).is_some()).then(|| {
        follow_point(
            system,
            grid,
            actions,
            &schedule,
            sampled,
            spec,
            solution,
            &initial.lower,
            safe,
        )
    });

    let mut certificate_s = certificate_started.elapsed().as_secs_f64();

    // Held-out validation on random available pairs, drawn with replacement.
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(mix_seed(options.seed));
    let mut random_pairs = Vec::with_capacity(options.random_pairs as usize);
    let mut attempts = 0u64;
    while random_pairs.len() < options.random_pairs as usize
        && attempts < 1000 * u64::from(options.random_pairs)
    {
        attempts += 1;
        let cell = CellId(rng.random_range(0..grid.num_cells() as u32));
        let action = ActionId(rng.random_range(0..actions.len() as u32));
        if sampled.is_available(cell, action) {
            random_pairs.push((cell, action, random_pairs.len()));
        }
    }
    let random_results: Vec<PairValidation> = random_pairs
        .par_iter()
        .map(|&(cell, action, k)| {
            let on_controller = solution.action(cell) == Some(action);
            // A stream per draw: the same pair drawn twice gets fresh samples.
            let stream = stream_seed(mix_seed(options.seed ^ 0xa5a5), cell, k);
            validate(cell, action, on_controller, stream)
        })
        .collect();

    let m = u64::from(options.samples);
    let validated_pairs = random_results.len() as u64;
    let validated_pairs_missed = random_results.iter().filter(|r| r.misses > 0).count() as u64;
    let validation_misses: u64 = random_results.iter().map(|r| u64::from(r.misses)).sum();
    let mass_misses = random_results.iter().filter(|r| r.first_missed).count() as u64;
    let controller_misses: u64 = controller_results.iter().map(|r| u64::from(r.misses)).sum();
    let crossings = |r: &[PairValidation]| r.iter().map(|r| u64::from(r.crossings)).sum();
    let witnesses: Vec<Witness> = controller_results
        .iter()
        .chain(&random_results)
        .flat_map(|r| r.witnesses.iter().cloned())
        .take(options.max_witnesses)
        .collect();

    // The probabilistic certificates, from every fresh sample of the controller's own pairs.
    let certificate_started = std::time::Instant::now();
    let mut evidence = vec![None; grid.num_cells()];
    for (&(cell, _), r) in controller_cells.iter().zip(&controller_results) {
        evidence[cell.index()] = Some(evidence_of(options.samples, r));
    }
    for &(cell, e) in &pac_results {
        evidence[cell.index()] = evidence[cell.index()].map(|v| v + e);
    }
    let mut first = vec![None; grid.num_cells()];
    for &(cell, e) in &first_step {
        first[cell.index()] = Some(e);
    }
    let certify = |starts, first: Option<&[Option<PairEvidence>]>| {
        if !options.certify {
            return None;
        }
        certificate(
            sampled,
            spec,
            solution,
            &evidence,
            options.pac_confidence,
            starts,
            first,
        )
        .ok()
    };
    let pac = certify(
        StartCells::Worst(&spec.initial),
        (!first_step.is_empty()).then_some(&first[..]),
    );
    let domain: Vec<CellId> = controller_cells.iter().map(|&(c, _)| c).collect();
    let pac_domain = certify(StartCells::Uniform(&domain), None);
    let pac_samples_needed = pac
        .as_ref()
        .and_then(|c| samples_for_target(c.steps, c.pairs, c.confidence, options.pac_target));
    certificate_s += certificate_started.elapsed().as_secs_f64();

    // Certification: the sampled controller's worst case on the sound abstraction.
    let certified = if options.certify {
        evaluate_controller(growth, spec, cost, &solution.controller)
    } else {
        vec![f64::INFINITY; grid.num_cells()]
    };
    let certified_cells = controller_cells
        .iter()
        .filter(|(c, _)| certified[c.index()].is_finite())
        .count();
    let certified_guarantee = if spec.initial.is_empty() || !options.certify {
        None
    } else {
        let worst = spec
            .initial
            .iter()
            .map(|c| certified[c.index()])
            .fold(0.0, f64::max);
        worst.is_finite().then_some(worst)
    };

    SampledAudit {
        inclusion_violations,
        coverage,
        coverage_per_timestep,
        validated_pairs,
        validated_pairs_missed,
        miss_share_interval: clopper_pearson(validated_pairs_missed, validated_pairs, 0.95),
        mass_misses,
        missing_mass_upper: clopper_pearson_upper(mass_misses, validated_pairs, 0.95),
        validation_samples: validated_pairs * m,
        validation_misses,
        controller_pairs: controller_cells.len() as u64,
        controller_pairs_missed: controller_results.iter().filter(|r| r.misses > 0).count() as u64,
        controller_samples: controller_cells.len() as u64 * m,
        controller_misses,
        validation_crossings: crossings(&random_results),
        controller_crossings: crossings(&controller_results),
        good_turing: stats.good_turing(),
        certified_guarantee,
        certified_share: ratio(certified_cells as u64, controller_cells.len() as u64),
        pac,
        from_point,
        pac_domain,
        pac_samples_needed,
        pac_target: options.pac_target,
        certificate_s,
        misses_found: validation_misses + controller_misses,
        witnesses,
    }
}

fn mix_seed(seed: u64) -> u64 {
    stream_seed(seed, CellId(0x7465_6d70), 0x6f)
}
