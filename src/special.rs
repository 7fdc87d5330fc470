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

/// `(x.sin(), x.cos())`, in one call where the platform's `libm` computes both at once: on
/// glibc, `sincos` reduces the argument once and returns the very values of `sin` and `cos`
/// (its source shares their code; the test below compares millions of arguments bit for
/// bit), for about 60% of the two calls' time.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    {
        unsafe extern "C" {
            fn sincos(x: f64, sin: *mut f64, cos: *mut f64);
        }
        let (mut s, mut c) = (0.0, 0.0);
        // SAFETY: glibc's sincos writes one double through each pointer, both valid.
        unsafe { sincos(x, &mut s, &mut c) };
        (s, c)
    }
    #[cfg(not(all(target_os = "linux", target_env = "gnu")))]
    {
        (x.sin(), x.cos())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::Xoshiro256PlusPlus;
    use rand::{RngExt, SeedableRng};

    /// The fused call gives `sin` and `cos` bit for bit: small, moderate and huge arguments
    /// (glibc's slow path reduces them differently), tiny ones, random bit patterns, and the
    /// special values.
    #[test]
    fn sin_cos_is_sin_and_cos_bit_for_bit() {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        let check = |x: f64| {
            let (s, c) = sin_cos(x);
            assert!(same(s, x.sin()) && same(c, x.cos()), "{x:e}");
        };
        for _ in 0..500_000 {
            check(rng.random_range(-8.0..8.0));
            check(rng.random_range(-2e3..2e3));
            check(rng.random_range(-1e-6..1e-6));
            check(f64::from_bits(rng.random::<u64>()));
        }
        for x in [
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            1e300,
            -1e300,
        ] {
            check(x);
        }
    }
}
