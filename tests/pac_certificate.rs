//! The probabilistic certificate of a sampled controller on a system where every miss
//! probability is known in closed form: a one-dimensional drift `x' = u` on `[0, 12]` with
//! cells of width 1, one input `u = 1 + f` and one timestep of 1 s. Cell `[k, k + 1]` flows
//! to `[k + 1 + f, k + 2 + f]`: a share `1 - f` of it lands in cell `k + 1`, a share `f` in
//! cell `k + 2`. A sampled abstraction with few samples misses cell `k + 2` on some pairs,
//! and on exactly those a uniform state of the cell misses with probability `f`. The initial
//! set `[0.1, 0.9]` does not fill its cell: all of its image lands in cell 1, so the first
//! step from I misses only where cell 1 is not predicted.

mod common;
use tempo::abstraction::{
    Abstraction, AbstractionBuilder, ActionId, ActionSet, GrowthBound, OutOfDomain, Sampled,
};
use tempo::audit::{StartCells, ValidationOptions, audit_sampled, pac, violation_along_paths};
use tempo::geometry::Hyperbox;
use tempo::grid::{CellId, Grid};
use tempo::spec::{AbstractSpec, ReachAvoid};
use tempo::synthesis::{Solution, SynthesisOptions, worst_case_value};
use tempo::system::{ControlSystem, GrowthMatrix, Input, State};

/// The share of a cell's image that lands one cell further than the next.
const F: f64 = 0.02;
const CELLS: usize = 12;

struct Drift;

impl ControlSystem<1, 1> for Drift {
    type InputTerms = f64;
    type ExactPass = ();

    fn name(&self) -> &'static str {
        "drift"
    }

    fn input_terms(&self, u: &Input<1>) -> f64 {
        u[0]
    }

    fn vector_field_with(&self, _x: &State<1>, u: &f64) -> State<1> {
        [*u]
    }

    fn growth_bound(&self, _u: &Input<1>, _states: &Hyperbox<1>) -> GrowthMatrix<1> {
        GrowthMatrix::<1>::zeros()
    }

    fn field_enclosure(&self, u: &Input<1>, _region: &Hyperbox<1>) -> Hyperbox<1> {
        Hyperbox {
            lower: [u[0]],
            upper: [u[0]],
        }
    }
}

struct Problem {
    grid: Grid<1>,
    actions: ActionSet<1>,
    spec: AbstractSpec,
    initial: Hyperbox<1>,
}

const INITIAL: [f64; 2] = [0.1, 0.9];

fn problem() -> Problem {
    let grid = Grid::new(Hyperbox::new([0.0], [CELLS as f64]).unwrap(), [1.0]).unwrap();
    let actions = ActionSet::new(vec![[1.0 + F]], vec![1.0]);
    let initial = Hyperbox::new([INITIAL[0]], [INITIAL[1]]).unwrap();
    let spec = AbstractSpec::new(
        &grid,
        &ReachAvoid {
            initial,
            targets: vec![Hyperbox::new([10.0], [CELLS as f64]).unwrap()],
            obstacles: vec![],
            safe: Vec::new(),
            conditions: Default::default(),
        },
    );
    Problem {
        grid,
        actions,
        spec,
        initial,
    }
}

/// The exact miss probability of the controller pair of cell `k` from a uniform state of
/// the cell: the shares of its image in cells the abstraction does not predict.
fn true_miss(abs: &Abstraction, solution: &Solution, k: CellId) -> f64 {
    let Some(action) = solution.action(k) else {
        return 0.0;
    };
    let succ = abs.successors(k, action);
    let missing = |j: u32, share: f64| if succ.contains(CellId(j)) { 0.0 } else { share };
    missing(k.0 + 1, 1.0 - F) + missing(k.0 + 2, F)
}

/// Where the run from `x0` first leaves the predictions: the step and the cell it reached
/// (`None`: it stays inside them up to the target).
fn departure(
    abs: &Abstraction,
    spec: &AbstractSpec,
    solution: &Solution,
    x0: f64,
) -> Option<(u64, u32)> {
    let mut x = x0;
    let mut cell = CellId(x.floor() as u32);
    let mut step = 0;
    while !spec.is_target(cell) {
        let action = solution
            .action(cell)
            .expect("a predicted cell has an action");
        x += 1.0 + F;
        let next = CellId(x.floor() as u32);
        if !abs.successors(cell, action).contains(next) {
            return Some((step, next.0));
        }
        cell = next;
        step += 1;
    }
    None
}

/// The exact miss probability of the first step from a uniform state of I: its whole image
/// `[1.12, 1.92]` lies in cell 1.
fn first_step_miss(abs: &Abstraction, solution: &Solution) -> f64 {
    let action = solution.action(CellId(0)).expect("cell 0 has an action");
    if abs.successors(CellId(0), action).contains(CellId(1)) {
        0.0
    } else {
        1.0
    }
}

/// The exact probability that a run from a uniform state of I leaves the predictions
/// before the target. The run `x0 + (1 + f) t` crosses a cell edge where `x0` is one of the
/// fractional parts of `-(1 + f) t`; between two such points every run takes the same cells.
fn true_violation(abs: &Abstraction, spec: &AbstractSpec, solution: &Solution) -> f64 {
    let mut cuts: Vec<f64> = (0..=CELLS)
        .map(|t| {
            let shift = (1.0 + F) * t as f64;
            shift.ceil() - shift
        })
        .filter(|&c| INITIAL[0] < c && c < INITIAL[1])
        .chain(INITIAL)
        .collect();
    cuts.sort_by(f64::total_cmp);
    cuts.windows(2)
        .filter(|w| w[1] > w[0])
        .filter(|w| departure(abs, spec, solution, 0.5 * (w[0] + w[1])).is_some())
        .map(|w| w[1] - w[0])
        .sum::<f64>()
        / (INITIAL[1] - INITIAL[0])
}

fn options(seed: u64, confidence: f64, pac_samples: u32) -> ValidationOptions {
    ValidationOptions {
        samples: 50,
        random_pairs: 10,
        seed,
        max_witnesses: 0,
        pac_confidence: confidence,
        pac_samples,
        pac_target: 0.05,
        certify: true,
    }
}

/// A sampled abstraction of the drift with its growth-bound twin and controller.
struct Built {
    builder: Sampled,
    sampled: Abstraction,
    stats: tempo::abstraction::SampleStats,
    growth: Abstraction,
    solution: Solution,
}

fn built(p: &Problem, samples: u32, seed: u64) -> Built {
    let builder = Sampled {
        samples,
        seed,
        corners: false,
        policy: OutOfDomain::Conservative,
        max_substep: 0.5,
    };
    let (sampled, stats) = builder
        .build_with_stats(&Drift, &p.grid, &p.actions, &|_| {})
        .unwrap();
    let growth = GrowthBound::new(0.5)
        .build(&Drift, &p.grid, &p.actions, &|_| {})
        .unwrap();
    let solution = worst_case_value(&sampled, &p.spec, unit_cost, SynthesisOptions::default());
    Built {
        builder,
        sampled,
        stats,
        growth,
        solution,
    }
}

fn unit_cost(_: CellId, _: ActionId) -> f64 {
    1.0
}

impl Built {
    fn audit(&self, p: &Problem, options: &ValidationOptions) -> tempo::audit::SampledAudit {
        self.audit_from(p, &p.initial, options)
    }

    fn audit_from(
        &self,
        p: &Problem,
        initial: &Hyperbox<1>,
        options: &ValidationOptions,
    ) -> tempo::audit::SampledAudit {
        audit_sampled(
            &Drift,
            &p.grid,
            &p.actions,
            &self.builder,
            &self.sampled,
            &self.stats,
            &self.growth,
            &p.spec,
            initial,
            &unit_cost,
            &self.solution,
            options,
            None,
        )
    }
}

/// Builds the sampled abstraction of seed `seed` with 30 samples per cell, synthesizes and
/// audits it.
fn certified(
    p: &Problem,
    seed: u64,
    confidence: f64,
    pac_samples: u32,
) -> (Abstraction, Solution, tempo::audit::SampledAudit) {
    let b = built(p, 30, seed);
    let audit = b.audit(p, &options(seed ^ 0xabc, confidence, pac_samples));
    (b.sampled, b.solution, audit)
}

#[test]
fn the_certificate_covers_the_exact_violation_probability_at_its_confidence() {
    let p = problem();
    let (confidence, seeds) = (0.9, 300u64);
    let (mut covered, mut naive_covered, mut with_misses) = (0, 0, 0);
    for seed in 0..seeds {
        let (sampled, solution, audit) = certified(&p, seed, confidence, 2_000);
        let truth = true_violation(&sampled, &p.spec, &solution);
        let c = audit.pac.expect("the drift reaches the target from I");
        assert_eq!(c.steps, 10, "seed {seed}: 10 steps along the worst path");
        assert_eq!(c.pairs, 10, "seed {seed}: cells 0 to 9");
        assert_eq!(c.first_step_pairs, 1, "seed {seed}: I does not fill cell 0");
        covered += usize::from(c.violation_upper >= truth);
        with_misses += usize::from(truth > 0.0);

        // Without the confidence correction: the same union bound on the observed miss
        // shares of as many fresh samples per pair.
        let reach = pac::reachable(&sampled, &p.spec, &solution, &p.spec.initial);
        let per_pair = u64::from(2_000u32 + 50);
        let mut rng = <rand::rngs::Xoshiro256PlusPlus as rand::SeedableRng>::seed_from_u64(seed);
        let observed: Vec<f64> = (0..CELLS as u32)
            .map(|k| {
                let pk = true_miss(&sampled, &solution, CellId(k));
                let misses = (0..per_pair)
                    .filter(|_| rand::RngExt::random::<f64>(&mut rng) < pk)
                    .count();
                misses as f64 / per_pair as f64
            })
            .collect();
        let (naive, _) = violation_along_paths(
            &sampled,
            &p.spec,
            &solution,
            StartCells::Worst(&p.spec.initial),
            reach,
            |q| observed[q.index()],
            |q| (q.0 == 0).then(|| first_step_miss(&sampled, &solution)),
        );
        naive_covered += usize::from(naive >= truth);
    }
    let share = covered as f64 / seeds as f64;
    let naive_share = naive_covered as f64 / seeds as f64;
    assert!(
        with_misses as u64 > seeds * 9 / 10,
        "the abstractions should miss on most seeds: {with_misses}"
    );
    assert!(share >= confidence, "coverage {share} below {confidence}");
    assert!(
        naive_share < confidence,
        "uncorrected coverage {naive_share} should fall below {confidence}"
    );
}

#[test]
fn the_audit_counts_misses_at_the_true_rate() {
    // The certificate's samples on the pairs from I miss at the closed-form rate: over the
    // pairs and seeds, the miss share is within 5 standard errors of the true one.
    let p = problem();
    let (mut misses, mut samples, mut expected) = (0u64, 0u64, 0.0f64);
    for seed in 0..20 {
        let (sampled, solution, audit) = certified(&p, seed, 0.95, 5_000);
        let c = audit.pac.unwrap();
        misses += c.misses;
        samples += c.samples;
        let per_pair = (c.samples - c.first_step_samples) as f64 / c.pairs as f64;
        expected += (0..10)
            .map(|k| per_pair * true_miss(&sampled, &solution, CellId(k)))
            .sum::<f64>()
            + c.first_step_samples as f64 * first_step_miss(&sampled, &solution);
    }
    let sd = expected.sqrt();
    assert!(
        (misses as f64 - expected).abs() < 5.0 * sd,
        "{misses} misses in {samples} samples, {expected:.0} expected"
    );
}

#[test]
fn with_no_miss_more_fresh_samples_give_a_smaller_bound() {
    // With enough build samples every pair predicts both cells: no fresh sample misses, and
    // the bound falls with the certificate's samples alone.
    let p = problem();
    let b = built(&p, 2_000, 3);
    let mut last = f64::INFINITY;
    for m in [100u32, 300, 1_000, 3_000, 10_000] {
        let audit = b.audit(&p, &options(7, 0.95, m));
        let c = audit.pac.unwrap();
        assert_eq!(c.misses, 0, "{m}: every successor is predicted");
        assert!(
            c.violation_upper < last,
            "{m}: {} after {last}",
            c.violation_upper
        );
        last = c.violation_upper;
    }
    assert!(last < 0.05, "10,000 samples per pair: {last}");
}

#[test]
fn a_box_initial_set_inside_one_cell_draws_its_first_step_inside_it() {
    // Uniform in cell 0, a share F of the first step lands in cell 2; from I none does. On
    // seeds whose abstraction does not predict cell 2 from cell 0, samples from the whole
    // cell would miss about 5,000 F = 100 times; the first step's samples never do.
    let p = problem();
    let mut checked = 0;
    for seed in 0..40 {
        let (sampled, solution, audit) = certified(&p, seed, 0.95, 5_000);
        let c = audit.pac.unwrap();
        assert_eq!((c.first_step_pairs, c.first_step_samples), (1, 5_000));
        assert_eq!(
            c.first_step_misses as f64,
            5_000.0 * first_step_miss(&sampled, &solution),
            "seed {seed}"
        );
        checked += usize::from(true_miss(&sampled, &solution, CellId(0)) > 0.0);
    }
    assert!(
        checked >= 5,
        "seeds where the cell's own samples would miss: {checked}"
    );
}

#[test]
fn a_one_point_initial_set_reports_its_trajectory_exactly() {
    // From 0.99 the first step lands in cell 2, which an abstraction built from 30 samples
    // per cell predicts on about half of the seeds; from 0.5 every step lands in the next
    // cell, which is always predicted.
    let p = problem();
    let (mut leaving, mut staying) = (0, 0);
    for seed in 0..20 {
        let b = built(&p, 30, seed);
        for x0 in [0.99, 0.5] {
            let point = Hyperbox::new([x0], [x0]).unwrap();
            let audit = b.audit_from(&p, &point, &options(seed, 0.95, 1_000));
            let outcome = audit.from_point.expect("a one-point I is followed");
            match departure(&b.sampled, &p.spec, &b.solution, x0) {
                Some((step, reached)) => {
                    let d = outcome.departure.as_ref().expect("it leaves");
                    assert_eq!(
                        (d.step, d.reached),
                        (step, Some(reached)),
                        "seed {seed}, {x0}"
                    );
                    assert!(outcome.leaves() && outcome.text().starts_with("leaves at step"));
                    leaving += 1;
                }
                None => {
                    assert_eq!(outcome.departure, None, "seed {seed}, {x0}");
                    assert!(outcome.text().starts_with("stays"));
                    staying += 1;
                }
            }
            // The per-cell bound stays beside it, for states uniform in I's cell.
            let c = audit.pac.expect("feasible");
            assert_eq!(c.first_step_pairs, 0);
        }
    }
    assert!(
        leaving >= 3 && staying >= 3,
        "{leaving} leaving, {staying} staying"
    );
}
