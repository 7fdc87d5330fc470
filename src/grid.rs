//! Uniform grid over the state box: cell ids, multi-indices, centres, point -> cell and
//! box -> range of cells.
//!
//! The grid tiles the state box exactly: along dimension `i` it has
//! `n_i = ceil(width_i / requested_i)` cells of size `width_i / n_i`, so the cell size never
//! exceeds the requested one and the union of the cells is the state box itself (no overhang
//! beyond `X`, no uncovered sliver).

use crate::geometry::Hyperbox;
use crate::periodic::Periods;

/// How close, in cell widths, an edge must be to a specification bound to count as on it.
pub const EDGE_TOLERANCE: f64 = 1e-9;

/// An abstract state: the linear index of a cell (dimension 0 varies fastest).
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
pub struct CellId(pub u32);

impl CellId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Why a grid could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GridError {
    #[error("dimension {dim}: cell size {size} must be positive and finite")]
    BadCellSize { dim: usize, size: f64 },
    #[error("dimension {dim}: the state box has zero width")]
    FlatDomain { dim: usize },
    #[error("the grid has {cells} cells, more than the {max} a 32-bit cell id can name")]
    TooManyCells { cells: u128, max: u64 },
}

/// A rectangular block of cells, given by inclusive multi-index bounds. Along a periodic
/// dimension the block may run past the last cell and on from the first: `hi` is then at or
/// above the count, below `lo` plus the count, and index `k` names cell `k mod count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CellRange<const N: usize> {
    pub lo: [u32; N],
    pub hi: [u32; N],
}

impl<const N: usize> CellRange<N> {
    /// Number of cells in the block.
    pub fn len(&self) -> u64 {
        (0..N)
            .map(|i| u64::from(self.hi[i] - self.lo[i] + 1))
            .product()
    }

    pub fn is_empty(&self) -> bool {
        false
    }

    /// Whether the block holds the cell at `index`, for a block that does not wrap
    /// ([`Grid::block_contains`] for one that may).
    pub fn contains(&self, index: &[u32; N]) -> bool {
        (0..N).all(|i| self.lo[i] <= index[i] && index[i] <= self.hi[i])
    }
}

/// A uniform grid over a box.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid<const N: usize> {
    domain: Hyperbox<N>,
    cell_size: [f64; N],
    counts: [u32; N],
    strides: [u64; N],
    num_cells: u32,
    /// The dimensions along which the grid wraps (none unless [`Grid::with_periods`]).
    periods: Periods<N>,
}

impl<const N: usize> Grid<N> {
    /// The grid over `domain` with cells no larger than `requested` along each dimension.
    pub fn new(domain: Hyperbox<N>, requested: [f64; N]) -> Result<Self, GridError> {
        let mut counts = [0u32; N];
        let mut cell_size = [0.0; N];
        let mut total: u128 = 1;
        for dim in 0..N {
            let size = requested[dim];
            if !(size.is_finite() && size > 0.0) {
                return Err(GridError::BadCellSize { dim, size });
            }
            let width = domain.width(dim);
            if width <= 0.0 {
                return Err(GridError::FlatDomain { dim });
            }
            // A relative slack keeps 10.2 / 0.2 at 51 cells rather than 52 through rounding.
            let n = (width / size * (1.0 - 1e-12)).ceil().max(1.0);
            if n > f64::from(u32::MAX) {
                return Err(GridError::TooManyCells {
                    cells: n as u128,
                    max: u64::from(u32::MAX),
                });
            }
            counts[dim] = n as u32;
            cell_size[dim] = width / n;
            total *= u128::from(counts[dim]);
        }
        if total > u128::from(u32::MAX) {
            return Err(GridError::TooManyCells {
                cells: total,
                max: u64::from(u32::MAX),
            });
        }
        let mut strides = [0u64; N];
        let mut stride = 1u64;
        for dim in 0..N {
            strides[dim] = stride;
            stride *= u64::from(counts[dim]);
        }
        Ok(Self {
            domain,
            cell_size,
            counts,
            strides,
            num_cells: total as u32,
            periods: Periods::none(),
        })
    }

    /// The same grid wrapping along the dimensions flagged in `periodic`: the state box's
    /// extent there is one period, its last cell the neighbour of its first.
    pub fn with_periods(mut self, periodic: [bool; N]) -> Self {
        self.periods = Periods::new(&self.domain, periodic);
        self
    }

    pub fn periods(&self) -> &Periods<N> {
        &self.periods
    }

    /// `x` moved by whole periods into the state box along the periodic dimensions.
    pub fn wrap(&self, x: &[f64; N]) -> [f64; N] {
        self.periods.wrap(x)
    }

    /// Whether `x` is in X: in the state box along every dimension that does not wrap, and
    /// finite along those that do.
    pub fn contains_point(&self, x: &[f64; N]) -> bool {
        self.periods.contains_point(&self.domain, x)
    }

    /// Whether the closed box `b` lies in X ([`Grid::contains_point`] for its bounds).
    pub fn contains_box(&self, b: &Hyperbox<N>) -> bool {
        self.contains_point(&b.lower)
            && self.contains_point(&b.upper)
            && (0..N).all(|d| b.lower[d] <= b.upper[d])
    }

    pub fn domain(&self) -> &Hyperbox<N> {
        &self.domain
    }

    /// The actual cell size (at most the requested one).
    pub fn cell_size(&self) -> &[f64; N] {
        &self.cell_size
    }

    pub fn counts(&self) -> &[u32; N] {
        &self.counts
    }

    pub fn num_cells(&self) -> usize {
        self.num_cells as usize
    }

    pub fn cells(&self) -> impl Iterator<Item = CellId> + use<N> {
        (0..self.num_cells).map(CellId)
    }

    pub fn multi_index(&self, cell: CellId) -> [u32; N] {
        let mut rest = u64::from(cell.0);
        std::array::from_fn(|dim| {
            let k = (rest % u64::from(self.counts[dim])) as u32;
            rest /= u64::from(self.counts[dim]);
            k
        })
    }

    pub fn cell_at(&self, index: &[u32; N]) -> CellId {
        let id: u64 = (0..N).map(|d| u64::from(index[d]) * self.strides[d]).sum();
        CellId(id as u32)
    }

    /// Lower edge of cell `k` along `dim`; the last edge is the domain's upper bound exactly.
    fn edge(&self, dim: usize, k: u32) -> f64 {
        if k == self.counts[dim] {
            self.domain.upper[dim]
        } else {
            self.domain.lower[dim] + f64::from(k) * self.cell_size[dim]
        }
    }

    pub fn cell_box(&self, cell: CellId) -> Hyperbox<N> {
        let index = self.multi_index(cell);
        Hyperbox {
            lower: std::array::from_fn(|d| self.edge(d, index[d])),
            upper: std::array::from_fn(|d| self.edge(d, index[d] + 1)),
        }
    }

    pub fn centre(&self, cell: CellId) -> [f64; N] {
        self.cell_box(cell).centre()
    }

    /// Half the cell size: the radius `r0` of every cell around its centre.
    pub fn half_cell(&self) -> [f64; N] {
        std::array::from_fn(|d| 0.5 * self.cell_size[d])
    }

    /// The cell containing `x`, or `None` outside the state box. A point on a shared face
    /// belongs to the upper cell; the domain's upper face belongs to the last cell.
    ///
    /// Along a periodic dimension `x` is first wrapped into the period.
    #[inline]
    pub fn cell_of(&self, x: &[f64; N]) -> Option<CellId> {
        if self.periods.any() {
            return self.cell_of_wrapped(x);
        }
        self.cell_of_in_box(x)
    }

    /// [`Grid::cell_of`] on a grid that wraps: kept out of line, so that the plain lookup
    /// every sample of a bounded grid makes stays small enough to inline.
    #[inline(never)]
    fn cell_of_wrapped(&self, x: &[f64; N]) -> Option<CellId> {
        self.cell_of_in_box(&self.wrap(x))
    }

    #[inline]
    fn cell_of_in_box(&self, x: &[f64; N]) -> Option<CellId> {
        if !self.domain.contains_point(x) {
            return None;
        }
        // `x` is in the box, so the quotient is not negative and the float-to-int cast's
        // truncation is its floor (without the libm call `floor` is on x86-64 without SSE4.1).
        let index: [u32; N] = std::array::from_fn(|d| {
            let k = (x[d] - self.domain.lower[d]) / self.cell_size[d];
            (k.max(0.0) as u32).min(self.counts[d] - 1)
        });
        Some(self.cell_at(&index))
    }

    /// All cells that meet the closed box `b` (a box touching a face includes the neighbour
    /// behind it), or `None` if `b` does not meet the state box.
    ///
    /// Rounded outward by [`EDGE_TOLERANCE`] cell widths: a bound computed as `centre + r0`
    /// can land a few ulps short of the edge `lower + (k + 1) eta` that the cell's own corner
    /// sits on, and the corner's successor would then be missed. Outward rounding makes the
    /// touching rule hold whatever the last bits of the arithmetic are.
    ///
    /// Along a periodic dimension the block wraps (see [`CellRange`]): a box past the upper
    /// end meets the first cells, one touching an end meets the cells on both sides of the
    /// seam, and one a period wide meets them all.
    pub fn cells_meeting(&self, b: &Hyperbox<N>) -> Option<CellRange<N>> {
        let meets = (0..N).all(|d| {
            if self.periods.is_periodic(d) {
                b.lower[d].is_finite() && b.upper[d].is_finite() && b.lower[d] <= b.upper[d]
            } else {
                self.domain.lower[d] <= b.upper[d] && b.lower[d] <= self.domain.upper[d]
            }
        });
        if !meets {
            return None;
        }
        let mut lo = [0u32; N];
        let mut hi = [0u32; N];
        for d in 0..N {
            let last = self.counts[d] - 1;
            let from = (b.lower[d] - self.domain.lower[d]) / self.cell_size[d];
            let to = (b.upper[d] - self.domain.lower[d]) / self.cell_size[d];
            if self.periods.is_periodic(d) {
                (lo[d], hi[d]) = wrapped_span(
                    ceil(from - EDGE_TOLERANCE) - 1.0,
                    floor(to + EDGE_TOLERANCE),
                    self.counts[d],
                );
                continue;
            }
            // ceil - 1: a lower bound on edge k, or within the tolerance above it, also meets
            // cell k - 1.
            lo[d] = clamp_index(ceil(from - EDGE_TOLERANCE) - 1.0, last);
            // floor: an upper bound on edge k, or within the tolerance below it, meets cell k.
            hi[d] = clamp_index(floor(to + EDGE_TOLERANCE), last);
        }
        Some(CellRange { lo, hi })
    }

    /// All cells contained in the closed box `b`, or `None` if there are none.
    ///
    /// An edge within [`EDGE_TOLERANCE`] cell widths of a bound of `b` counts as lying on it:
    /// the decimal bounds of an experiment file (0.3) and the binary edge arithmetic
    /// (-0.1 + 2 x 0.19999999999999998) cannot meet exactly otherwise, and a target would
    /// lose a whole row of cells to a rounding error of 1e-17.
    pub fn cells_inside(&self, b: &Hyperbox<N>) -> Option<CellRange<N>> {
        let mut lo = [0u32; N];
        let mut hi = [0u32; N];
        for d in 0..N {
            let from = (b.lower[d] - self.domain.lower[d]) / self.cell_size[d];
            let to = (b.upper[d] - self.domain.lower[d]) / self.cell_size[d];
            let first = ceil(from - EDGE_TOLERANCE).max(0.0);
            let past = floor(to + EDGE_TOLERANCE).min(f64::from(self.counts[d]));
            if past - first < 1.0 {
                return None;
            }
            lo[d] = first as u32;
            hi[d] = (past - 1.0) as u32;
        }
        Some(CellRange { lo, hi })
    }

    /// Appends the ids of the cells of a block to `out`, in increasing order: the same ids
    /// as [`Grid::cells_in`], written a run of consecutive ids (dimension 0) at a time.
    ///
    /// A block that wraps is pushed cell by cell and its ids sorted.
    pub fn push_cells_in(&self, range: &CellRange<N>, out: &mut Vec<CellId>) {
        if (0..N).any(|d| range.hi[d] >= self.counts[d]) {
            let start = out.len();
            out.extend(self.cells_in(range));
            out[start..].sort_unstable();
            return;
        }
        let run = range.hi[0] - range.lo[0] + 1;
        let mut index = range.lo;
        loop {
            let start = self.cell_at(&index).0;
            out.extend((start..start + run).map(CellId));
            // Odometer over dimensions 1.., dimension 1 fastest.
            let mut next = false;
            for (k, (lo, hi)) in index.iter_mut().zip(range.lo.iter().zip(&range.hi)).skip(1) {
                if *k < *hi {
                    *k += 1;
                    next = true;
                    break;
                }
                *k = *lo;
            }
            if !next {
                return;
            }
        }
    }

    /// Whether `cell` is in the block, which may wrap along a periodic dimension.
    pub fn block_contains(&self, range: &CellRange<N>, cell: CellId) -> bool {
        let index = self.multi_index(cell);
        (0..N).all(|d| {
            let n = self.counts[d];
            // Unwrapped: `index` or one period on lies in `lo ..= hi`.
            let (k, lo, hi) = (index[d], range.lo[d], range.hi[d]);
            (lo <= k && k <= hi) || (hi >= n && k + n <= hi)
        })
    }

    /// The ids of the cells of a block, in increasing order unless the block wraps.
    pub fn cells_in(&self, range: &CellRange<N>) -> impl Iterator<Item = CellId> + '_ {
        let range = *range;
        let mut index = range.lo;
        let mut done = false;
        std::iter::from_fn(move || {
            if done {
                return None;
            }
            let wrapped: [u32; N] = std::array::from_fn(|d| index[d] % self.counts[d]);
            let id = self.cell_at(&wrapped);
            // Odometer over the multi-index, dimension 0 fastest (matches increasing ids).
            done = true;
            for (k, (lo, hi)) in index.iter_mut().zip(range.lo.iter().zip(&range.hi)) {
                if *k < *hi {
                    *k += 1;
                    done = false;
                    break;
                }
                *k = *lo;
            }
            Some(id)
        })
    }
}

/// `x.floor()` without the libm call it is on x86-64 without SSE4.1 (a builder rounds every
/// box it places): the same value for every finite `x` of magnitude below 2^63, which is
/// all a cell index can be; larger ones saturate, and every caller clamps them anyway.
#[inline]
pub fn floor(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t > x { t - 1.0 } else { t }
}

/// `x.ceil()`, as [`floor`] is `x.floor()`.
#[inline]
pub fn ceil(x: f64) -> f64 {
    let t = x as i64 as f64;
    if t < x { t + 1.0 } else { t }
}

/// The cells `first ..= past_last` (unwrapped indices, either may be outside
/// `0 .. count`) along a periodic dimension of `count` cells, as a block's `(lo, hi)`: `lo`
/// in `0 .. count`, `hi` below `lo + count`, the whole circle where the span covers it.
fn wrapped_span(first: f64, last: f64, count: u32) -> (u32, u32) {
    let n = f64::from(count);
    if last - first + 1.0 >= n {
        return (0, count - 1);
    }
    let lo = first - floor(first / n) * n;
    // `lo` is an integer in `[0, n)` up to rounding of the product, which `min` keeps there.
    let lo = lo.clamp(0.0, n - 1.0);
    (lo as u32, (lo + (last - first)) as u32)
}

fn clamp_index(k: f64, last: u32) -> u32 {
    if k <= 0.0 {
        0
    } else if k >= f64::from(last) {
        last
    } else {
        k as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_grid() -> Grid<2> {
        // 4 x 2 cells of size 0.25 x 0.5 over [0, 1] x [0, 1].
        Grid::new(Hyperbox::new([0.0, 0.0], [1.0, 1.0]).unwrap(), [0.25, 0.5]).unwrap()
    }

    #[test]
    fn pushing_a_block_gives_the_ids_of_iterating_it() {
        let g = Grid::new(
            Hyperbox::new([0.0, 0.0, 0.0], [5.0, 4.0, 3.0]).unwrap(),
            [1.0, 1.0, 1.0],
        )
        .unwrap();
        for range in [
            CellRange {
                lo: [0, 0, 0],
                hi: [4, 3, 2],
            },
            CellRange {
                lo: [1, 2, 1],
                hi: [3, 2, 2],
            },
            CellRange {
                lo: [4, 0, 2],
                hi: [4, 3, 2],
            },
            CellRange {
                lo: [2, 1, 0],
                hi: [2, 1, 0],
            },
        ] {
            let mut pushed = vec![CellId(99)];
            g.push_cells_in(&range, &mut pushed);
            let iterated: Vec<CellId> = std::iter::once(CellId(99))
                .chain(g.cells_in(&range))
                .collect();
            assert_eq!(pushed, iterated, "{range:?}");
        }
    }

    #[test]
    fn grid_tiles_the_box_exactly_with_cells_no_larger_than_asked() {
        let g = Grid::new(
            Hyperbox::new(
                [-0.1, -std::f64::consts::PI],
                [10.1, 2.0 * std::f64::consts::PI],
            )
            .unwrap(),
            [0.2, 0.1],
        )
        .unwrap();
        assert_eq!(g.counts(), &[51, 95]);
        assert!(g.cell_size()[1] <= 0.1);
        let last = g.cell_box(CellId(g.num_cells() as u32 - 1));
        assert_eq!(last.upper, g.domain().upper);
    }

    #[test]
    fn the_fast_floor_and_ceil_are_the_library_ones() {
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            2.5,
            -2.5,
            1e15 + 0.5,
            -1e15 - 0.5,
        ];
        values.extend([
            1.0 - f64::EPSILON,
            -1.0 + f64::EPSILON,
            1e-300,
            -1e-300,
            4503599627370497.0,
        ]);
        let mut seed = 9u64;
        for _ in 0..100_000 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let unit = (seed >> 11) as f64 / (1u64 << 53) as f64;
            values.push((unit - 0.5) * 2e4);
            values.push(((unit - 0.5) * 2e4).round() + [0.0, 1e-12, -1e-12][(seed % 3) as usize]);
        }
        for x in values {
            assert_eq!(floor(x), x.floor(), "floor {x}");
            assert_eq!(ceil(x), x.ceil(), "ceil {x}");
        }
    }

    #[test]
    fn ids_and_multi_indices_round_trip() {
        let g = unit_grid();
        for cell in g.cells() {
            assert_eq!(g.cell_at(&g.multi_index(cell)), cell);
            assert_eq!(g.cell_of(&g.centre(cell)), Some(cell));
        }
        assert_eq!(g.cell_of(&[1.0, 1.0]), Some(CellId(7)));
        assert_eq!(g.cell_of(&[1.0 + 1e-9, 0.5]), None);
    }

    #[test]
    fn closed_box_touching_a_face_includes_the_neighbour() {
        let g = unit_grid();
        let b = Hyperbox::new([0.25, 0.1], [0.5, 0.2]).unwrap();
        let r = g.cells_meeting(&b).unwrap();
        assert_eq!((r.lo, r.hi), ([0, 0], [2, 0]));
        let ids: Vec<_> = g.cells_in(&r).collect();
        assert_eq!(ids, vec![CellId(0), CellId(1), CellId(2)]);
        assert_eq!(r.len(), 3);
    }

    #[test]
    fn a_bound_a_few_ulps_short_of_an_edge_still_touches_it() {
        let g = unit_grid();
        // 0.5 - 2 ulp: the cell [0.5, 0.75] is touched, as the exact bound would.
        let short = 0.5 - 2.0 * f64::EPSILON * 0.5;
        let r = g
            .cells_meeting(&Hyperbox::new([0.3, 0.1], [short, 0.2]).unwrap())
            .unwrap();
        assert_eq!((r.lo[0], r.hi[0]), (1, 2));
        let r = g
            .cells_meeting(&Hyperbox::new([0.5 + 1e-16, 0.1], [0.6, 0.2]).unwrap())
            .unwrap();
        assert_eq!((r.lo[0], r.hi[0]), (1, 2));
        // Clearly inside a cell: no neighbour.
        let r = g
            .cells_meeting(&Hyperbox::new([0.3, 0.1], [0.45, 0.2]).unwrap())
            .unwrap();
        assert_eq!((r.lo[0], r.hi[0]), (1, 1));
    }

    #[test]
    fn cells_inside_a_box_are_whole_cells() {
        let g = unit_grid();
        let inside = g
            .cells_inside(&Hyperbox::new([0.2, 0.0], [0.76, 1.0]).unwrap())
            .unwrap();
        assert_eq!((inside.lo, inside.hi), ([1, 0], [2, 1]));
        assert!(
            g.cells_inside(&Hyperbox::new([0.3, 0.0], [0.45, 1.0]).unwrap())
                .is_none()
        );
        // Decimal bounds on binary edges: [0.3, 0.7] holds the cells [0.3, 0.5], [0.5, 0.7]
        // of a 0.2 grid starting at -0.1, though -0.1 + 2 x 0.2 rounds below 0.3.
        let g = Grid::new(Hyperbox::new([-0.1], [10.1]).unwrap(), [0.2]).unwrap();
        let r = g
            .cells_inside(&Hyperbox::new([0.3], [0.7]).unwrap())
            .unwrap();
        assert_eq!((r.lo, r.hi), ([2], [3]));
    }

    /// A heading of 8 cells over [-4, 4] (cells of 1) beside a bounded dimension.
    fn heading_grid() -> Grid<2> {
        Grid::new(Hyperbox::new([0.0, -4.0], [2.0, 4.0]).unwrap(), [1.0, 1.0])
            .unwrap()
            .with_periods([false, true])
    }

    fn met(g: &Grid<2>, lower: [f64; 2], upper: [f64; 2]) -> Vec<u32> {
        let r = g
            .cells_meeting(&Hyperbox::new(lower, upper).unwrap())
            .unwrap();
        let mut out = Vec::new();
        g.push_cells_in(&r, &mut out);
        assert!(
            out.windows(2).all(|w| w[0] < w[1]),
            "sorted, no repeat: {out:?}"
        );
        assert_eq!(out.len() as u64, r.len());
        for c in g.cells() {
            assert_eq!(g.block_contains(&r, c), out.contains(&c), "{c:?} in {r:?}");
        }
        out.iter().map(|&c| g.multi_index(c)[1]).collect()
    }

    #[test]
    fn blocks_wrap_around_a_periodic_dimension() {
        let g = heading_grid();
        let headings = |lo: f64, hi: f64| {
            let mut h = met(&g, [0.2, lo], [0.4, hi]);
            h.dedup();
            h
        };
        // Inside: as a bounded grid would have it.
        assert_eq!(headings(-1.5, 0.5), vec![2, 3, 4]);
        // Past the upper end: the first cells.
        assert_eq!(headings(3.5, 5.5), vec![0, 1, 7]);
        // Below the lower end, several periods off.
        assert_eq!(headings(-4.5 - 16.0, -3.5 - 16.0), vec![0, 7]);
        // Touching an end meets the cell on the other side of the seam.
        assert_eq!(headings(3.2, 4.0), vec![0, 7]);
        assert_eq!(headings(-4.0, -3.2), vec![0, 7]);
        // A period wide: every cell, once.
        assert_eq!(headings(-10.0, 10.0), (0..8).collect::<Vec<_>>());
        // Along the bounded dimension nothing wraps: beyond X meets nothing.
        assert!(
            g.cells_meeting(&Hyperbox::new([2.5, 0.0], [3.0, 1.0]).unwrap())
                .is_none()
        );
        assert!(!g.contains_box(&Hyperbox::new([1.5, 0.0], [2.5, 1.0]).unwrap()));
        assert!(g.contains_box(&Hyperbox::new([1.5, 3.0], [1.9, 9.0]).unwrap()));
        assert!(!g.contains_point(&[1.0, f64::NAN]));
        let unbounded = Hyperbox {
            lower: [1.0, 1.0],
            upper: [1.0, f64::INFINITY],
        };
        assert!(g.cells_meeting(&unbounded).is_none());
        // A point wraps into its cell.
        assert_eq!(g.cell_of(&[0.5, 4.5]), g.cell_of(&[0.5, -3.5]));
        assert_eq!(g.multi_index(g.cell_of(&[0.5, 4.5]).unwrap()), [0, 0]);
        assert_eq!(g.cell_of(&[2.5, 0.0]), None);
    }

    #[test]
    fn impossible_grids_are_refused() {
        let b = Hyperbox::new([0.0], [1.0]).unwrap();
        assert!(matches!(
            Grid::new(b, [0.0]),
            Err(GridError::BadCellSize { .. })
        ));
        assert!(matches!(
            Grid::new(b, [-1.0]),
            Err(GridError::BadCellSize { .. })
        ));
        assert!(matches!(
            Grid::new(b, [1e-12]),
            Err(GridError::TooManyCells { .. })
        ));
        let flat = Hyperbox::new([0.0], [0.0]).unwrap();
        assert!(matches!(
            Grid::new(flat, [0.1]),
            Err(GridError::FlatDomain { .. })
        ));
    }
}
