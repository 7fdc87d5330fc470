//! A screen for the `avoid` build's tube queries on systems invariant along some
//! dimensions. A cell's tube is its class's, shifted along those dimensions by the cell's
//! centre, and a box test is a test per dimension; so whether a shifted tube box stays in
//! the state box and misses an obstacle box depends, along each invariant dimension, only
//! on the cell's index there. The screen finds once per tube box the index interval along
//! each invariant dimension where the shifted box is in the state box and, per obstacle,
//! where it meets the obstacle's box; a query is then a few integer comparisons per
//! obstacle, with the same floating-point sums as the query's. Where every obstacle is its
//! box the screen's answer is the safe set's; where an obstacle is cut down by
//! inequalities the screen only answers "clear", and the safe set is asked otherwise.

use super::tube::Tube;
use crate::geometry::Hyperbox;
use crate::safe_set::SafeSet;

/// Indices `first ..= last` along one dimension (empty when `first > last`).
#[derive(Clone, Copy, Debug)]
struct Span {
    first: u32,
    last: u32,
}

impl Span {
    const ALL: Span = Span {
        first: 0,
        last: u32::MAX,
    };

    fn holds(self, i: u32) -> bool {
        self.first <= i && i <= self.last
    }
}

/// One tube box: where its shifted copy is in the state box, and where it meets each
/// obstacle whose box it meets along the other dimensions.
#[derive(Clone, Debug)]
struct BoxScreen<const N: usize> {
    /// `None`: the box leaves the state box along a dimension it is not shifted in.
    inside: Option<[Span; N]>,
    obstacles: Vec<[Span; N]>,
}

impl<const N: usize> BoxScreen<N> {
    /// `shifts[d]`: the shift of each index along dimension `d`, `None` where the box is
    /// not shifted (the tube's own dimensions).
    fn new(b: &Hyperbox<N>, shifts: &[Option<Vec<f64>>; N], safe: &SafeSet<N>) -> Self {
        let domain = safe.domain();
        // The first index where `below(index)` no longer holds (`below` true, then false).
        let first_not = |d: usize, below: &dyn Fn(f64) -> bool| -> u32 {
            let s = shifts[d].as_ref().expect("a shifted dimension");
            s.partition_point(|&shift| below(shift)) as u32
        };
        // Indices `first ..= last` as a span from a half-open count.
        let span = |first: u32, past: u32| match past.checked_sub(1) {
            Some(last) => Span { first, last },
            None => Span { first: 1, last: 0 },
        };
        let mut fixed_inside = true;
        let inside: [Span; N] = std::array::from_fn(|d| match &shifts[d] {
            None => {
                // The same sums as the query's (`+ 0.0` where a cell is not shifted).
                fixed_inside &=
                    domain.lower[d] <= b.lower[d] + 0.0 && b.upper[d] + 0.0 <= domain.upper[d];
                Span::ALL
            }
            Some(_) => span(
                first_not(d, &|s| b.lower[d] + s < domain.lower[d]),
                first_not(d, &|s| b.upper[d] + s <= domain.upper[d]),
            ),
        });
        let obstacles = safe
            .obstacles()
            .iter()
            .filter_map(|o| {
                let mut meets = true;
                let spans: [Span; N] = std::array::from_fn(|d| match &shifts[d] {
                    None => {
                        meets &= o.lower[d] <= b.upper[d] + 0.0 && b.lower[d] + 0.0 <= o.upper[d];
                        Span::ALL
                    }
                    Some(_) => span(
                        first_not(d, &|s| b.upper[d] + s < o.lower[d]),
                        first_not(d, &|s| b.lower[d] + s <= o.upper[d]),
                    ),
                });
                meets.then_some(spans)
            })
            .collect();
        // A box with a NaN bound is in no box (every comparison fails), and the strict
        // comparisons above are the negated ones only without NaN: never clear.
        let finite = b.lower.iter().chain(&b.upper).all(|x| !x.is_nan());
        Self {
            inside: (fixed_inside && finite).then_some(inside),
            obstacles,
        }
    }

    /// Whether the box shifted to the cell at `index` is surely in the state box and
    /// meets no obstacle box.
    fn clear(&self, index: &[u32; N]) -> bool {
        let Some(inside) = &self.inside else {
            return false;
        };
        (0..N).all(|d| inside[d].holds(index[d]))
            && self
                .obstacles
                .iter()
                .all(|spans| (0..N).any(|d| !spans[d].holds(index[d])))
    }
}

/// The screen of one tube: its hull and each segment.
#[derive(Clone, Debug)]
pub struct TubeScreen<const N: usize> {
    hull: Option<BoxScreen<N>>,
    segments: Vec<BoxScreen<N>>,
    /// Every obstacle is its box: "not clear" is then "unsafe", and the safe set need not
    /// be asked.
    exact: bool,
}

impl<const N: usize> TubeScreen<N> {
    /// The screen of `tube` for cells shifted by `shifts[d][index]` along each shifted
    /// dimension `d` (non-decreasing in the index: the centres minus a fixed start).
    ///
    /// On a state box that wraps the screen clears nothing and is not exact, so every query
    /// goes to the safe set, which cuts boxes at the seam: the screen's per-dimension spans
    /// assume one interval per dimension.
    pub fn new(tube: &Tube<N>, shifts: &[Option<Vec<f64>>; N], safe: &SafeSet<N>) -> Self {
        if safe.periods().any() {
            return Self {
                hull: None,
                segments: Vec::new(),
                exact: false,
            };
        }
        Self {
            hull: tube.hull.as_ref().map(|h| BoxScreen::new(h, shifts, safe)),
            segments: tube
                .segments
                .iter()
                .map(|s| BoxScreen::new(s, shifts, safe))
                .collect(),
            exact: safe.obstacles_are_boxes(),
        }
    }

    /// Whether a part that is not [`clear`](Self::clear) is unsafe.
    pub fn is_exact(&self) -> bool {
        self.exact
    }

    /// Whether the tube's part (`None`: the hull, `Some(k)`: segment `k`) shifted to the
    /// cell at `index` is surely safe.
    pub fn clear(&self, part: Option<usize>, index: &[u32; N]) -> bool {
        let screen = match part {
            None => self.hull.as_ref(),
            Some(k) => self.segments.get(k),
        };
        screen.is_some_and(|s| s.clear(index))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;
    use rand::rngs::Xoshiro256PlusPlus;
    use rand::{RngExt, SeedableRng};

    /// The screen and the safe set agree on every shifted box when the obstacles are
    /// plain boxes (the screen is then exact, so it screens every query it can), boxes
    /// touching a wall's face, leaving the state box or sticking out of it included.
    #[test]
    fn the_screen_says_clear_exactly_where_the_safe_set_does() {
        let domain = Hyperbox::new([-0.1, -0.1, -3.5], [10.1, 10.1, 3.5]).unwrap();
        let grid = Grid::new(domain, [0.2, 0.2, 0.2]).unwrap();
        let safe = SafeSet::new(
            domain,
            vec![
                Hyperbox::new([1.0, 0.0, -3.5], [1.2, 9.0, 3.5]).unwrap(),
                Hyperbox::new([4.6, 1.0, -3.5], [4.8, 10.0, 3.5]).unwrap(),
                Hyperbox::new([7.0, 7.0, -1.0], [8.0, 8.0, 1.0]).unwrap(),
            ],
        );
        let start = grid.centre(grid.cell_at(&[0, 0, 0]));
        let shifts: [Option<Vec<f64>>; 3] = std::array::from_fn(|d| {
            (d < 2).then(|| {
                (0..grid.counts()[d])
                    .map(|i| {
                        let mut index = [0u32; 3];
                        index[d] = i;
                        grid.centre(grid.cell_at(&index))[d] - start[d]
                    })
                    .collect()
            })
        });
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
        let (mut clear, mut blocked) = (0, 0);
        for _ in 0..300 {
            let lower = [
                start[0] + rng.random_range(-0.5..0.5),
                start[1] + rng.random_range(-0.5..0.5),
                rng.random_range(-3.6..3.0),
            ];
            let width = [
                rng.random_range(0.0..0.8),
                rng.random_range(0.0..0.8),
                rng.random_range(0.0..0.6),
            ];
            let b = Hyperbox {
                lower,
                upper: std::array::from_fn(|i| lower[i] + width[i]),
            };
            let screen = BoxScreen::new(&b, &shifts, &safe);
            for cell in grid.cells().step_by(7) {
                let index = grid.multi_index(cell);
                let centre = grid.centre(cell);
                let moved = Hyperbox {
                    lower: std::array::from_fn(|i| {
                        b.lower[i] + if i < 2 { centre[i] - start[i] } else { 0.0 }
                    }),
                    upper: std::array::from_fn(|i| {
                        b.upper[i] + if i < 2 { centre[i] - start[i] } else { 0.0 }
                    }),
                };
                let exact = safe.contains_box(&moved);
                assert_eq!(screen.clear(&index), exact, "{b} at {index:?}");
                clear += u32::from(exact);
                blocked += u32::from(!exact);
            }
        }
        assert!(clear > 10_000 && blocked > 10_000, "{clear} {blocked}");
    }
}
