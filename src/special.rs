//! Special functions of the equations' grammar that the platform's `libm` lacks, in
//! floating point; their interval enclosures are in [`crate::interval`].

/// `sin(z) / z`, accurate near 0, where it is `1 - z^2 / 6 + z^4 / 120 - ...`.
pub fn sinc(z: f64) -> f64 {
    if z.abs() < 1e-4 {
        let z2 = z * z;
        1.0 - z2 / 6.0 * (1.0 - z2 / 20.0)
    } else {
        z.sin() / z
    }
}

/// Below this `|z|`, [`dsinc`] sums its series: the quotient loses the digits of the
/// nearly equal `z cos z` and `sin z`.
pub const DSINC_SERIES_BELOW: f64 = 0.1;

/// `sinc'(z) = (z cos z - sin z) / z^2`, accurate near 0, where it is
/// `-z/3 + z^3/30 - z^5/840 + z^7/45360 - z^9/3991680 + ...` (the `k`-th term
/// `(-1)^k 2k z^(2k-1) / (2k+1)!`; below [`DSINC_SERIES_BELOW`] the first five leave less
/// than `1e-20`).
pub fn dsinc(z: f64) -> f64 {
    if z.abs() < DSINC_SERIES_BELOW {
        let z2 = z * z;
        z * (-1.0 / 3.0
            + z2 * (1.0 / 30.0 + z2 * (-1.0 / 840.0 + z2 * (1.0 / 45_360.0 - z2 / 3_991_680.0))))
    } else {
        (z * z.cos() - z.sin()) / (z * z)
    }
}
