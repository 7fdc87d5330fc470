//! The data-driven abstraction of the paper (section V-D): sample points in each cell,
//! simulate them, and add the cells they reach. An under-approximation with no guarantee:
//! whatever the samples miss is missing from the abstraction.

use super::{
    Abstraction, AbstractionBuilder, AbstractionError, ActionSet, Progress, check_actions,
};
use crate::geometry::Hyperbox;
use crate::grid::{CellId, Grid};
use crate::integrate::Schedule;
use crate::safe_set::SafeSet;
use crate::system::{ControlSystem, Disturbed, State, Uncertainty};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

const CELLS_PER_CHUNK: usize = 256;

/// What to do with a sample that leaves the state box.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OutOfDomain {
    /// The action becomes unavailable in that cell (the default).
    Conservative,
    /// The sample is dropped; only samples that land in a cell add transitions (the paper's
    /// literal reading).
    Ignore,
}

impl OutOfDomain {
    pub fn name(self) -> &'static str {
        match self {
            OutOfDomain::Conservative => "conservative",
            OutOfDomain::Ignore => "ignore",
        }
    }
}

/// The sampled builder.
#[derive(Clone, Copy, Debug)]
pub struct Sampled {
    /// Uniform samples per cell and input.
    pub samples: u32,
    pub seed: u64,
    /// Also simulate the centre and the `2^N` corners of every cell.
    pub corners: bool,
    pub policy: OutOfDomain,
    /// Longest RK4 substep [s].
    pub max_substep: f64,
}

/// SplitMix64's finaliser: a bijective mix of 64 bits.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The seed of the sample stream of one (cell, input): a function of `(seed, cell, input)`
/// only, so the samples (and the abstraction) do not depend on the number of threads or the
/// order of work.
pub fn stream_seed(seed: u64, cell: CellId, input: usize) -> u64 {
    mix(mix(mix(seed) ^ u64::from(cell.0)) ^ input as u64)
}

/// A uniform point of a box.
pub fn uniform_in<const N: usize>(rng: &mut Xoshiro256PlusPlus, b: &Hyperbox<N>) -> State<N> {
    std::array::from_fn(|i| {
        let t: f64 = rng.random();
        b.lower[i] + t * (b.upper[i] - b.lower[i])
    })
}

/// What the samples of one (cell, input) reached.
#[derive(Clone, Debug, Default, PartialEq)]
struct InputSamples {
    /// Per timestep, the cell reached by each sample that stayed in the state box.
    hits: Vec<Vec<CellId>>,
    /// Per timestep, the number of samples that left the state box (at the timestep, or
    /// under `avoid` at any substep up to it).
    left: Vec<u32>,
    /// Per timestep, under `avoid`: the samples that met an obstacle at a substep up to it
    /// and stayed in the state box until then.
    crossed: Vec<u32>,
}

/// The (cell, input) whose samples [`Sampled::sample_input`] simulates.
struct PairToSample<'a, T, P> {
    terms: &'a T,
    pass: Option<&'a P>,
    cell: CellId,
    input: usize,
}

/// The buffers one pair's sampling writes, and what it found, kept by a build from pair to
/// pair.
#[derive(Default)]
struct SampleScratch<const N: usize> {
    points: Vec<State<N>>,
    snapshots: Vec<State<N>>,
    states: Vec<State<N>>,
    samples: InputSamples,
}

/// Where a sampled path first failed the `avoid` specification: the substep index (0 the
/// start) and whether it was in an obstacle (else out of the state box).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PathFailure {
    pub substep: usize,
    pub obstacle: bool,
}

/// The first state of a dense pass (`flow_dense`) outside `safe`, if any.
pub fn first_unsafe<const N: usize>(safe: &SafeSet<N>, states: &[State<N>]) -> Option<PathFailure> {
    states.iter().enumerate().find_map(|(k, x)| {
        let outside = !safe.in_domain(x);
        (outside || safe.in_obstacle(x)).then_some(PathFailure {
            substep: k,
            obstacle: !outside,
        })
    })
}

/// Side products of a sampled build, for the audit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SampleStats {
    /// Points simulated per (cell, input): `samples`, plus the centre and corners if asked.
    pub points_per_pair: u32,
    /// Per timestep: sum over available pairs of the number of cells hit exactly once.
    pub singletons: Vec<u64>,
    /// Per timestep: available pairs.
    pub available: Vec<u64>,
    /// Per timestep: samples that left the state box.
    pub left: Vec<u64>,
    /// Per timestep, under `avoid`: samples that met an obstacle between sampling instants.
    pub crossed: Vec<u64>,
}

impl SampleStats {
    /// Good-Turing estimate of the missing mass (cells hit once / samples), averaged over the
    /// available pairs.
    pub fn good_turing(&self) -> f64 {
        let available: u64 = self.available.iter().sum();
        if available == 0 {
            return 0.0;
        }
        self.singletons.iter().sum::<u64>() as f64
            / (available as f64 * f64::from(self.points_per_pair))
    }
}

/// What a sample draws besides its start: one disturbance value held over the whole step
/// (uniform in `[-w, w]`), and the error of the reading at its end (uniform in `[-z, z]`).
/// Constant disturbances are all a sample explores: a signal that switches within the step
/// can reach farther, which only the growth bound covers. Nothing is drawn for an exact
/// system, whose samples are then those of a build without uncertainty.
#[derive(Clone, Copy, Debug)]
pub struct SampleNoise<const N: usize> {
    pub disturbance: Option<State<N>>,
    pub error: Option<State<N>>,
}

impl<const N: usize> SampleNoise<N> {
    /// No disturbance, no reading error: an exact system's sample.
    pub fn none() -> Self {
        Self {
            disturbance: None,
            error: None,
        }
    }

    pub fn draw(rng: &mut Xoshiro256PlusPlus, uncertainty: &Uncertainty<N>) -> Self {
        let mut symmetric = |bound: &State<N>| -> State<N> {
            std::array::from_fn(|i| {
                let t: f64 = rng.random();
                bound[i] * (2.0 * t - 1.0)
            })
        };
        Self {
            disturbance: uncertainty
                .has_disturbance()
                .then(|| symmetric(&uncertainty.disturbance)),
            error: uncertainty
                .has_measurement_error()
                .then(|| symmetric(&uncertainty.measurement_error)),
        }
    }

    /// The system under this sample's disturbance, if it has one.
    pub fn disturbed<'a, S>(&self, system: &'a S) -> Option<Disturbed<'a, S, N>> {
        self.disturbance.map(|value| Disturbed { system, value })
    }

    /// What the controller reads where the sample ends.
    pub fn read(&self, end: &State<N>) -> State<N> {
        match self.error {
            Some(e) => std::array::from_fn(|i| end[i] + e[i]),
            None => *end,
        }
    }
}

/// The stream a (cell, input)'s samples draw their noise from, apart from their starts'.
pub fn noise_stream(seed: u64, cell: CellId, input: usize) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(stream_seed(seed ^ 0xbb67_ae85_84ca_a73b, cell, input))
}

impl Sampled {
    pub fn points_per_pair<const N: usize>(&self) -> u32 {
        self.samples + if self.corners { 1 + (1 << N) } else { 0 }
    }

    /// The start points of one (cell, input): centre and corners first if asked, then the
    /// uniform samples of its stream.
    pub fn start_points<const N: usize>(
        &self,
        grid: &Grid<N>,
        uncertainty: &Uncertainty<N>,
        cell: CellId,
        input: usize,
    ) -> Vec<State<N>> {
        let mut points = Vec::with_capacity(self.points_per_pair::<N>() as usize);
        self.start_points_into(grid, uncertainty, cell, input, &mut points);
        points
    }

    /// [`Sampled::start_points`] written to `points` (cleared first), whose capacity a build
    /// reuses from pair to pair.
    fn start_points_into<const N: usize>(
        &self,
        grid: &Grid<N>,
        uncertainty: &Uncertainty<N>,
        cell: CellId,
        input: usize,
        points: &mut Vec<State<N>>,
    ) {
        points.clear();
        // Every true state the controller may be in when it reads this cell.
        let b = uncertainty.inflate(&grid.cell_box(cell));
        if self.corners {
            points.push(b.centre());
            for k in 0..(1usize << N) {
                points.push(std::array::from_fn(|i| {
                    if k >> i & 1 == 1 {
                        b.upper[i]
                    } else {
                        b.lower[i]
                    }
                }));
            }
        }
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(stream_seed(self.seed, cell, input));
        points.extend((0..self.samples).map(|_| uniform_in(&mut rng, &b)));
    }

    /// Simulates the points of one (cell, input) to every timestep, by the input's exact
    /// flow `pass` where the system has one (from [`Schedule::exact_pass`], dense under
    /// `avoid`), RK4 otherwise; with a safe set (`avoid`), every sample is also checked at
    /// every substep up to each timestep.
    ///
    /// Written to `scratch.samples`, with the buffers of `scratch`: a build reuses them from
    /// pair to pair instead of allocating a dozen vectors per pair.
    fn sample_input<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        grid: &Grid<N>,
        schedule: &Schedule,
        pair: &PairToSample<'_, S::InputTerms, S::ExactPass>,
        safe: Option<&SafeSet<N>>,
        scratch: &mut SampleScratch<N>,
    ) where
        S: ControlSystem<N, M>,
    {
        let timesteps = schedule.len();
        let (terms, pass) = (pair.terms, pair.pass);
        let SampleScratch {
            points,
            snapshots,
            states,
            samples: out,
        } = scratch;
        out.hits.resize_with(timesteps, Vec::new);
        for hits in &mut out.hits {
            hits.clear();
        }
        out.left.clear();
        out.left.resize(timesteps, 0);
        out.crossed.clear();
        out.crossed.resize(timesteps, 0);
        snapshots.resize(timesteps, [0.0; N]);
        let substeps_to = schedule.substeps_to_timestep();
        let uncertainty = system.uncertainty();
        let mut noise_rng = noise_stream(self.seed, pair.cell, pair.input);
        self.start_points_into(grid, &uncertainty, pair.cell, pair.input, points);
        for &x0 in points.iter() {
            let noise = SampleNoise::draw(&mut noise_rng, &uncertainty);
            let failure = match (safe, noise.disturbed(system)) {
                (None, None) => {
                    schedule.flow_true(system, terms, pass, &x0, snapshots);
                    None
                }
                (None, Some(d)) => {
                    schedule.flow(&d, terms, &x0, snapshots);
                    None
                }
                (Some(safe), None) => {
                    schedule.flow_dense_true(system, terms, pass, &x0, states, snapshots);
                    first_unsafe(safe, states)
                }
                (Some(safe), Some(d)) => {
                    schedule.flow_dense(&d, terms, &x0, states, snapshots);
                    first_unsafe(safe, states)
                }
            };
            for (t, end) in snapshots.iter().enumerate() {
                match failure {
                    Some(f) if f.substep <= substeps_to[t] => {
                        if f.obstacle {
                            out.crossed[t] += 1;
                        } else {
                            out.left[t] += 1;
                        }
                        continue;
                    }
                    _ => {}
                }
                match grid.cell_of(&noise.read(end)) {
                    Some(c) => out.hits[t].push(c),
                    None => out.left[t] += 1,
                }
            }
        }
    }

    /// Builds the abstraction and the statistics the audit needs (`ignore`: samples are
    /// checked at the timesteps only).
    pub fn build_with_stats<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        grid: &Grid<N>,
        actions: &ActionSet<M>,
        progress: Progress<'_>,
    ) -> Result<(Abstraction, SampleStats), AbstractionError>
    where
        S: ControlSystem<N, M>,
    {
        self.build_within(system, grid, actions, None, progress)
    }

    /// [`Sampled::build_with_stats`] with, when `safe` is given (`avoid`), every sample
    /// checked at every substep: a sample that meets an obstacle before or at `tau` makes
    /// `(u, tau)` unavailable in the cell; one that leaves the state box counts as leaving it
    /// (the out-of-domain policy decides). Empirical, not sound: a path between two substeps,
    /// or a start no sample drew, can still cross.
    pub fn build_within<S, const N: usize, const M: usize>(
        &self,
        system: &S,
        grid: &Grid<N>,
        actions: &ActionSet<M>,
        safe: Option<&SafeSet<N>>,
        progress: Progress<'_>,
    ) -> Result<(Abstraction, SampleStats), AbstractionError>
    where
        S: ControlSystem<N, M>,
    {
        check_actions(actions)?;
        if self.samples == 0 && !self.corners {
            return Err(AbstractionError::NoSamples);
        }
        let schedule = Schedule::new(actions.timesteps(), self.max_substep)?;
        let taus = actions.timesteps().len();
        let terms: Vec<S::InputTerms> = actions
            .inputs()
            .iter()
            .map(|u| system.input_terms(u))
            .collect();
        // The exact flow of each input, where there is one, prepared once for every cell.
        let passes: Vec<Option<S::ExactPass>> = terms
            .iter()
            .map(|t| schedule.exact_pass(system, t, safe.is_some()))
            .collect();
        let cells: Vec<CellId> = grid.cells().collect();
        // Per worker, a mark per grid cell (0, once, more than once), all 0 between pairs:
        // a pair's distinct hits and its singletons without sorting every hit.
        let chunks: Vec<(Vec<u32>, Vec<CellId>, SampleStats)> = cells
            .par_chunks(CELLS_PER_CHUNK)
            .map_init(
                || vec![0u8; grid.num_cells()],
                |seen, chunk| {
                    let mut counts = Vec::with_capacity(chunk.len() * actions.len());
                    let mut succ = Vec::new();
                    let mut scratch = SampleScratch::default();
                    let mut stats = SampleStats {
                        points_per_pair: 0,
                        singletons: vec![0; taus],
                        available: vec![0; taus],
                        left: vec![0; taus],
                        crossed: vec![0; taus],
                    };
                    for &cell in chunk {
                        for (input, (terms, pass)) in terms.iter().zip(&passes).enumerate() {
                            let pair = PairToSample {
                                terms,
                                pass: pass.as_ref(),
                                cell,
                                input,
                            };
                            self.sample_input(system, grid, &schedule, &pair, safe, &mut scratch);
                            let samples = &mut scratch.samples;
                            for (t, hits) in samples.hits.iter_mut().enumerate() {
                                stats.left[t] += u64::from(samples.left[t]);
                                stats.crossed[t] += u64::from(samples.crossed[t]);
                                if hits.is_empty()
                                    || samples.crossed[t] > 0
                                    || (samples.left[t] > 0
                                        && self.policy == OutOfDomain::Conservative)
                                {
                                    counts.push(0);
                                    continue;
                                }
                                stats.singletons[t] += distinct_hits(hits, seen);
                                stats.available[t] += 1;
                                counts.push(hits.len() as u32);
                                succ.extend_from_slice(hits);
                            }
                        }
                    }
                    progress(chunk.len() as u64);
                    (counts, succ, stats)
                },
            )
            .collect();
        let mut stats = SampleStats {
            points_per_pair: self.points_per_pair::<N>(),
            singletons: vec![0; taus],
            available: vec![0; taus],
            left: vec![0; taus],
            crossed: vec![0; taus],
        };
        let mut parts = Vec::with_capacity(chunks.len());
        for (c, s, st) in chunks {
            parts.push((c, s));
            for t in 0..taus {
                stats.singletons[t] += st.singletons[t];
                stats.available[t] += st.available[t];
                stats.left[t] += st.left[t];
                stats.crossed[t] += st.crossed[t];
            }
        }
        let abstraction = Abstraction::from_chunks(grid.num_cells(), actions, parts);
        Ok((abstraction, stats))
    }
}

/// Leaves in `hits` its distinct cells, sorted, and returns how many occurred exactly once
/// (the Good-Turing count). `seen` has a mark per grid cell, all 0, and is left so: the first
/// hit of each cell is kept in draw order and only those few are sorted, the same list as
/// sorting every hit and removing repeats.
fn distinct_hits(hits: &mut Vec<CellId>, seen: &mut [u8]) -> u64 {
    hits.retain(|c| {
        let mark = &mut seen[c.index()];
        *mark = (*mark + 1).min(2);
        *mark == 1
    });
    let once = hits.iter().filter(|c| seen[c.index()] == 1).count();
    for c in hits.iter() {
        seen[c.index()] = 0;
    }
    hits.sort_unstable();
    once as u64
}

/// Number of values that occur exactly once in a sorted slice: what [`distinct_hits`] is
/// checked against.
#[cfg(test)]
fn singletons(sorted: &[CellId]) -> u64 {
    let mut count = 0;
    let mut i = 0;
    while i < sorted.len() {
        let mut j = i + 1;
        while j < sorted.len() && sorted[j] == sorted[i] {
            j += 1;
        }
        count += u64::from(j - i == 1);
        i = j;
    }
    count
}

impl<S, const N: usize, const M: usize> AbstractionBuilder<S, N, M> for Sampled
where
    S: ControlSystem<N, M>,
{
    fn build(
        &self,
        system: &S,
        grid: &Grid<N>,
        actions: &ActionSet<M>,
        progress: Progress<'_>,
    ) -> Result<Abstraction, AbstractionError> {
        self.build_with_stats(system, grid, actions, progress)
            .map(|(a, _)| a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn singletons_count_values_seen_once() {
        let s = [1, 1, 2, 3, 3, 3, 4].map(CellId);
        assert_eq!(singletons(&s), 2);
        assert_eq!(singletons(&[]), 0);
    }

    /// The marks give what sorting every hit gave: the same sorted distinct cells and
    /// singletons, on random draws with many repeats, and leave every mark 0.
    #[test]
    fn distinct_hits_equal_sorting_every_hit() {
        use rand::rngs::Xoshiro256PlusPlus;
        use rand::{RngExt, SeedableRng};
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        let mut seen = vec![0u8; 64];
        let mut singles = 0;
        for _ in 0..2_000 {
            let n = rng.random_range(0..40);
            let hits: Vec<CellId> = (0..n).map(|_| CellId(rng.random_range(0..64))).collect();
            let mut sorted = hits.clone();
            sorted.sort_unstable();
            let want = singletons(&sorted);
            sorted.dedup();
            let mut got = hits;
            assert_eq!(distinct_hits(&mut got, &mut seen), want);
            assert_eq!(got, sorted);
            assert!(seen.iter().all(|&m| m == 0));
            singles += want;
        }
        assert!(singles > 1_000, "{singles}");
    }

    #[test]
    fn streams_differ_by_cell_input_and_seed() {
        let a = stream_seed(1, CellId(5), 2);
        assert_ne!(a, stream_seed(1, CellId(5), 3));
        assert_ne!(a, stream_seed(1, CellId(6), 2));
        assert_ne!(a, stream_seed(2, CellId(5), 2));
        assert_eq!(a, stream_seed(1, CellId(5), 2));
    }
}
