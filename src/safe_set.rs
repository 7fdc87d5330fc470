//! Where trajectories may be at every time under the `avoid` specification: the state box
//! minus the obstacles, with a query "does this box stay in it" fast enough to ask for
//! every integration substep of every (cell, action) pair.
//!
//! The query tests the obstacle boxes themselves, not the grid cells they touch: a wall
//! that cuts a cell in half blocks only what it covers. A summed-area table over a fine bin
//! grid answers most queries in `2^k` lookups (`k` the dimensions some obstacle constrains);
//! only a box whose bins hold an obstacle is tested against the obstacle boxes exactly.

use crate::geometry::Hyperbox;
use crate::periodic::Periods;
use crate::set_conditions::{Condition, may_hold_over};

/// Bins per constrained dimension of the summed-area table, at most.
const MAX_BINS_PER_DIM: usize = 512;
/// Total bins of the table, at most (4 bytes each).
const MAX_BINS: usize = 1 << 20;
/// Outward slack of bin indices, in bin widths, so that rounding in `(x - lower) / width`
/// never puts a point of an obstacle in a bin that is not marked.
const BIN_SLACK: f64 = 1e-9;

/// The state box minus a list of closed obstacle boxes.
#[derive(Clone, Debug)]
pub struct SafeSet<const N: usize> {
    domain: Hyperbox<N>,
    obstacles: Vec<Hyperbox<N>>,
    table: Option<BinTable<N>>,
    points: Option<PointBins<N>>,
    /// Per obstacle, the inequalities that cut it down from its box (`None`: the box).
    conditions: Vec<Condition>,
    /// The dimensions that wrap: a point or box is tested as its copy in the period.
    periods: Periods<N>,
}

/// Bins per dimension of the point index, at most; obstacles it indexes, at most (one bit
/// each).
const POINT_BINS_PER_DIM: usize = 64;
const POINT_MAX_OBSTACLES: usize = 64;

/// For a point query: over the first two state dimensions, a grid of bins, each with the
/// set of obstacles that meet it (widened by [`BIN_SLACK`] bin widths), so a point is tested
/// against the obstacles of its bin only. The closed loop asks at every fine step.
#[derive(Clone, Debug)]
struct PointBins<const N: usize> {
    dims: usize,
    bins: [usize; 2],
    /// `1 / bin width`: a point's bin by a product; an ulp off at a bin edge lands in the
    /// neighbour, which holds every obstacle that meets the edge (the masks are widened).
    inverse_width: [f64; 2],
    masks: Vec<u64>,
}

impl<const N: usize> PointBins<N> {
    fn new(domain: &Hyperbox<N>, obstacles: &[Hyperbox<N>]) -> Option<Self> {
        if obstacles.is_empty() || obstacles.len() > POINT_MAX_OBSTACLES {
            return None;
        }
        let dims = N.min(2);
        let mut bins = [1usize; 2];
        let mut width = [1.0f64; 2];
        for j in 0..dims {
            bins[j] = POINT_BINS_PER_DIM;
            width[j] = domain.width(j) / POINT_BINS_PER_DIM as f64;
            if !(width[j] > 0.0 && width[j].is_finite()) {
                return None;
            }
        }
        let mut masks = vec![0u64; bins[0] * bins[1]];
        'obstacles: for (bit, o) in obstacles.iter().enumerate() {
            let mut range = [(0usize, 0usize); 2];
            for (j, r) in range.iter_mut().enumerate().take(dims) {
                let from = (o.lower[j] - domain.lower[j]) / width[j] - BIN_SLACK;
                let to = (o.upper[j] - domain.lower[j]) / width[j] + BIN_SLACK;
                let last = bins[j] as f64 - 1.0;
                if to < 0.0 || from > last + 1.0 {
                    continue 'obstacles; // beside the domain: no point of it is in a bin
                }
                *r = (clamped_bin(from, last), clamped_bin(to, last));
            }
            for a in range[0].0..=range[0].1 {
                for b in range[1].0..=range[1].1 {
                    masks[a * bins[1] + b] |= 1 << bit;
                }
            }
        }
        Some(Self {
            dims,
            bins,
            inverse_width: width.map(|w| 1.0 / w),
            masks,
        })
    }

    /// The obstacles that may hold `x`, a point of the domain.
    fn mask(&self, domain: &Hyperbox<N>, x: &[f64; N]) -> u64 {
        let mut index = [0usize; 2];
        for j in 0..self.dims {
            // In the domain the quotient is not negative: truncation is its floor.
            let k = (x[j] - domain.lower[j]) * self.inverse_width[j];
            index[j] = (k as usize).min(self.bins[j] - 1);
        }
        self.masks[index[0] * self.bins[1] + index[1]]
    }
}

/// A summed-area table of the bins that meet an obstacle, over the dimensions some obstacle
/// constrains (an obstacle spanning the whole state range along a dimension meets every box
/// of the state box there, so that dimension needs no bins).
#[derive(Clone, Debug)]
struct BinTable<const N: usize> {
    /// The constrained dimensions: the first `k` entries of `dims`.
    k: usize,
    dims: [usize; N],
    /// Bins along each constrained dimension (index `j < k`).
    bins: [usize; N],
    /// `1 / bin width`: a box's bins by products. A product may be an ulp or two off the
    /// quotient, far inside [`BIN_SLACK`]; the obstacles are marked by the same products,
    /// and the table only screens (a box whose bins hold a mark is tested exactly).
    inverse_width: [f64; N],
    /// `sums[i]`: marked bins with every index below or equal to bin `i`'s, over the
    /// `(bins + 1)`-sized table with a zero border first.
    sums: Vec<u32>,
    strides: [usize; N],
}

/// Bin indices along the constrained dimensions (the first `k` entries).
type BinIndex<const N: usize> = [usize; N];

impl<const N: usize> SafeSet<N> {
    pub fn new(domain: Hyperbox<N>, obstacles: Vec<Hyperbox<N>>) -> Self {
        let table = BinTable::new(&domain, &obstacles);
        let points = PointBins::new(&domain, &obstacles);
        Self {
            conditions: vec![None; obstacles.len()],
            domain,
            obstacles,
            table,
            points,
            periods: Periods::none(),
        }
    }

    /// The same set on a state box that wraps along some dimensions (the grid's): every
    /// query is answered for the query's copy wrapped into the period.
    pub fn with_periods(mut self, periods: Periods<N>) -> Self {
        self.periods = periods;
        self
    }

    pub fn periods(&self) -> &Periods<N> {
        &self.periods
    }

    /// The same set with obstacle `k` cut down to the points of its box that satisfy
    /// `conditions[k]`.
    pub fn with_conditions(mut self, conditions: Vec<Condition>) -> Self {
        assert_eq!(conditions.len(), self.obstacles.len(), "one per obstacle");
        self.conditions = conditions;
        self
    }

    /// Whether obstacle `k` holds the point `x`.
    fn obstacle_holds(&self, k: usize, x: &[f64; N]) -> bool {
        self.obstacles[k].contains_point(x)
            && self.conditions[k].as_ref().is_none_or(|c| c.hold_at(x))
    }

    /// Whether obstacle `k` may meet the box `b`: its box does and interval evaluation does
    /// not prove its inequalities false over the part of `b` inside it.
    fn obstacle_may_meet(&self, k: usize, b: &Hyperbox<N>) -> bool {
        let o = &self.obstacles[k];
        o.meets(b)
            && match (&self.conditions[k], o.intersection(b)) {
                (Some(c), Some(part)) => may_hold_over(c, &part),
                _ => true,
            }
    }

    /// Whether every obstacle is its whole box (none is cut down by inequalities).
    pub fn obstacles_are_boxes(&self) -> bool {
        self.conditions.iter().all(Option::is_none)
    }

    pub fn domain(&self) -> &Hyperbox<N> {
        &self.domain
    }

    pub fn obstacles(&self) -> &[Hyperbox<N>] {
        &self.obstacles
    }

    /// Whether `x` is in the state box and in no obstacle.
    pub fn contains_point(&self, x: &[f64; N]) -> bool {
        let x = self.periods.wrap(x);
        self.domain.contains_point(&x) && !self.in_obstacle_wrapped(&x)
    }

    /// Whether `x` is in the state box (up to whole periods along the periodic dimensions).
    pub fn in_domain(&self, x: &[f64; N]) -> bool {
        self.periods.contains_point(&self.domain, x)
    }

    /// Whether `x` is in a closed obstacle. In the domain only the obstacles of the point's
    /// bin are tested; the answer is the same as testing every obstacle.
    pub fn in_obstacle(&self, x: &[f64; N]) -> bool {
        if self.periods.any() {
            return self.in_obstacle_wrapped(&self.periods.wrap(x));
        }
        self.in_obstacle_wrapped(x)
    }

    /// [`SafeSet::in_obstacle`] for a point already in the period.
    fn in_obstacle_wrapped(&self, x: &[f64; N]) -> bool {
        match &self.points {
            Some(p) if self.domain.contains_point(x) => {
                let mut mask = p.mask(&self.domain, x);
                while mask != 0 {
                    let bit = mask.trailing_zeros() as usize;
                    if self.obstacle_holds(bit, x) {
                        return true;
                    }
                    mask &= mask - 1;
                }
                false
            }
            _ => (0..self.obstacles.len()).any(|k| self.obstacle_holds(k, x)),
        }
    }

    /// Whether the closed box `b` lies in the state box and meets no closed obstacle.
    pub fn contains_box(&self, b: &Hyperbox<N>) -> bool {
        self.periods.all_pieces(b, |piece| {
            self.domain.contains_box(piece) && !self.piece_meets_obstacle(piece)
        })
    }

    /// Whether the closed box `b` (inside the state box) meets a closed obstacle.
    pub fn meets_obstacle(&self, b: &Hyperbox<N>) -> bool {
        self.periods
            .any_piece(b, |piece| self.piece_meets_obstacle(piece))
    }

    /// [`SafeSet::meets_obstacle`] for a box inside the period.
    fn piece_meets_obstacle(&self, b: &Hyperbox<N>) -> bool {
        if self.obstacles.is_empty() {
            return false;
        }
        if let Some(t) = &self.table
            && t.marked_in(&self.domain, b) == 0
        {
            return false;
        }
        (0..self.obstacles.len()).any(|k| self.obstacle_may_meet(k, b))
    }
}

/// The bin holding a position `k` bin widths from the domain's lower face, clamped to the
/// bins `0 ..= last`: both indexes round a widened box outward this way.
fn clamped_bin(k: f64, last: f64) -> usize {
    crate::grid::floor(k).clamp(0.0, last) as usize
}

impl<const N: usize> BinTable<N> {
    fn new(domain: &Hyperbox<N>, obstacles: &[Hyperbox<N>]) -> Option<Self> {
        let mut dims = [0usize; N];
        let mut k = 0;
        for d in 0..N {
            if obstacles
                .iter()
                .any(|o| o.lower[d] > domain.lower[d] || o.upper[d] < domain.upper[d])
            {
                dims[k] = d;
                k += 1;
            }
        }
        if k == 0 || obstacles.is_empty() {
            return None;
        }
        let per_dim = ((MAX_BINS as f64).powf(1.0 / k as f64) as usize).clamp(1, MAX_BINS_PER_DIM);
        let bins = [per_dim; N];
        let width: [f64; N] =
            std::array::from_fn(|j| domain.width(dims[j.min(k - 1)]) / per_dim as f64);
        let mut strides = [1usize; N];
        for j in 1..k {
            strides[j] = strides[j - 1] * (bins[j - 1] + 1);
        }
        let size = strides[k - 1] * (bins[k - 1] + 1);
        let mut table = Self {
            k,
            dims,
            bins,
            inverse_width: width.map(|w| 1.0 / w),
            sums: vec![0; size],
            strides,
        };
        // Mark every bin an obstacle meets (counts, then prefix sums along each dimension).
        for o in obstacles {
            let Some((lo, hi)) = table.bin_range(domain, o) else {
                continue;
            };
            table.for_each_bin(&lo, &hi, |t, i| t.sums[i] = 1);
        }
        for j in 0..table.k {
            let stride = table.strides[j];
            for i in 0..size {
                let along = (i / stride) % (table.bins[j] + 1);
                if along > 0 {
                    table.sums[i] += table.sums[i - stride];
                }
            }
        }
        Some(table)
    }

    /// The (1-based, inclusive) bins a closed box meets along the constrained dimensions,
    /// rounded outward; `None` when it is outside the state box along one of them.
    fn bin_range(
        &self,
        domain: &Hyperbox<N>,
        b: &Hyperbox<N>,
    ) -> Option<(BinIndex<N>, BinIndex<N>)> {
        let mut lo = [0usize; N];
        let mut hi = [0usize; N];
        for j in 0..self.k {
            let d = self.dims[j];
            if b.upper[d] < domain.lower[d] || b.lower[d] > domain.upper[d] {
                return None;
            }
            let from = (b.lower[d] - domain.lower[d]) * self.inverse_width[j] - BIN_SLACK;
            let to = (b.upper[d] - domain.lower[d]) * self.inverse_width[j] + BIN_SLACK;
            let last = self.bins[j] as f64 - 1.0;
            lo[j] = clamped_bin(from, last) + 1;
            hi[j] = clamped_bin(to, last) + 1;
        }
        Some((lo, hi))
    }

    fn for_each_bin(
        &mut self,
        lo: &BinIndex<N>,
        hi: &BinIndex<N>,
        mut f: impl FnMut(&mut Self, usize),
    ) {
        let mut index = *lo;
        loop {
            let flat = (0..self.k)
                .map(|j| index[j] * self.strides[j])
                .sum::<usize>();
            f(self, flat);
            let mut j = 0;
            loop {
                if j == self.k {
                    return;
                }
                if index[j] < hi[j] {
                    index[j] += 1;
                    break;
                }
                index[j] = lo[j];
                j += 1;
            }
        }
    }

    /// Marked bins among those the box meets, by inclusion-exclusion over the table's
    /// `2^k` corners.
    fn marked_in(&self, domain: &Hyperbox<N>, b: &Hyperbox<N>) -> u32 {
        let Some((lo, hi)) = self.bin_range(domain, b) else {
            return 0;
        };
        let k = self.k;
        let mut total: i64 = 0;
        for corner in 0..(1usize << k) {
            let mut flat = 0;
            let mut negative = false;
            for j in 0..k {
                let index = if corner >> j & 1 == 1 {
                    hi[j]
                } else {
                    negative = !negative;
                    lo[j] - 1
                };
                flat += index * self.strides[j];
            }
            let v = i64::from(self.sums[flat]);
            total += if negative { -v } else { v };
        }
        total as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::Xoshiro256PlusPlus;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn the_table_agrees_with_testing_every_obstacle() {
        let domain = Hyperbox::new([-0.1, -0.1, -3.5], [10.1, 10.1, 3.5]).unwrap();
        let obstacles = vec![
            Hyperbox::new([1.0, 0.0, -3.5], [1.2, 9.0, 3.5]).unwrap(),
            Hyperbox::new([8.4, 8.2, -3.5], [9.3, 8.6, 3.5]).unwrap(),
            Hyperbox::new([5.0, 5.0, -3.5], [5.0, 5.0, 3.5]).unwrap(),
        ];
        let safe = SafeSet::new(domain, obstacles.clone());
        let table = safe.table.as_ref().unwrap();
        assert_eq!((table.k, &table.dims[..2]), (2, &[0, 1][..]));
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let mut hits = 0;
        for _ in 0..200_000 {
            let c = [
                rng.random_range(-0.1..10.1),
                rng.random_range(-0.1..10.1),
                0.0,
            ];
            let r = [rng.random_range(0.0..0.3), rng.random_range(0.0..0.3), 0.1];
            let b = Hyperbox::around(&c, &r);
            let exact = obstacles.iter().any(|o| o.meets(&b));
            hits += u32::from(exact);
            assert_eq!(safe.meets_obstacle(&b), exact, "{b}");
        }
        assert!(hits > 1000, "the test must meet obstacles often: {hits}");
        // Touching a face counts, exactly at the wall's edge.
        let touching = Hyperbox::new([0.5, 1.0, 0.0], [1.0, 2.0, 0.0]).unwrap();
        assert!(safe.meets_obstacle(&touching));
        let apart = Hyperbox::new([0.5, 1.0, 0.0], [0.999_999_999, 2.0, 0.0]).unwrap();
        assert!(!safe.meets_obstacle(&apart));
        // A point obstacle is found too.
        let around_point = Hyperbox::new([4.99, 4.99, 0.0], [5.01, 5.01, 0.0]).unwrap();
        assert!(safe.meets_obstacle(&around_point));
    }

    #[test]
    fn the_point_index_agrees_with_testing_every_obstacle() {
        let domain = Hyperbox::new([-0.1, -0.1, -3.5], [10.1, 10.1, 3.5]).unwrap();
        let obstacles = vec![
            Hyperbox::new([1.0, 0.0, -3.5], [1.2, 9.0, 3.5]).unwrap(),
            Hyperbox::new([8.4, 8.2, -3.5], [9.3, 8.6, 3.5]).unwrap(),
            Hyperbox::new([5.0, 5.0, -3.5], [5.0, 5.0, 3.5]).unwrap(),
            Hyperbox::new([9.3, 2.2, -1.0], [10.1, 2.6, 1.0]).unwrap(),
        ];
        let safe = SafeSet::new(domain, obstacles.clone());
        assert!(safe.points.is_some());
        let exact = |x: &[f64; 3]| obstacles.iter().any(|o| o.contains_point(x));
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let mut hits = 0;
        for _ in 0..300_000 {
            // Some points outside the state box too (the closed loop asks there under
            // `ignore`).
            let x = [
                rng.random_range(-0.5..10.5),
                rng.random_range(-0.5..10.5),
                rng.random_range(-3.6..3.6),
            ];
            hits += u32::from(exact(&x));
            assert_eq!(safe.in_obstacle(&x), exact(&x), "{x:?}");
        }
        assert!(hits > 1000, "{hits}");
        // Faces, corners and the point obstacle, exactly.
        for o in &obstacles {
            for x in [o.lower, o.upper, [o.lower[0], o.upper[1], 0.0]] {
                assert!(safe.in_obstacle(&x), "{x:?}");
                let beside = [x[0] - 1e-12, x[1], x[2]];
                assert_eq!(safe.in_obstacle(&beside), exact(&beside));
            }
        }
    }

    #[test]
    fn boxes_leaving_the_state_box_are_not_safe() {
        let domain = Hyperbox::new([0.0, 0.0], [1.0, 1.0]).unwrap();
        let safe = SafeSet::new(domain, Vec::new());
        assert!(safe.contains_box(&Hyperbox::new([0.0, 0.2], [1.0, 0.3]).unwrap()));
        assert!(!safe.contains_box(&Hyperbox::new([0.5, 0.2], [1.01, 0.3]).unwrap()));
        assert!(safe.contains_point(&[0.5, 0.5]) && !safe.contains_point(&[0.5, 1.5]));
    }

    #[test]
    fn a_box_past_a_periodic_end_meets_the_obstacle_at_the_other_end() {
        use std::f64::consts::PI;
        let domain = Hyperbox::new([0.0, -PI], [1.0, PI]).unwrap();
        let wall = Hyperbox::new([0.0, -2.9], [1.0, -2.8]).unwrap();
        let bounded = SafeSet::new(domain, vec![wall]);
        let periodic = bounded
            .clone()
            .with_periods(crate::periodic::Periods::new(&domain, [false, true]));
        let past = Hyperbox::new([0.4, 3.0], [0.6, 3.5]).unwrap();
        assert!(!bounded.contains_box(&past), "leaves the bounded box");
        assert!(!bounded.meets_obstacle(&past));
        assert!(periodic.meets_obstacle(&past), "3.5 is -2.78 one period on");
        assert!(!periodic.contains_box(&past));
        // 3.3 is -2.98 one period on, short of the wall.
        let short = Hyperbox::new([0.4, 3.0], [0.6, 3.3]).unwrap();
        assert!(periodic.contains_box(&short));
        assert!(periodic.in_obstacle(&[0.5, PI + 0.3]) && !periodic.in_obstacle(&[0.5, PI + 0.2]));
        assert!(periodic.contains_point(&[0.5, 7.0]) && !bounded.contains_point(&[0.5, 7.0]));
        assert!(periodic.in_domain(&[0.5, -9.0]) && !periodic.in_domain(&[1.5, 0.0]));
    }
}
