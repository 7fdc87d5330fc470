//! The growth bound's radius: `exp(L t) r0`, and `r' = L r + w` under an additive
//! disturbance, by scaling and squaring.

use crate::system::{GrowthMatrix, State};

/// How many squarings bring `a` to norm at most 1/2, and the scale `2^-s` that does.
fn scaling<const N: usize>(a: &GrowthMatrix<N>) -> (u32, f64) {
    let norm = a.abs().row_sum().max();
    let mut squarings = 0;
    let mut scale = 1.0;
    while norm * scale > 0.5 {
        scale *= 0.5;
        squarings += 1;
    }
    (squarings, scale)
}

/// `exp(A)` by scaling and squaring with a Taylor polynomial: `A / 2^s` is scaled to norm at
/// most 1/2, where 20 Taylor terms are exact to machine precision, then squared `s` times.
pub fn matrix_exp<const N: usize>(a: &GrowthMatrix<N>) -> GrowthMatrix<N> {
    let (squarings, scale) = scaling(a);
    let scaled = a * scale;
    let mut term = GrowthMatrix::<N>::identity();
    let mut sum = term;
    for k in 1..=20 {
        term = term * scaled / f64::from(k);
        sum += term;
    }
    for _ in 0..squarings {
        sum = sum * sum;
    }
    sum
}

/// The growth bound `r(t) = exp(L t) r0`: a radius of the reachable set of the box
/// `c +- r0` around the trajectory of `c`, for a Metzler `L` bounding the Jacobian.
pub fn growth_radius<const N: usize>(l: &GrowthMatrix<N>, t: f64, r0: &State<N>) -> State<N> {
    let e = matrix_exp(&(l * t));
    let r = e * nalgebra::SVector::<f64, N>::from(*r0);
    std::array::from_fn(|i| r[i])
}

/// The growth bound under an additive disturbance `|d_i| <= w_i` (Reissig et al.,
/// `r' = L r + w`): `r(t) = exp(L t) r0 + (integral of exp(L s) over [0, t]) w`. Both terms
/// are the blocks of `exp([[L, I], [0, 0]] t)`, computed here by the same scaling and
/// squaring as [`matrix_exp`] on the blocks (`Phi(2t) = Phi(t)^2`,
/// `Gamma(2t) = (I + Phi(t)) Gamma(t)`), so no 2N-sized matrix is formed. With `w = 0` it is
/// [`growth_radius`] bit for bit.
pub fn disturbed_growth_radius<const N: usize>(
    l: &GrowthMatrix<N>,
    t: f64,
    r0: &State<N>,
    w: &State<N>,
) -> State<N> {
    if w.iter().all(|&wi| wi == 0.0) {
        return growth_radius(l, t, r0);
    }
    let a = l * t;
    let (squarings, scale) = scaling(&a);
    let scaled = a * scale;
    // Phi = sum scaled^k / k!, Gamma = (t scale) sum scaled^k / (k + 1)!.
    let identity = GrowthMatrix::<N>::identity();
    let mut term = identity;
    let mut phi = identity;
    let mut gamma = identity;
    for k in 1..=20 {
        term = term * scaled / f64::from(k);
        phi += term;
        gamma += term / f64::from(k + 1);
    }
    gamma *= t * scale;
    for _ in 0..squarings {
        gamma = (identity + phi) * gamma;
        phi = phi * phi;
    }
    let r = phi * nalgebra::SVector::<f64, N>::from(*r0)
        + gamma * nalgebra::SVector::<f64, N>::from(*w);
    std::array::from_fn(|i| if r[i].is_nan() { f64::INFINITY } else { r[i] })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_disturbed_radius_solves_the_linear_comparison_system() {
        // r' = L r + w integrated by RK4 at a tiny step against the closed form.
        let l = GrowthMatrix::<2>::new(-0.4, 9.81, 0.003, 0.0036);
        let (r0, w, t) = ([0.05, 0.0004], [0.108, 0.002], 0.25);
        let got = disturbed_growth_radius(&l, t, &r0, &w);
        let rhs = |r: nalgebra::SVector<f64, 2>| l * r + nalgebra::SVector::<f64, 2>::from(w);
        let mut r = nalgebra::SVector::<f64, 2>::from(r0);
        let h = t / 10_000.0;
        for _ in 0..10_000 {
            let k1 = rhs(r);
            let k2 = rhs(r + k1 * (h / 2.0));
            let k3 = rhs(r + k2 * (h / 2.0));
            let k4 = rhs(r + k3 * h);
            r += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        for i in 0..2 {
            assert!(
                (got[i] - r[i]).abs() < 1e-12 * r[i].abs().max(1.0),
                "{got:?} {r:?}"
            );
        }
        // Larger than the undisturbed radius, which it equals bit for bit at w = 0.
        assert!(got[0] > growth_radius(&l, t, &r0)[0]);
        assert_eq!(
            disturbed_growth_radius(&l, t, &r0, &[0.0; 2]),
            growth_radius(&l, t, &r0)
        );
    }

    #[test]
    fn matrix_exponential_matches_closed_forms() {
        // exp([[0, 1], [a, 0]] t) = [[cosh, sinh / w], [w sinh, cosh]] with w = sqrt(a).
        let a: f64 = 9.81;
        let w = a.sqrt();
        let t = 0.3;
        let e = matrix_exp(&(GrowthMatrix::<2>::new(0.0, 1.0, a, 0.0) * t));
        let expect = [
            (w * t).cosh(),
            (w * t).sinh() / w,
            w * (w * t).sinh(),
            (w * t).cosh(),
        ];
        let got = [e[(0, 0)], e[(0, 1)], e[(1, 0)], e[(1, 1)]];
        for (g, x) in got.iter().zip(expect) {
            assert!((g - x).abs() < 1e-13 * x.abs().max(1.0), "{g} vs {x}");
        }
        // A nilpotent matrix: exp is I + A exactly.
        let mut n = GrowthMatrix::<3>::zeros();
        n[(0, 2)] = 40.0;
        let e = matrix_exp(&n);
        assert!((e[(0, 2)] - 40.0).abs() < 1e-12 && (e[(0, 0)] - 1.0).abs() < 1e-12);
        // Negative diagonals (contraction) are handled too.
        let e = matrix_exp(&GrowthMatrix::<1>::new(-30.0));
        assert!((e[(0, 0)] - (-30.0f64).exp()).abs() < 1e-20);
    }
}
