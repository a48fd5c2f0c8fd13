//! The exact sparse solve of the stochastic solver (`solve::sparse_exact`, whose blocks go
//! through the modular method of `solve::sparse_modular`) against an independent dense
//! Gauss-Jordan elimination over the rationals, on random substochastic systems with
//! probabilities of small and of large denominators; and a block whose solution is too long
//! for the modular method's primes falls back to rational elimination with the same answer.
use crate::common;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Zero};
use proptest::prelude::*;
use rewardbias::solve::sparse_exact::{solve, Row};
use rewardbias::solve::sparse_modular;

/// `x = b + M x` by dense Gauss-Jordan elimination of `(I - M) x = b` with partial pivoting
/// on the first nonzero entry.
fn dense(rows: &[Row], b: &[BigRational]) -> Vec<BigRational> {
    let n = rows.len();
    let mut a = vec![vec![BigRational::zero(); n + 1]; n];
    for i in 0..n {
        a[i][i] = BigRational::one();
        for (j, m) in &rows[i] {
            a[i][*j as usize] -= m;
        }
        a[i][n] = b[i].clone();
    }
    for c in 0..n {
        let p = (c..n).find(|&r| !a[r][c].is_zero()).expect("nonsingular");
        a.swap(c, p);
        let inv = a[c][c].clone().recip();
        for x in a[c].iter_mut() {
            *x *= &inv;
        }
        for r in 0..n {
            if r != c && !a[r][c].is_zero() {
                let f = a[r][c].clone();
                for k in 0..=n {
                    let t = &f * &a[c][k];
                    a[r][k] -= t;
                }
            }
        }
    }
    a.into_iter().map(|row| row[n].clone()).collect()
}

/// A random system: each state moves to up to three others with weights `w / d` that leave
/// at least `1 / d` of its mass out of the system (so `I - M` is a nonsingular M-matrix), `d`
/// small or a large power of 3 times a small number.
fn arb_system() -> impl Strategy<Value = (Vec<Row>, Vec<BigRational>)> {
    (2usize..=12).prop_flat_map(|n| {
        (
            prop::collection::vec(
                (
                    prop::collection::vec((0..n as u32, 1u32..=4), 0..=3),
                    1u32..=3,
                    0u32..=3,
                ),
                n,
            ),
            prop::collection::vec(-20i64..=20, n),
            0u32..=80,
        )
            .prop_map(|(spec, bs, big)| {
                let scale = BigInt::from(3).pow(big);
                let mut rows = Vec::new();
                for (targets, extra, kind) in spec {
                    let total: u32 = targets.iter().map(|t| t.1).sum::<u32>() + extra;
                    let d = if kind == 0 {
                        BigInt::from(total) * &scale
                    } else {
                        BigInt::from(total)
                    };
                    let mut row: Row = Vec::new();
                    for (j, w) in targets {
                        // Weights over a larger denominator for `kind == 0`: the mass left out
                        // is then most of it; distinct columns merged.
                        let v = BigRational::new(BigInt::from(w), d.clone());
                        match row.iter_mut().find(|(c, _)| *c == j) {
                            Some((_, x)) => *x += v,
                            None => row.push((j, v)),
                        }
                    }
                    rows.push(row);
                }
                let b = bs
                    .into_iter()
                    .map(|x| BigRational::new(BigInt::from(x), BigInt::from(7)))
                    .collect();
                (rows, b)
            })
    })
}

proptest! {
    #![proptest_config(common::prop_config_with(96))]

    #[test]
    fn sparse_solve_equals_dense_rational_elimination((rows, b) in arb_system()) {
        let x = solve(&rows, b.clone()).unwrap();
        prop_assert_eq!(&x, &dense(&rows, &b));
        // And it solves the system exactly.
        for (i, row) in rows.iter().enumerate() {
            let mut r = b[i].clone();
            for (j, m) in row {
                r += m * &x[*j as usize];
            }
            prop_assert_eq!(&r, &x[i]);
        }
    }
}

/// `I - M` as the sorted rows `sparse_modular::solve` takes (for two-state cycles: no
/// self-loops).
fn i_minus(rows: &[Row]) -> Vec<std::collections::BTreeMap<u32, BigRational>> {
    rows.iter()
        .enumerate()
        .map(|(i, row)| {
            let mut m = std::collections::BTreeMap::new();
            m.insert(i as u32, BigRational::one());
            for (j, v) in row {
                m.insert(*j, -v.clone());
            }
            m
        })
        .collect()
}

/// A two-state cycle whose probabilities have denominators of about 4,000 bits: its solution
/// is longer than `MAX_PRIMES` primes hold, so the modular method gives up and the rational
/// elimination answers, equal to the dense one.
#[test]
fn a_solution_too_long_for_the_primes_falls_back_to_rational_elimination() {
    let d: BigInt = BigInt::from(3).pow(2600u32) + 1;
    let p = BigRational::new(&d - 1, d.clone());
    let q = BigRational::new(&d - 2, d.clone());
    let rows: Vec<Row> = vec![vec![(1, p)], vec![(0, q)]];
    let b = vec![BigRational::one(), BigRational::new(1.into(), 3.into())];
    let a = i_minus(&rows);
    assert!(sparse_modular::solve(&a, &b).is_none());
    assert_eq!(solve(&rows, b.clone()).unwrap(), dense(&rows, &b));
    // A short one of the same shape does conclude.
    let rows: Vec<Row> = vec![
        vec![(1, BigRational::new(1.into(), 2.into()))],
        vec![(0, BigRational::new(1.into(), 3.into()))],
    ];
    let a = i_minus(&rows);
    assert_eq!(sparse_modular::solve(&a, &b).unwrap(), dense(&rows, &b));
}
