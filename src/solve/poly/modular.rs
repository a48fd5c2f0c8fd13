//! Word-size modular arithmetic for exact polynomial work: primes just below 2^62, reduction
//! of big integers modulo them, polynomial gcds over `F_p`, and the gcd over Z by the modular
//! method (Brown; Collins), verified by exact division so that no unlucky prime can make it
//! wrong.
//!
//! Why: the primitive pseudo-remainder sequence ([`Poly::gcd_prs`]) spends nearly all its time
//! in the contents of its intermediate remainders, whose coefficients grow to thousands of bits
//! for the degree-50 advantages of a stochastic MDP; modulo word-size primes nothing grows.
//!
//! # Complexity
//! Degree `d`, coefficients of `b` bits, gcd coefficients of `c` bits: per prime O(d b / 64)
//! word operations to reduce and O(d^2) for Euclid over `F_p`; O(c / 61 + 2) primes; the
//! Chinese remaindering O(d) big-integer operations per prime; one verification by two exact
//! divisions over Z, O(d^2) big-integer operations.

use num_bigint::{BigInt, Sign};
use num_integer::Integer;
use num_traits::One;

use super::Poly;

/// `a b mod p`.
pub(crate) fn mul_mod(a: u64, b: u64, p: u64) -> u64 {
    ((a as u128 * b as u128) % p as u128) as u64
}

/// `a^e mod p`.
pub(crate) fn pow_mod(mut a: u64, mut e: u64, p: u64) -> u64 {
    let mut r = 1u64;
    while e > 0 {
        if e & 1 == 1 {
            r = mul_mod(r, a, p);
        }
        a = mul_mod(a, a, p);
        e >>= 1;
    }
    r
}

/// `a^-1 mod p` for a prime `p < 2^63` not dividing `a`, by the extended Euclidean
/// algorithm on words (the cofactors stay below `p` in magnitude).
pub(crate) fn inv_mod(a: u64, p: u64) -> u64 {
    let (mut r0, mut r1) = (p, a % p);
    let (mut t0, mut t1) = (0i64, 1i64);
    while r1 != 0 {
        let q = r0 / r1;
        (r0, r1) = (r1, r0 - q * r1);
        (t0, t1) = (t1, t0 - q as i64 * t1);
    }
    debug_assert_eq!(r0, 1, "{a} is not invertible modulo {p}");
    if t0 < 0 {
        (t0 + p as i64) as u64
    } else {
        t0 as u64
    }
}

/// Deterministic Miller-Rabin for 64-bit integers (these bases suffice below 3.3e24).
pub(crate) fn is_prime(n: u64) -> bool {
    if n < 2 {
        return false;
    }
    const BASES: [u64; 12] = [2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37];
    for &b in &BASES {
        if n % b == 0 {
            return n == b;
        }
    }
    let (mut d, mut r) = (n - 1, 0);
    while d % 2 == 0 {
        d /= 2;
        r += 1;
    }
    'bases: for &b in &BASES {
        let mut x = pow_mod(b, d, n);
        if x == 1 || x == n - 1 {
            continue;
        }
        for _ in 1..r {
            x = mul_mod(x, x, n);
            if x == n - 1 {
                continue 'bases;
            }
        }
        return false;
    }
    true
}

/// The `count` largest primes below 2^62 (each above 2^61, so `count` of them hold more
/// than `61 count` bits), largest first.
pub(crate) fn primes_below_2_62(count: usize) -> Vec<u64> {
    static CACHE: std::sync::Mutex<Vec<u64>> = std::sync::Mutex::new(Vec::new());
    let mut cache = CACHE.lock().expect("prime cache");
    let mut x = cache.last().map_or((1u64 << 62) - 1, |&p| p - 2);
    while cache.len() < count {
        if is_prime(x) {
            cache.push(x);
        }
        x -= 2;
    }
    cache[..count].to_vec()
}

/// Multiplication by a fixed `w < p` modulo a fixed `p < 2^63` with Shoup's precomputed
/// quotient `floor(w 2^64 / p)`: two word products and one correction instead of a 128-bit
/// division (the inner loops multiply many values by one factor).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Shoup {
    w: u64,
    wq: u64,
}

impl Shoup {
    /// `w` (reduced, `w < p`) prepared for multiplications modulo `p`.
    pub(crate) fn new(w: u64, p: u64) -> Shoup {
        debug_assert!(w < p && p < 1 << 63);
        Shoup {
            w,
            wq: (((w as u128) << 64) / p as u128) as u64,
        }
    }

    /// `w x mod p` for any 64-bit `x`: the estimated quotient is short by at most one, so
    /// `w x - q p` lies in `[0, 2p)`, and `2p < 2^64`.
    #[inline]
    pub(crate) fn mul(self, x: u64, p: u64) -> u64 {
        let q = ((self.wq as u128 * x as u128) >> 64) as u64;
        let r = self.w.wrapping_mul(x).wrapping_sub(q.wrapping_mul(p));
        if r >= p {
            r - p
        } else {
            r
        }
    }
}

/// `a - b mod p` for `a, b < p`.
#[inline]
pub(crate) fn sub_mod(a: u64, b: u64, p: u64) -> u64 {
    if a >= b {
        a - b
    } else {
        a + (p - b)
    }
}

/// `x mod p` in `[0, p)`, for `p < 2^63`, without allocating: Horner in base 2^64 with
/// `2^64 mod p` as a [`Shoup`] factor.
pub(crate) fn reduce(x: &BigInt, p: u64) -> u64 {
    let base = Shoup::new(((1u128 << 64) % p as u128) as u64, p);
    reduce_with(x, p, base)
}

/// [`reduce`] with `base = 2^64 mod p` prepared once.
fn reduce_with(x: &BigInt, p: u64, base: Shoup) -> u64 {
    let mut r = 0u64;
    for d in x.magnitude().iter_u64_digits().rev() {
        // r 2^64 + d = r (2^64 mod p) + d (mod p), and d mod p < p.
        let t = base.mul(r, p) + d % p;
        r = if t >= p { t - p } else { t };
    }
    if x.sign() == Sign::Minus && r != 0 {
        p - r
    } else {
        r
    }
}

/// The coefficients of `a` modulo `p`, or `None` when `p` divides the leading coefficient.
fn reduce_poly(a: &Poly, p: u64) -> Option<Vec<u64>> {
    let base = Shoup::new(((1u128 << 64) % p as u128) as u64, p);
    let v: Vec<u64> = a.c.iter().map(|x| reduce_with(x, p, base)).collect();
    (*v.last()? != 0).then_some(v)
}

/// The monic gcd over `F_p` of two polynomials with nonzero leading coefficients (lowest
/// degree first); `x` and `y` are used up.
fn gcd_mod(mut x: Vec<u64>, mut y: Vec<u64>, p: u64) -> Vec<u64> {
    let trim = |v: &mut Vec<u64>| {
        while v.last() == Some(&0) {
            v.pop();
        }
    };
    if x.len() < y.len() {
        std::mem::swap(&mut x, &mut y);
    }
    while !y.is_empty() {
        // x mod y over F_p.
        let ly = inv_mod(*y.last().expect("nonempty"), p);
        while x.len() >= y.len() {
            let f = Shoup::new(mul_mod(*x.last().expect("nonempty"), ly, p), p);
            let off = x.len() - y.len();
            for (xj, &yj) in x[off..].iter_mut().zip(&y) {
                *xj = sub_mod(*xj, f.mul(yj, p), p);
            }
            trim(&mut x);
            if x.is_empty() {
                break;
            }
        }
        std::mem::swap(&mut x, &mut y);
    }
    let inv = Shoup::new(
        inv_mod(*x.last().expect("gcd of nonzero polynomials"), p),
        p,
    );
    for c in x.iter_mut() {
        *c = inv.mul(*c, p);
    }
    x
}

/// `true` when `gcd(a, b) = 1` is certain from a gcd modulo `2^61 - 1` (leading coefficients
/// not divisible by the prime, and the modular gcd constant).
pub(super) fn mod_gcd_is_one(a: &Poly, b: &Poly) -> bool {
    const P: u64 = (1 << 61) - 1;
    let (Some(x), Some(y)) = (reduce_poly(a, P), reduce_poly(b, P)) else {
        return false;
    };
    gcd_mod(x, y, P).len() == 1
}

/// The gcd over Z of two polynomials of positive degree, primitive with a positive leading
/// coefficient (the same polynomial as [`Poly::gcd_prs`]).
///
/// With `h = gcd(lc a, lc b)`, the integer polynomial `(h / lc g) g` is `h` times the monic gcd
/// modulo every prime dividing neither leading coefficient, except the finitely many unlucky
/// ones, where the modular gcd has a larger degree (never a smaller one). The images of
/// least degree seen are combined by Chinese remaindering until the symmetric lift stops
/// changing; its primitive part `G` then divides both `a` and `b` exactly (checked over Z)
/// or more primes are taken. A `G` that passes divides `gcd(a, b)` and has at least its
/// degree, so it is the gcd: the answer is certain whatever the primes.
pub(super) fn gcd_modular(a: &Poly, b: &Poly) -> Poly {
    let h = a.lead().gcd(b.lead());
    let mut best = usize::MAX;
    let mut acc: Vec<BigInt> = Vec::new();
    let mut modulus = BigInt::one();
    let mut last: Option<Vec<BigInt>> = None;
    let mut next = 0;
    loop {
        next += 1;
        let p = *primes_below_2_62(next).last().expect("a prime");
        let (Some(x), Some(y)) = (reduce_poly(a, p), reduce_poly(b, p)) else {
            continue;
        };
        let g = gcd_mod(x, y, p);
        let d = g.len() - 1;
        if d == 0 {
            return Poly::constant(BigInt::one());
        }
        if d > best {
            continue; // an unlucky prime
        }
        let hp = reduce(&h, p);
        let image: Vec<u64> = g.iter().map(|&c| mul_mod(c, hp, p)).collect();
        if d < best {
            // Every earlier image was unlucky: start again from this one.
            best = d;
            acc = image.iter().map(|&c| BigInt::from(c)).collect();
            modulus = BigInt::from(p);
            last = None;
        } else {
            let pb = BigInt::from(p);
            let inv = inv_mod(reduce(&modulus, p), p);
            for (x, &r) in acc.iter_mut().zip(&image) {
                let t = mul_mod((r + p - reduce(x, p)) % p, inv, p);
                if t != 0 {
                    *x += &modulus * t;
                }
            }
            modulus *= pb;
        }
        let half = &modulus >> 1usize;
        let lift: Vec<BigInt> = acc
            .iter()
            .map(|x| if *x > half { x - &modulus } else { x.clone() })
            .collect();
        if last.as_ref() == Some(&lift) {
            let cand = Poly::new(lift.clone()).normalized();
            if a.div_checked(&cand).is_some() && b.div_checked(&cand).is_some() {
                return cand;
            }
        }
        last = Some(lift);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn primes_are_prime() {
        let p = primes_below_2_62(3);
        assert!(p.iter().all(|&x| is_prime(x) && x < 1 << 62 && x > 1 << 61));
        assert!(!is_prime((1u64 << 62) - 1));
    }

    #[test]
    fn reduce_matches_mod_floor() {
        let p = primes_below_2_62(1)[0];
        for x in [
            BigInt::from(0),
            BigInt::from(-1),
            BigInt::from(7) << 200usize,
            -(BigInt::from(12345) << 130usize) + 99,
        ] {
            assert_eq!(BigInt::from(reduce(&x, p)), x.mod_floor(&BigInt::from(p)));
        }
        assert_eq!(reduce(&BigInt::from(p), p), 0);
        assert_eq!(reduce(&BigInt::from(-5), p), p - 5);
        for a in [1, 2, p - 1, p / 3, 12345] {
            assert_eq!(mul_mod(a, inv_mod(a, p), p), 1);
            assert_eq!(inv_mod(a, p), pow_mod(a, p - 2, p));
        }
        for (w, x) in [(p - 1, u64::MAX), (12345, p - 1), (p / 3, 1 << 63)] {
            assert_eq!(Shoup::new(w, p).mul(x, p), mul_mod(w, x % p, p));
        }
    }
}
