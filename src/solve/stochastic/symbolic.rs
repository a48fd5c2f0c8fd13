//! A stationary policy's advantages in a stochastic MDP as integer polynomials in gamma,
//! exactly: the sign of every advantage on `(0, 1)` is the sign of its polynomial there.
//!
//! Scaling makes everything integral: `D_P` (the lcm of the probabilities' denominators),
//! `Q = D_P P` and `y = gamma / D_P`, so `gamma P = y Q`; `D_r` (the lcm of the rewards' and
//! the absorbing reward's denominators). With `W = D_r (1 - gamma) v` the policy's values
//! satisfy `W = beta(y) + y Q_pi W`, `beta_s(y) = R_s + (C qT_s - D_P R_s) y` (`R = D_r r`,
//! `C = D_r c` for terminals worth `c / (1 - gamma)`, `qT = D_P P(terminal)`). With
//! `Delta(y) = det(I - y Q_pi)`, positive for gamma in `[0, 1)` (`I - gamma P_pi` is a
//! nonsingular M-matrix), `n = Delta W` is a vector of integer polynomials of degree at most
//! `|S|`: the first `|S| + 1` coefficients of `Delta` times the power series
//! `W = sum_t y^t W_t` (`W_0 = R`, `W_1 = beta_1 + Q W_0`, `W_t = Q W_{t-1}`, integer vectors).
//! The advantage of pair `k` at state `s`, times the positive `D_r (1 - gamma) Delta`, is
//! `N_k = beta_k Delta + y sum_j Q_kj n_j - n_s`, rewritten in gamma (coefficient `i` times
//! `D_P^(deg - i)`) and made primitive.
//!
//! `Delta` is the reversed characteristic polynomial of `Q_pi`, computed modulo primes near
//! 2^62 (Hessenberg reduction, O(|S|^3) each) and lifted by the Chinese remainder theorem:
//! a principal `k`-minor of `Q_pi` is at most `M^k` (Hadamard, `M` the largest row sum), so
//! `|Delta_k| <= C(|S|, k) M^k < 2^(|S| (1 + log2 M))` and that many bits of primes suffice.
//!
//! # Complexity
//! Per policy: O(|S|^3) word operations per prime (O(|S| log M / 62) primes), O(|S| · nnz)
//! big-integer operations for the series, O(|S|^3) for the products `Delta W`, O(pairs ·
//! outcomes · |S|) for the advantages. Degrees are up to `|S| + 1`.

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, Zero};

use super::StochMdp;
use crate::solve::poly::modular::{inv_mod, mul_mod, primes_below_2_62, reduce, sub_mod, Shoup};
use crate::solve::poly::Poly;
use crate::solve::Next;

/// The MDP's transitions and rewards scaled to integers (see the module docs).
pub(super) struct Scaled {
    /// `D_P`.
    dp: BigInt,
    /// Per pair, `Q`'s row: (state, integer weight), targets distinct.
    q: Vec<Vec<(u32, BigInt)>>,
    /// Per pair, `qT`.
    qt: Vec<BigInt>,
    /// Per pair, `R`.
    r: Vec<BigInt>,
    /// `C`.
    c: BigInt,
}

impl Scaled {
    /// `m` with terminals worth `absorbing / (1 - gamma)` (0: worth nothing).
    pub(super) fn new(m: &StochMdp, absorbing: &BigRational) -> Scaled {
        let mut dp = BigInt::one();
        for (_, p) in &m.outcomes {
            dp = dp.lcm(p.denom());
        }
        let mut dr = absorbing.denom().clone();
        for v in &m.reward_values {
            dr = dr.lcm(v.denom());
        }
        let int = |x: &BigRational, d: &BigInt| x.numer() * (d / x.denom());
        let pairs = m.out.len() - 1;
        let mut q = Vec::with_capacity(pairs);
        let mut qt = Vec::with_capacity(pairs);
        for k in 0..pairs {
            let mut row: Vec<(u32, BigInt)> = Vec::new();
            let mut t = BigInt::zero();
            for (next, p) in m.outcomes(k) {
                let w = int(p, &dp);
                match next {
                    Next::State(j) => match row.iter_mut().find(|(c, _)| c == j) {
                        Some((_, x)) => *x += w,
                        None => row.push((*j, w)),
                    },
                    Next::Terminal(_) => t += w,
                }
            }
            q.push(row);
            qt.push(t);
        }
        let r = m
            .reward
            .iter()
            .map(|&i| int(&m.reward_values[i as usize], &dr))
            .collect();
        Scaled {
            c: int(absorbing, &dr),
            dp,
            q,
            qt,
            r,
        }
    }
}

/// Per pair, the numerator of its advantage (from [`advantages_y`]) as a primitive integer
/// polynomial in gamma; the zero polynomial exactly when the advantage is identically zero
/// (the policy's own pairs among them).
pub(super) fn advantages(sc: &Scaled, raw: &[Vec<BigInt>]) -> Vec<Poly> {
    let deg = raw.first().map_or(0, Vec::len);
    let mut pows = vec![BigInt::one()];
    for _ in 0..deg {
        let last = pows.last().expect("nonempty").clone();
        pows.push(last * &sc.dp);
    }
    raw.iter().map(|c| in_gamma(c.clone(), &pows)).collect()
}

/// Per pair of `m`, its advantage under `policy` times `D_r (1 - gamma) Delta`, as the
/// coefficients of a polynomial in `y = gamma / D_P` (lowest degree first, `|S| + 2` of them
/// for every pair): one positive factor for every pair, so these compare the pairs'
/// Q-values at any gamma in `(0, 1)`, not only their signs.
pub(super) fn advantages_y(m: &StochMdp, sc: &Scaled, policy: &[usize]) -> Vec<Vec<BigInt>> {
    let n = m.n_states();
    let own: Vec<usize> = (0..n).map(|s| m.start[s] as usize + policy[s]).collect();
    let delta = det_series(n, |s| &sc.q[own[s]]);
    // beta_1 per state.
    let beta1 = |k: usize| &sc.c * &sc.qt[k] - &sc.dp * &sc.r[k];
    // The power series W_0 ..= W_n.
    let mut w: Vec<Vec<BigInt>> = Vec::with_capacity(n + 1);
    w.push(own.iter().map(|&k| sc.r[k].clone()).collect());
    for t in 1..=n {
        let prev = &w[t - 1];
        let next: Vec<BigInt> = (0..n)
            .map(|s| {
                let mut acc = if t == 1 {
                    beta1(own[s])
                } else {
                    BigInt::zero()
                };
                for (j, x) in &sc.q[own[s]] {
                    acc += x * &prev[*j as usize];
                }
                acc
            })
            .collect();
        w.push(next);
    }
    // n_s = Delta W_s truncated at degree n (exact: its degree is at most n).
    let nv: Vec<Vec<BigInt>> = (0..n)
        .map(|s| {
            (0..=n)
                .map(|i| {
                    let mut acc = BigInt::zero();
                    for (j, d) in delta.iter().enumerate().take(i + 1) {
                        if !d.is_zero() {
                            acc += d * &w[i - j][s];
                        }
                    }
                    acc
                })
                .collect()
        })
        .collect();
    let mut out = Vec::with_capacity(m.out.len() - 1);
    for s in 0..n {
        for k in m.pairs(s) {
            let mut c = vec![BigInt::zero(); n + 2];
            let b1 = beta1(k);
            for (i, d) in delta.iter().enumerate() {
                c[i] += &sc.r[k] * d;
                c[i + 1] += &b1 * d;
            }
            for (j, x) in &sc.q[k] {
                for (i, v) in nv[*j as usize].iter().enumerate() {
                    if !v.is_zero() {
                        c[i + 1] += x * v;
                    }
                }
            }
            for (i, v) in nv[s].iter().enumerate() {
                c[i] -= v;
            }
            out.push(c);
        }
    }
    out
}

/// Per pair, its advantage from [`advantages_y`] at the rational `gamma`, times one positive
/// factor common to every pair: `sum_i c_i a^i (b D_P)^(L - 1 - i)` for `gamma = a / b` and
/// `L` coefficients.
pub(super) fn advantages_at(sc: &Scaled, raw: &[Vec<BigInt>], gamma: &BigRational) -> Vec<BigInt> {
    let l = raw.first().map_or(0, Vec::len);
    let (a, b) = (gamma.numer(), gamma.denom() * &sc.dp);
    // w[i] = a^i b^(L - 1 - i).
    let mut w = vec![BigInt::one(); l];
    for i in 1..l {
        w[i] = &w[i - 1] * a;
    }
    let mut bp = BigInt::one();
    for i in (0..l).rev() {
        w[i] *= &bp;
        bp *= &b;
    }
    raw.iter()
        .map(|c| {
            let mut acc = BigInt::zero();
            for (x, wi) in c.iter().zip(&w) {
                if !x.is_zero() {
                    acc += x * wi;
                }
            }
            acc
        })
        .collect()
}

/// `sum c_i y^i` with `y = gamma / D_P`, times `D_P^deg`: `sum c_i D_P^(deg - i) gamma^i`,
/// primitive.
fn in_gamma(mut c: Vec<BigInt>, pows: &[BigInt]) -> Poly {
    while c.last().is_some_and(Zero::is_zero) {
        c.pop();
    }
    let Some(deg) = c.len().checked_sub(1) else {
        return Poly::zero();
    };
    for (i, x) in c.iter_mut().enumerate() {
        *x *= &pows[deg - i];
    }
    Poly::new(c).primitive()
}

/// `det(I - y Q)` for the `n x n` integer matrix with rows `row(s)`, lowest degree first
/// (length `n + 1`), by the characteristic polynomial of `Q` modulo enough primes.
fn det_series<'a>(n: usize, row: impl Fn(usize) -> &'a Vec<(u32, BigInt)>) -> Vec<BigInt> {
    if n == 0 {
        return vec![BigInt::one()];
    }
    let mut norm = BigInt::one();
    for s in 0..n {
        let sum: BigInt = row(s).iter().map(|(_, x)| x.abs()).sum();
        norm = norm.max(sum);
    }
    // |Delta_k| < 2^(n (1 + bits(M))); the symmetric lift needs one bit more.
    let bits = n as u64 * (1 + norm.bits()) + 2;
    let count = (bits / 61 + 1) as usize;
    let primes = primes_below_2_62(count);
    let mut lifted: Vec<BigInt> = vec![BigInt::zero(); n + 1];
    let mut modulus = BigInt::one();
    for &p in &primes {
        let pb = BigInt::from(p);
        let mut a = vec![vec![0u64; n]; n];
        for (s, line) in a.iter_mut().enumerate() {
            for (j, x) in row(s) {
                line[*j as usize] = reduce(x, p);
            }
        }
        let chi = charpoly_mod(a, p);
        // det(I - yQ) = y^n chi(1 / y): coefficient i is chi's coefficient n - i.
        let inv = BigInt::from(inv_mod(reduce(&modulus, p), p));
        for (i, x) in lifted.iter_mut().enumerate() {
            let r = BigInt::from(chi[n - i]);
            let t = ((&r - &*x).mod_floor(&pb) * &inv).mod_floor(&pb);
            *x += &modulus * t;
        }
        modulus *= &pb;
    }
    let half = &modulus >> 1usize;
    for x in lifted.iter_mut() {
        if *x > half {
            *x -= &modulus;
        }
    }
    debug_assert!(lifted[0].is_one());
    lifted
}

/// `det(x I - A)` modulo the prime `p`, lowest degree first (length `n + 1`): reduction to
/// upper Hessenberg form by similarity, then the classical recurrence on its leading
/// principal minors. O(n^3).
fn charpoly_mod(mut a: Vec<Vec<u64>>, p: u64) -> Vec<u64> {
    let n = a.len();
    let add = |x: u64, y: u64| {
        let t = x + y;
        if t >= p {
            t - p
        } else {
            t
        }
    };
    for j in 0..n.saturating_sub(2) {
        let Some(piv) = (j + 1..n).find(|&i| a[i][j] != 0) else {
            continue;
        };
        if piv != j + 1 {
            a.swap(piv, j + 1);
            for line in a.iter_mut() {
                line.swap(piv, j + 1);
            }
        }
        let inv = Shoup::new(inv_mod(a[j + 1][j], p), p);
        for i in j + 2..n {
            let u = inv.mul(a[i][j], p);
            if u == 0 {
                continue;
            }
            let u = Shoup::new(u, p);
            // Row i -= u row j+1; then column j+1 += u column i (the inverse similarity).
            let (upper, lower) = a.split_at_mut(i);
            for (x, &y) in lower[0].iter_mut().zip(&upper[j + 1]) {
                *x = sub_mod(*x, u.mul(y, p), p);
            }
            for line in a.iter_mut() {
                line[j + 1] = add(line[j + 1], u.mul(line[i], p));
            }
        }
    }
    // polys[m]: the characteristic polynomial of the leading m x m block.
    let mut polys: Vec<Vec<u64>> = vec![vec![1]];
    for m in 1..=n {
        let h = |i: usize, j: usize| a[i - 1][j - 1];
        let prev = &polys[m - 1];
        let mut next = vec![0u64; m + 1];
        let hmm = Shoup::new(h(m, m), p);
        for (i, &c) in prev.iter().enumerate() {
            next[i + 1] = add(next[i + 1], c);
            next[i] = sub_mod(next[i], hmm.mul(c, p), p);
        }
        let mut t = 1u64;
        for i in (1..m).rev() {
            t = mul_mod(t, h(i + 1, i), p);
            let f = mul_mod(t, h(i, m), p);
            if f == 0 {
                continue;
            }
            let f = Shoup::new(f, p);
            for (x, &c) in next.iter_mut().zip(&polys[i - 1]) {
                *x = sub_mod(*x, f.mul(c, p), p);
            }
        }
        polys.push(next);
    }
    polys.pop().expect("n + 1 polynomials")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn det_of_a_small_matrix() {
        // Q = [[1, 2], [3, 4]]: det(I - yQ) = 1 - 5y - 2y^2.
        let rows = [
            vec![(0u32, BigInt::from(1)), (1, BigInt::from(2))],
            vec![(0u32, BigInt::from(3)), (1, BigInt::from(4))],
        ];
        let d = det_series(2, |s| &rows[s]);
        assert_eq!(d, vec![BigInt::from(1), BigInt::from(-5), BigInt::from(-2)]);
    }

    fn det3(m: &[[i64; 3]; 3], y: i64) -> i64 {
        let a = |i: usize, j: usize| i64::from(i == j) - y * m[i][j];
        a(0, 0) * (a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1))
            - a(0, 1) * (a(1, 0) * a(2, 2) - a(1, 2) * a(2, 0))
            + a(0, 2) * (a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0))
    }

    #[test]
    fn det_of_3x3_matrices_with_and_without_pivoting() {
        for m in [
            [[0, 1, 0], [0, 0, 1], [1, 0, 0]],
            [[1, 0, 2], [0, 1, 0], [3, 0, 1]],
            [[2, 0, 0], [0, 0, 0], [0, 5, 7]],
        ] {
            let rows: Vec<Vec<(u32, BigInt)>> = m
                .iter()
                .map(|r| {
                    r.iter()
                        .enumerate()
                        .filter(|(_, &x)| x != 0)
                        .map(|(j, &x)| (j as u32, BigInt::from(x)))
                        .collect()
                })
                .collect();
            let d = det_series(3, |s| &rows[s]);
            for y in [-3i64, 1, 2, 7] {
                let v: BigInt = d
                    .iter()
                    .enumerate()
                    .map(|(i, c)| c * BigInt::from(y).pow(i as u32))
                    .sum();
                assert_eq!(v, BigInt::from(det3(&m, y)), "{m:?} at {y}");
            }
        }
    }
}
