//! The enclosure of the growth bound's radius holds in exact arithmetic: `Phi >= exp(L t)`
//! and `Gamma >= integral of exp(L s) over [0, t]`, entry by entry, against 256-bit
//! references on random Metzler matrices (strongly contracting diagonals among them) and on
//! the bounds of the paper's plants; and it is tight, above the reference by a few units in
//! the last place, so that it does not hold by being huge.

use astro_float::{BigFloat, RoundingMode};
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use tempo::radius_enclosure::RadiusEnclosure;
use tempo::system::GrowthMatrix;

const P: usize = 256;
const RM: RoundingMode = RoundingMode::ToEven;

fn big(x: f64) -> BigFloat {
    BigFloat::from_f64(x, P)
}

type Big = Vec<Vec<BigFloat>>;

fn product(a: &Big, b: &Big) -> Big {
    let n = a.len();
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| (0..n).fold(big(0.0), |s, k| s.add(&a[i][k].mul(&b[k][j], P, RM), P, RM)))
                .collect()
        })
        .collect()
}

/// `exp(E)` in 256 bits, `norm` about its max-row-sum norm: scaled to norm below 1/2, 80 Taylor terms (a tail below 1e-140),
/// squared back.
fn exact_exp(e: &Big, norm: f64) -> Big {
    let n = e.len();
    let mut squarings = 0;
    let mut scale = 1.0;
    while norm * scale > 0.5 {
        scale *= 0.5;
        squarings += 1;
    }
    let a: Big = e
        .iter()
        .map(|row| row.iter().map(|v| v.mul(&big(scale), P, RM)).collect())
        .collect();
    let identity: Big = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| big(if i == j { 1.0 } else { 0.0 }))
                .collect()
        })
        .collect();
    let (mut term, mut sum) = (identity.clone(), identity);
    for k in 1..=80 {
        term = product(&term, &a)
            .into_iter()
            .map(|row| {
                row.into_iter()
                    .map(|v| v.div(&big(f64::from(k)), P, RM))
                    .collect()
            })
            .collect();
        for i in 0..n {
            for j in 0..n {
                sum[i][j] = sum[i][j].add(&term[i][j], P, RM);
            }
        }
    }
    for _ in 0..squarings {
        sum = product(&sum, &sum);
    }
    sum
}

/// Checks the enclosure of `l` over `t` against the 256-bit blocks of
/// `exp([[L, I], [0, 0]] t)`: at or above each entry, and above it by at most `1e-9`
/// relative plus `1e-12` of its row's largest entry.
fn check<const N: usize>(l: &GrowthMatrix<N>, t: f64) {
    let got = RadiusEnclosure::new(l, t).expect("a Metzler matrix");
    let n = 2 * N;
    let mut e: Big = vec![vec![big(0.0); n]; n];
    for i in 0..N {
        for j in 0..N {
            e[i][j] = big(l[(i, j)]).mul(&big(t), P, RM);
        }
        e[i][N + i] = big(t);
    }
    let norm = (0..N)
        .map(|i| (0..N).map(|j| (l[(i, j)] * t).abs()).sum::<f64>() + t)
        .fold(0.0, f64::max);
    let exact = exact_exp(&e, 1.01 * norm);
    for (name, bound, col0) in [("Phi", &got.phi, 0), ("Gamma", &got.gamma, N)] {
        for i in 0..N {
            let row_max = (0..N)
                .map(|j| exact[i][col0 + j].clone())
                .fold(big(0.0), |m, v| if v > m { v } else { m });
            for j in 0..N {
                let want = &exact[i][col0 + j];
                let have = big(bound[(i, j)]);
                assert!(
                    have >= *want,
                    "{name}[{i}][{j}] of L = {l} at t = {t}: {} below the exact {want}",
                    bound[(i, j)]
                );
                let slack =
                    want.mul(&big(1e-9), P, RM)
                        .add(&row_max.mul(&big(1e-12), P, RM), P, RM);
                assert!(
                    have.sub(want, P, RM) <= slack,
                    "{name}[{i}][{j}] of L = {l} at t = {t}: {} far above the exact {want}",
                    bound[(i, j)]
                );
            }
        }
    }
}

fn random_metzler<const N: usize>(rng: &mut Xoshiro256PlusPlus) -> GrowthMatrix<N> {
    GrowthMatrix::<N>::from_fn(|i, j| {
        if i == j {
            rng.random_range(-40.0..10.0)
        } else if rng.random_range(0.0..1.0) < 0.3 {
            0.0
        } else {
            rng.random_range(0.0..10.0)
        }
    })
}

#[test]
fn the_enclosure_contains_the_exact_exponential_and_its_integral() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(36);
    for _ in 0..40 {
        let t = rng.random_range(0.0..1.5);
        check(&random_metzler::<1>(&mut rng), t);
        check(&random_metzler::<2>(&mut rng), t);
        check(&random_metzler::<3>(&mut rng), t);
        check(&random_metzler::<4>(&mut rng), t);
    }
    // The pendulum's bound at its timesteps, and the aircraft's (a contracting speed).
    for t in [0.05, 0.3, 1.9] {
        check(&GrowthMatrix::<2>::new(0.0, 1.0, 9.81, 0.0), t);
        check(
            &GrowthMatrix::<3>::new(-0.0129, 9.81, 0.0, 8.3e-3, 6.7e-5, 0.0, 0.0, 0.0, 0.0),
            t,
        );
    }
    // No time: the identity and 0.
    check(&GrowthMatrix::<2>::new(-3.0, 1.0, 2.0, 0.5), 0.0);
}

/// The radius from the enclosure is at least the exact `Phi r0 + Gamma w`.
#[test]
fn the_radius_is_at_least_the_exact_one() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(37);
    for _ in 0..200 {
        let l = random_metzler::<3>(&mut rng);
        let t = rng.random_range(0.0..1.0);
        let r0: [f64; 3] = std::array::from_fn(|_| rng.random_range(0.0..0.2));
        let w: [f64; 3] = std::array::from_fn(|_| rng.random_range(0.0..0.1));
        let e = RadiusEnclosure::new(&l, t).unwrap();
        let r = e.radius(&r0, &w);
        for (i, &ri) in r.iter().enumerate() {
            let mut exact = big(0.0);
            for j in 0..3 {
                exact = exact
                    .add(&big(e.phi[(i, j)]).mul(&big(r0[j]), P, RM), P, RM)
                    .add(&big(e.gamma[(i, j)]).mul(&big(w[j]), P, RM), P, RM);
            }
            assert!(big(ri) >= exact, "radius {i}: {ri} below {exact}");
        }
    }
}
