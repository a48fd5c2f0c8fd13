//! The polynomial gcd by the modular method against the primitive pseudo-remainder sequence,
//! and the square-free part built on it, on products with shared and repeated factors and
//! coefficients far beyond a machine word.
use crate::common;

use num_bigint::BigInt;
use proptest::prelude::*;
use rewardbias::solve::poly::Poly;

/// A factor: small coefficients, or one coefficient scaled by a large power of 3 (the shape
/// of the stochastic advantages, whose coefficients carry powers of a probability's
/// denominator).
fn arb_factor() -> impl Strategy<Value = Poly> {
    (
        prop::collection::vec(-9i64..=9, 2..=5),
        0usize..4,
        0u32..120,
    )
        .prop_map(|(mut c, at, big)| {
            if c.iter().skip(1).all(|&x| x == 0) {
                c[1] = 1;
            }
            let mut p: Vec<BigInt> = c.iter().map(|&x| BigInt::from(x)).collect();
            let i = at % p.len();
            p[i] = &p[i] * BigInt::from(3).pow(big) + 1;
            Poly::new(p)
        })
}

/// `(a, b)` sharing a random common part, each with its own cofactor.
fn arb_pair() -> impl Strategy<Value = (Poly, Poly)> {
    (
        prop::collection::vec(arb_factor(), 0..4),
        prop::collection::vec(arb_factor(), 1..4),
        prop::collection::vec(arb_factor(), 1..4),
        -50i64..50,
    )
        .prop_map(|(common, fa, fb, k)| {
            let prod = |fs: &[Poly]| fs.iter().fold(Poly::from_i64(&[1]), |acc, f| acc.mul(f));
            let g = prod(&common);
            let k = BigInt::from(if k == 0 { 1 } else { k });
            (g.mul(&prod(&fa)).scale(&k), g.mul(&prod(&fb)))
        })
}

proptest! {
    #![proptest_config(common::prop_config_with(96))]

    #[test]
    fn poly_gcd_modular_equals_prs((a, b) in arb_pair()) {
        let g = a.gcd(&b);
        prop_assert_eq!(&g, &a.gcd_prs(&b));
        prop_assert_eq!(&g, &b.gcd(&a));
        prop_assert!(a.div_checked(&g).is_some() && b.div_checked(&g).is_some());
    }

    #[test]
    fn poly_square_free_equals_prs(fs in prop::collection::vec(arb_factor(), 1..4), reps in prop::collection::vec(1usize..4, 3)) {
        let mut p = Poly::from_i64(&[-2]);
        for (f, &r) in fs.iter().zip(reps.iter().cycle()) {
            for _ in 0..r {
                p = p.mul(f);
            }
        }
        let d = p.derivative();
        let want = p.div_exact(&p.gcd_prs(&d)).normalized();
        prop_assert_eq!(p.square_free(), want);
    }
}

#[test]
fn poly_gcd_of_a_large_common_factor() {
    // (3^200 x^2 + x - 1)^2 (x + 5) and its derivative: a gcd with 300-bit coefficients.
    let big = BigInt::from(3).pow(200);
    let f = Poly::new(vec![BigInt::from(-1), BigInt::from(1), big]);
    let p = f.mul(&f).mul(&Poly::from_i64(&[5, 1]));
    let g = p.gcd(&p.derivative());
    assert_eq!(g, f);
    assert_eq!(g, p.gcd_prs(&p.derivative()));
    assert_eq!(p.square_free(), f.mul(&Poly::from_i64(&[5, 1])));
    assert_eq!(p.div_checked(&Poly::from_i64(&[7, 1])), None);
}
