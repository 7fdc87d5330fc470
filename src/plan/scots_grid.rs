//! `[state] grid = "scots"`: cell centres at SCOTS v0.2's grid points.
//!
//! SCOTS's `UniformGrid(lb, ub, eta)` puts its points at the integer multiples of `eta`
//! that lie in `[lb, ub]` (with a tolerance of `eta / 1e10` in units of `eta`, its own
//! rounding heuristic): `first = k_lo eta`, `last = k_hi eta`. tempo's cells are boxes
//! around centres, so the same points are the centres of the cells of the box
//! `[first - eta / 2, last + eta / 2]`, one for one.

use serde::{Deserialize, Serialize};

/// Where the cells of the state box lie.
#[derive(Clone, Copy, Debug, Default, Deserialize, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum GridPlacement {
    /// The state box is cut into cells from its lower corner (the default).
    #[default]
    Box,
    /// The box is SCOTS's `[lb, ub]`, and the cell centres are its grid points: the
    /// multiples of the cell size that lie in it.
    Scots,
}

impl GridPlacement {
    /// The box whose cells of size `eta` the placement makes from the box `[lb, ub]`: the
    /// box itself, or the one around SCOTS's points in it (the error: the first dimension
    /// without a point).
    pub fn cells_box(
        self,
        lb: &[f64],
        ub: &[f64],
        eta: &[f64],
    ) -> Result<(Vec<f64>, Vec<f64>), usize> {
        match self {
            GridPlacement::Box => Ok((lb.to_vec(), ub.to_vec())),
            GridPlacement::Scots => scots_box(lb, ub, eta),
        }
    }
}

/// SCOTS's points along one dimension: the first one and how many, or `None` when
/// `[lb, ub]` holds no multiple of `eta`.
pub fn scots_points(lb: f64, ub: f64, eta: f64) -> Option<(f64, u64)> {
    // As SCOTS's constructor: llround(|b| / eta -+ sign(b) (0.5 - eta / 1e10)).
    let delta = eta / 1e10;
    let sign = |b: f64| {
        if b > 0.0 {
            1.0
        } else if b < 0.0 {
            -1.0
        } else {
            0.0
        }
    };
    let (sign_l, sign_u) = (sign(lb), sign(ub));
    let no_l = (lb.abs() / eta + sign_l * (0.5 - delta)).round();
    let no_u = (ub.abs() / eta - sign_u * (0.5 - delta)).round();
    let (k_lo, k_hi) = (sign_l * no_l, sign_u * no_u);
    (k_hi >= k_lo && k_lo.is_finite() && k_hi.is_finite())
        .then(|| (k_lo * eta, (k_hi - k_lo) as u64 + 1))
}

/// The box whose cells of size `eta` are centred on SCOTS's points in `[lb, ub]`, or the
/// first dimension without a point.
pub fn scots_box(lb: &[f64], ub: &[f64], eta: &[f64]) -> Result<(Vec<f64>, Vec<f64>), usize> {
    let n = lb.len().min(ub.len()).min(eta.len());
    let mut lower = vec![0.0; n];
    let mut upper = vec![0.0; n];
    for i in 0..n {
        let (first, count) = scots_points(lb[i], ub[i], eta[i]).ok_or(i)?;
        lower[i] = first - 0.5 * eta[i];
        upper[i] = first + (count as f64 - 0.5) * eta[i];
    }
    Ok((lower, upper))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// SCOTS's aircraft: 362 x 67 x 335 points (8,125,090), the first in v at 840 eta.
    #[test]
    fn the_aircraft_grid_has_scots_point_counts() {
        let eta = [25.0 / 362.0, 3.0 * PI / 180.0 / 66.0, 56.0 / 334.0];
        let lb = [58.0, -3.0 * PI / 180.0, 0.0];
        let ub = [83.0, 0.0, 56.0];
        let counts: Vec<u64> = (0..3)
            .map(|i| scots_points(lb[i], ub[i], eta[i]).unwrap().1)
            .collect();
        assert_eq!(counts, [362, 67, 335]);
        let (first_v, _) = scots_points(lb[0], ub[0], eta[0]).unwrap();
        assert!((first_v - 840.0 * eta[0]).abs() < 1e-12);
        assert!((first_v - 58.0110497).abs() < 1e-6, "{first_v}");
        // At 1.5 x eta: 2,428,470 points, as SCOTS reports.
        let coarse: u64 = (0..3)
            .map(|i| scots_points(lb[i], ub[i], 1.5 * eta[i]).unwrap().1)
            .product();
        assert_eq!(coarse, 2_428_470);
    }

    #[test]
    fn a_box_without_a_multiple_of_eta_has_no_points() {
        assert_eq!(scots_points(0.1, 0.2, 1.0), None);
        assert_eq!(scots_points(-0.5, 0.5, 1.0), Some((0.0, 1)));
        assert_eq!(scots_points(-2.0, -1.0, 1.0), Some((-2.0, 2)));
    }
}
