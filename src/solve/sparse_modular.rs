//! One strongly connected block `A y = r` of [`super::sparse_exact`] solved exactly by the
//! modular method, instead of elimination over the rationals.
//!
//! Why: over `BigRational` every operation of the elimination reduces a fraction by a gcd, and
//! those gcds were most of the exact stochastic path's time (a FrozenLake 8x8 block: 53 states,
//! a few ms a solve, hundreds of solves a run). Modulo word-size primes nothing grows.
//!
//! Method: each row is scaled to integers (times the lcm of its denominators); per prime just
//! below 2^62 the same pivot-free sparse elimination as the rational one runs over `F_p` (a
//! zero pivot modulo `p`, an unlucky prime, skips it); the residues are combined by the Chinese
//! remainder theorem and turned into fractions by rational reconstruction with a common
//! denominator. A candidate is accepted only if it satisfies the integer system exactly (one
//! pass of integer products, no gcd), and the system is nonsingular as soon as one prime gave
//! a solution (its determinant is nonzero modulo that prime), so an accepted candidate is
//! *the* solution: no unlucky prime or premature reconstruction can make it wrong. Without
//! an accepted candidate within [`MAX_PRIMES`] primes the caller's rational elimination runs.
//!
//! # Complexity
//! A block of k states whose rows have fill-in bandwidth w, solution entries of b bits:
//! per prime O(k w^2) word operations (the elimination) and O(k) big-integer operations (the
//! remaindering); O(b / 61 + 1) primes; each reconstruction attempt O(b^2 / 64^2) for the
//! first entry plus O(k) products; one verification of O(nnz) big-integer products.

use std::collections::BTreeMap;

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};

use super::poly::modular::{inv_mod, primes_below_2_62, reduce, sub_mod, Shoup};

/// Primes at most (61 bits each: solutions of about 3,900 bits); beyond, the rational
/// elimination.
pub const MAX_PRIMES: usize = 64;

/// The exact `y` with `A y = r` (rows of `A` as sorted maps from column to entry), or `None`
/// when the modular method did not conclude (see the module docs).
pub fn solve(
    a_rows: &[BTreeMap<u32, BigRational>],
    rhs: &[BigRational],
) -> Option<Vec<BigRational>> {
    let k = a_rows.len();
    let mut rows: Vec<Vec<(u32, BigInt)>> = Vec::with_capacity(k);
    let mut b: Vec<BigInt> = Vec::with_capacity(k);
    for (row, r) in a_rows.iter().zip(rhs) {
        let l = row
            .values()
            .fold(r.denom().clone(), |l, v| l.lcm(v.denom()));
        rows.push(
            row.iter()
                .filter(|(_, v)| !v.is_zero())
                .map(|(c, v)| (*c, v.numer() * (&l / v.denom())))
                .collect(),
        );
        b.push(r.numer() * (&l / r.denom()));
    }
    let mut m = BigInt::one();
    let mut y: Vec<BigInt> = Vec::new();
    let mut used = 0usize;
    let mut next_try = 1usize;
    for p in primes_below_2_62(MAX_PRIMES) {
        let Some(u) = solve_mod(&rows, &b, p) else {
            continue;
        };
        if used == 0 {
            y = u.into_iter().map(BigInt::from).collect();
        } else {
            // y + m t with t = (u - y) / m mod p: the residue mod m p.
            let minv = Shoup::new(inv_mod(reduce(&m, p), p), p);
            for (yi, ui) in y.iter_mut().zip(u) {
                let t = minv.mul(sub_mod(ui, reduce(yi, p), p), p);
                *yi += &m * t;
            }
        }
        m *= p;
        used += 1;
        // Attempts at 1, 2, 3, ..., 8 primes, then about every quarter more.
        if used >= next_try {
            next_try = if used < 8 { used + 1 } else { used + used / 4 };
            if let Some(x) = candidate(&y, &m).filter(|x| satisfies(&rows, &b, x)) {
                return Some(
                    x.nums
                        .into_iter()
                        .zip(x.dens)
                        .map(|(n, d)| BigRational::new(n, d))
                        .collect(),
                );
            }
        }
    }
    None
}

/// The pivot-free left-looking elimination of [`super::sparse_exact`] over `F_p`; `None` for
/// a zero pivot modulo `p`.
fn solve_mod(rows: &[Vec<(u32, BigInt)>], b: &[BigInt], p: u64) -> Option<Vec<u64>> {
    let k = rows.len();
    let mut u: Vec<Vec<(u32, u64)>> = Vec::with_capacity(k);
    let mut ur: Vec<u64> = Vec::with_capacity(k);
    for (i, src) in rows.iter().enumerate() {
        let mut row: BTreeMap<u32, u64> = src.iter().map(|(c, v)| (*c, reduce(v, p))).collect();
        let mut r = reduce(&b[i], p);
        while let Some((&c, _)) = row.first_key_value() {
            if c as usize >= i {
                break;
            }
            let f = row.remove(&c).expect("the first key");
            if f == 0 {
                continue;
            }
            let f = Shoup::new(f, p);
            for (cc, v) in &u[c as usize] {
                let e = row.entry(*cc).or_insert(0);
                *e = sub_mod(*e, f.mul(*v, p), p);
            }
            r = sub_mod(r, f.mul(ur[c as usize], p), p);
        }
        let piv = row.remove(&(i as u32)).unwrap_or(0);
        if piv == 0 {
            return None;
        }
        let inv = Shoup::new(inv_mod(piv, p), p);
        u.push(
            row.into_iter()
                .filter(|&(_, v)| v != 0)
                .map(|(c, v)| (c, inv.mul(v, p)))
                .collect(),
        );
        ur.push(inv.mul(r, p));
    }
    let mut y = vec![0u64; k];
    for i in (0..k).rev() {
        let mut v = ur[i];
        for (c, a) in &u[i] {
            v = sub_mod(v, Shoup::new(*a, p).mul(y[*c as usize], p), p);
        }
        y[i] = v;
    }
    Some(y)
}

/// A candidate solution: entry `i` is `nums[i] / dens[i]`, every `dens[i]` dividing `den`.
struct Candidate {
    nums: Vec<BigInt>,
    dens: Vec<BigInt>,
    den: BigInt,
}

/// Fractions congruent to the residues `y` modulo `m` with numerators and the common
/// denominator below `sqrt(m / 2)` (Wang's rational reconstruction, the denominator found so
/// far tried first), or `None`.
fn candidate(y: &[BigInt], m: &BigInt) -> Option<Candidate> {
    let bound = (m >> 1usize).sqrt();
    let half = m >> 1usize;
    let mut den = BigInt::one();
    let (mut nums, mut dens) = (Vec::with_capacity(y.len()), Vec::with_capacity(y.len()));
    for yi in y {
        let mut z = (yi * &den).mod_floor(m);
        if z > half {
            z -= m;
        }
        if z.abs() > bound {
            let (n, d) = reconstruct(&z.mod_floor(m), m, &bound)?;
            den *= d;
            z = n;
        }
        if den > bound {
            return None;
        }
        nums.push(z);
        dens.push(den.clone());
    }
    Some(Candidate { nums, dens, den })
}

/// `n / d` with `n = a d mod m`, `|n| <= bound`, `0 < d <= bound` (extended Euclid stopped
/// at the bound), or `None`.
fn reconstruct(a: &BigInt, m: &BigInt, bound: &BigInt) -> Option<(BigInt, BigInt)> {
    let (mut r0, mut r1) = (m.clone(), a.clone());
    let (mut t0, mut t1) = (BigInt::zero(), BigInt::one());
    while &r1 > bound {
        let (q, r) = r0.div_rem(&r1);
        (r0, r1) = (r1, r);
        let t = &t0 - &q * &t1;
        (t0, t1) = (t1, t);
    }
    if t1.is_zero() || t1.abs() > *bound || !r1.gcd(&t1).is_one() {
        return None;
    }
    Some(if t1.is_negative() {
        (-r1, -t1)
    } else {
        (r1, t1)
    })
}

/// Whether the candidate solves the integer system exactly: every row's products with the
/// candidate scaled to the common denominator.
fn satisfies(rows: &[Vec<(u32, BigInt)>], b: &[BigInt], x: &Candidate) -> bool {
    let scaled: Vec<BigInt> = x
        .nums
        .iter()
        .zip(&x.dens)
        .map(|(n, d)| n * (&x.den / d))
        .collect();
    rows.iter().zip(b).all(|(row, bi)| {
        let lhs = row
            .iter()
            .fold(BigInt::zero(), |acc, (c, v)| acc + v * &scaled[*c as usize]);
        lhs == bi * &x.den
    })
}
