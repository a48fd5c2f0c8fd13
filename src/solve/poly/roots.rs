//! Real roots of a [`Poly`] in `(0, 1)`, exactly: isolation by Descartes' rule of signs with
//! bisection (Vincent-Collins-Akritas) on dyadic intervals, and [`Root`], a real algebraic
//! number as (square-free polynomial, isolating interval) with exact refinement, comparison
//! and a correctly rounded decimal. Complexity: see [`super`].

use std::cmp::Ordering;

use num_bigint::{BigInt, Sign};
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

use super::Poly;

/// Sign variations of the nonzero coefficients.
fn variations(c: &[BigInt]) -> usize {
    let mut v = 0;
    let mut last = Sign::NoSign;
    for x in c {
        let s = x.sign();
        if s == Sign::NoSign {
            continue;
        }
        if last != Sign::NoSign && s != last {
            v += 1;
        }
        last = s;
    }
    v
}

/// `p(x + 1)`, in place (O(d^2) additions).
fn taylor_shift_1(c: &mut [BigInt]) {
    let n = c.len();
    for i in 0..n {
        for j in (i..n - 1).rev() {
            let (lo, hi) = c.split_at_mut(j + 1);
            lo[j] += &hi[0];
        }
    }
}

/// Descartes' bound on the roots in `(0, 1)` of `q`: variations of `(x+1)^d q(1/(x+1))`.
pub(super) fn descartes_unit(q: &[BigInt]) -> usize {
    if let Some(v) = descartes_unit_words(q) {
        return v;
    }
    let mut t: Vec<BigInt> = q.iter().rev().cloned().collect();
    taylor_shift_1(&mut t);
    variations(&t)
}

/// Coefficients up to which [`descartes_unit_words`] works in a buffer on the stack.
const WORDS: usize = 48;

/// [`descartes_unit`] in `i128` words, or `None` when a coefficient or a partial sum of the
/// shift does not fit (then the `BigInt` path answers). Most advantage polynomials, and the
/// first nodes of their bisection, have small coefficients: this is the same count with no
/// allocation, and its every addition is checked, so the answer is the exact one.
fn descartes_unit_words(q: &[BigInt]) -> Option<usize> {
    let n = q.len();
    if n > WORDS {
        return None;
    }
    let mut buf = [0i128; WORDS];
    let t = &mut buf[..n];
    for (w, c) in t.iter_mut().zip(q.iter().rev()) {
        *w = c.to_i128()?;
    }
    for i in 0..n {
        for j in (i..n - 1).rev() {
            t[j] = t[j].checked_add(t[j + 1])?;
        }
    }
    let mut v = 0;
    let mut last = 0i128;
    for &x in t.iter() {
        if x == 0 {
            continue;
        }
        if last != 0 && (x < 0) != (last < 0) {
            v += 1;
        }
        last = x;
    }
    Some(v)
}

/// Dyadic `num / 2^k`.
fn dyadic(num: &BigInt, k: u32) -> BigRational {
    BigRational::new(num.clone(), BigInt::one() << k as usize)
}

/// Isolates the roots of `q`, where `q(x)` is proportional to `current(a + x / 2^k)` with
/// `a = c / 2^k`, on the node interval `(c/2^k, (c+1)/2^k)`. A root found exactly at a
/// midpoint is recorded as a rational and divided out of `current` (and of both halves), so
/// that no later isolating interval has an end on a root.
pub(super) fn vca(current: &mut Poly, q: Poly, c: BigInt, k: u32, out: &mut Vec<Root>) {
    if q.degree().unwrap_or(0) == 0 {
        return;
    }
    match descartes_unit(&q.c) {
        0 => return,
        1 => {
            let (lo, hi) = (dyadic(&c, k), dyadic(&(&c + 1), k));
            let sign_lo = current.sign_at(&lo);
            debug_assert!(sign_lo != Ordering::Equal);
            out.push(Root {
                poly: current.clone(),
                approx: (approx(&lo), approx(&hi)),
                lo,
                hi,
                sign_lo,
            });
            return;
        }
        _ => {}
    }
    let d = q.degree().expect("nonconstant");
    // Left half: 2^d q(x / 2); right half: left(x + 1).
    let left: Vec<BigInt> = q.c.iter().enumerate().map(|(i, x)| x << (d - i)).collect();
    let mut right = left.clone();
    taylor_shift_1(&mut right);
    let (mut left, mut right) = (Poly::new(left), Poly::new(right));
    let c2 = &c << 1usize;
    let k2 = k + 1;
    if right.c[0].is_zero() {
        // The midpoint (2c + 1) / 2^(k+1) is a root.
        let mid_num = &c2 + 1;
        let m = dyadic(&mid_num, k2);
        left = left.div_exact(&Poly::from_i64(&[-1, 1]));
        right = Poly::new(right.c[1..].to_vec());
        let lin = Poly::new(vec![-mid_num.clone(), BigInt::one() << k2 as usize]);
        // Deflate first, so that the left half's roots get a polynomial nonzero at m.
        *current = current.div_exact(&lin);
        vca(current, left, c2.clone(), k2, out);
        out.push(Root {
            poly: lin,
            approx: (approx(&m), approx(&m)),
            lo: m.clone(),
            hi: m,
            sign_lo: Ordering::Equal,
        });
        vca(current, right, mid_num, k2, out);
    } else {
        vca(current, left, c2.clone(), k2, out);
        vca(current, right, c2 + 1, k2, out);
    }
}

/// A real algebraic number in `(0, 1)`: the unique root of `poly` in the open interval
/// `(lo, hi)`, or the rational `lo` when `lo == hi`.
///
/// Invariant for `lo < hi`: `poly` is square-free, nonzero at `lo` and `hi` with opposite
/// signs, and has exactly one root in between.
#[derive(Clone, Debug)]
pub struct Root {
    poly: Poly,
    lo: BigRational,
    hi: BigRational,
    sign_lo: Ordering,
    /// `lo` and `hi` rounded to nearest, for comparisons decided without big integers.
    approx: (f64, f64),
}

impl PartialEq for Root {
    fn eq(&self, o: &Root) -> bool {
        (&self.poly, &self.lo, &self.hi) == (&o.poly, &o.lo, &o.hi)
    }
}
impl Eq for Root {}

/// Rounding slack of [`Root::approx`]: two values in `[0, 1]` whose roundings differ by more
/// than this are ordered as their roundings are (each rounding errs by at most 2^-53).
const APPROX_SLACK: f64 = 1e-14;

fn approx(x: &BigRational) -> f64 {
    x.to_f64().unwrap_or(f64::NAN)
}

/// The midpoint of two rationals, cheaply when both are dyadic (the usual case here).
fn midpoint(a: &BigRational, b: &BigRational) -> BigRational {
    let dyadic_exp = |d: &BigInt| {
        let tz = d.trailing_zeros().unwrap_or(0);
        (d.bits() == tz + 1).then_some(tz)
    };
    if let (Some(ka), Some(kb)) = (dyadic_exp(a.denom()), dyadic_exp(b.denom())) {
        let k = ka.max(kb);
        let n: BigInt = (a.numer() << (k - ka) as usize) + (b.numer() << (k - kb) as usize);
        let mut e = k + 1;
        let tz = n.trailing_zeros().unwrap_or(0).min(e);
        e -= tz;
        return BigRational::new_raw(n >> tz as usize, BigInt::one() << e as usize);
    }
    (a + b) / BigRational::from_integer(2.into())
}

impl Root {
    /// The rational `x` as a root (of `den x - num`).
    pub fn rational(x: BigRational) -> Root {
        Root {
            poly: Poly::new(vec![-x.numer().clone(), x.denom().clone()]),
            approx: (approx(&x), approx(&x)),
            lo: x.clone(),
            hi: x,
            sign_lo: Ordering::Equal,
        }
    }

    /// The root of `poly` (square-free, a divisor of a polynomial isolated on `(lo, hi)`) in
    /// the open interval `(lo, hi)`: the caller guarantees it is the only one there.
    pub(crate) fn with_poly(poly: Poly, lo: BigRational, hi: BigRational) -> Root {
        let sign_lo = poly.sign_at(&lo);
        debug_assert!(sign_lo != Ordering::Equal && poly.sign_at(&hi) != sign_lo);
        Root {
            poly,
            approx: (approx(&lo), approx(&hi)),
            lo,
            hi,
            sign_lo,
        }
    }

    /// The same number as a root of `gcd(self.poly, other)`, where `other` is known to vanish
    /// here too (a smaller polynomial when the two differ).
    pub fn shrink_to_gcd(&self, other: &Poly) -> Root {
        if let Some(x) = self.as_rational() {
            return Root::rational(x.clone());
        }
        let g = self.poly.gcd(other);
        if g.degree() >= self.poly.degree() || g.degree().unwrap_or(0) == 0 {
            return self.clone();
        }
        Root::with_poly(g, self.lo.clone(), self.hi.clone())
    }

    /// A square-free integer polynomial with this root, normalized.
    pub fn poly(&self) -> &Poly {
        &self.poly
    }

    /// Lower end of the isolating interval.
    pub fn lo(&self) -> &BigRational {
        &self.lo
    }

    /// Upper end of the isolating interval.
    pub fn hi(&self) -> &BigRational {
        &self.hi
    }

    /// The exact value if it is rational and has been found (`lo == hi`).
    pub fn as_rational(&self) -> Option<&BigRational> {
        (self.lo == self.hi).then_some(&self.lo)
    }

    /// Halves the isolating interval (exact sign of `poly` at the midpoint).
    pub fn bisect(&mut self) {
        if self.lo == self.hi {
            return;
        }
        let m = midpoint(&self.lo, &self.hi);
        self.split_at(m);
    }

    /// Narrows the interval to the side of `m` (inside it) that holds the root.
    fn split_at(&mut self, m: BigRational) {
        match self.poly.sign_at(&m) {
            Ordering::Equal => {
                self.lo = m.clone();
                self.hi = m;
                self.sign_lo = Ordering::Equal;
            }
            s if s == self.sign_lo => self.lo = m,
            _ => self.hi = m,
        }
        self.approx = (approx(&self.lo), approx(&self.hi));
    }

    /// [`Root::cmp_rational`] with `xf`, the rounding of `x`, deciding most cases in `f64`.
    pub fn cmp_rational_approx(&self, x: &BigRational, xf: f64) -> Ordering {
        if xf < self.approx.0 - APPROX_SLACK {
            return Ordering::Greater;
        }
        if xf > self.approx.1 + APPROX_SLACK {
            return Ordering::Less;
        }
        self.cmp_rational(x)
    }

    /// The order of two roots if their `f64` roundings decide it.
    pub fn cmp_approx(&self, o: &Root) -> Option<Ordering> {
        if self.approx.1 + APPROX_SLACK < o.approx.0 {
            Some(Ordering::Less)
        } else if o.approx.1 + APPROX_SLACK < self.approx.0 {
            Some(Ordering::Greater)
        } else {
            None
        }
    }

    /// Bisects until `hi - lo <= width`.
    pub fn refine_to(&mut self, width: &BigRational) {
        while &self.hi - &self.lo > *width {
            self.bisect();
        }
    }

    /// Narrows the interval to width at most `2^-bits`.
    ///
    /// A root found in `f64` (bisection on the rounded coefficients) proposes a bracket of
    /// that width, accepted only if the exact signs at its ends prove it (two exact sign
    /// evaluations instead of `bits`); otherwise exact bisection does the work.
    pub fn refine_bits(&mut self, bits: u32) {
        let w = BigRational::new(BigInt::one(), BigInt::one() << bits as usize);
        if &self.hi - &self.lo > w && bits < 1000 {
            self.try_float_bracket(bits);
        }
        self.refine_to(&w);
    }

    fn try_float_bracket(&mut self, bits: u32) {
        let c: Vec<f64> = self
            .poly
            .c
            .iter()
            .map(|x| x.to_f64().unwrap_or(f64::NAN))
            .collect();
        if c.iter().any(|x| !x.is_finite()) {
            return;
        }
        let f = |x: f64| c.iter().rev().fold(0.0, |acc, &ci| acc * x + ci);
        let (mut a, mut b) = self.approx;
        let fa_neg = f(a) < 0.0;
        for _ in 0..60 {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            if (f(m) < 0.0) == fa_neg {
                a = m;
            } else {
                b = m;
            }
        }
        let guess = 0.5 * (a + b);
        if !guess.is_finite() {
            return;
        }
        // Bracket [k - 1, k + 1] * 2^-(bits+1) around the guess, as exact dyadics.
        let scale = (bits + 1) as i32;
        let k = (guess * 2f64.powi(scale)).floor();
        if !k.is_finite() || k.abs() > 2f64.powi(52) {
            return;
        }
        let k = BigInt::from(k as i64);
        let den = BigInt::one() << (bits + 1) as usize;
        let lo = BigRational::new(&k - 1, den.clone());
        let hi = BigRational::new(&k + 1, den);
        if lo <= self.lo || hi >= self.hi {
            return;
        }
        let (sl, sh) = (self.poly.sign_at(&lo), self.poly.sign_at(&hi));
        if sl == Ordering::Equal {
            self.split_at(lo);
        } else if sh == Ordering::Equal {
            self.split_at(hi);
        } else if sl == self.sign_lo && sh != self.sign_lo {
            self.lo = lo;
            self.hi = hi;
            self.approx = (approx(&self.lo), approx(&self.hi));
        }
    }

    /// Exact comparison with a rational.
    pub fn cmp_rational(&self, x: &BigRational) -> Ordering {
        if x <= &self.lo {
            return if self.lo == self.hi && x == &self.lo {
                Ordering::Equal
            } else {
                Ordering::Greater
            };
        }
        if x >= &self.hi {
            return Ordering::Less;
        }
        // lo < x < hi: the sign at x tells the side.
        match self.poly.sign_at(x) {
            Ordering::Equal => Ordering::Equal,
            s if s == self.sign_lo => Ordering::Greater, // x is left of the root
            _ => Ordering::Less,
        }
    }

    /// `true` iff this number is a root of `p`.
    pub fn is_root_of(&self, p: &Poly) -> bool {
        if p.is_zero() {
            return true;
        }
        if let Some(x) = self.as_rational() {
            return p.sign_at(x) == Ordering::Equal;
        }
        let g = self.poly.gcd(p);
        // g divides the square-free poly, so it has at most this one root in (lo, hi) and is
        // nonzero at both ends.
        g.degree().unwrap_or(0) > 0 && g.sign_at(&self.lo) != g.sign_at(&self.hi)
    }

    /// Exact comparison of two algebraic numbers (refines both as needed).
    pub fn cmp(&mut self, other: &mut Root) -> Ordering {
        if let Some(x) = self.as_rational().cloned() {
            return other.cmp_rational(&x).reverse();
        }
        if let Some(y) = other.as_rational().cloned() {
            return self.cmp_rational(&y);
        }
        if let Some(o) = self.cmp_approx(other) {
            return o;
        }
        let mut gcd: Option<Poly> = None;
        loop {
            if self.hi <= other.lo {
                return Ordering::Less;
            }
            if other.hi <= self.lo {
                return Ordering::Greater;
            }
            let g = gcd.get_or_insert_with(|| {
                if self.poly == other.poly {
                    self.poly.clone()
                } else {
                    self.poly.gcd(&other.poly)
                }
            });
            if g.degree().unwrap_or(0) > 0 {
                // Both intervals overlap in (klo, khi); each end is an end of one of the two
                // intervals, where that interval's poly (a multiple of g) is nonzero.
                let klo = if self.lo > other.lo {
                    &self.lo
                } else {
                    &other.lo
                };
                let khi = if self.hi < other.hi {
                    &self.hi
                } else {
                    &other.hi
                };
                let (sa, sb) = (g.sign_at(klo), g.sign_at(khi));
                if sa != Ordering::Equal && sb != Ordering::Equal && sa != sb {
                    // g's roots in either interval are that interval's only root, so a
                    // root of g in the overlap is both numbers.
                    return Ordering::Equal;
                }
            }
            if &self.hi - &self.lo >= &other.hi - &other.lo {
                self.bisect();
            } else {
                other.bisect();
            }
            if let Some(x) = self.as_rational().cloned() {
                return other.cmp_rational(&x).reverse();
            }
            if let Some(y) = other.as_rational().cloned() {
                return self.cmp_rational(&y);
            }
        }
    }

    /// A `f64` approximation (the interval's midpoint).
    pub fn to_f64(&self) -> f64 {
        ((&self.lo + &self.hi) / BigRational::from_integer(2.into()))
            .to_f64()
            .unwrap_or(f64::NAN)
    }

    /// The value correctly rounded to `digits` decimal places (ties away from zero cannot
    /// arise for an irrational root; a rational root on a tie is found exactly and rounded
    /// half up), e.g. `0.618033988750` for the golden threshold at 12 digits.
    pub fn decimal(&mut self, digits: u32) -> String {
        let scale = BigRational::from_integer(num_traits::pow(BigInt::from(10), digits as usize));
        let half = BigRational::new(BigInt::one(), BigInt::from(2));
        let round = |x: &BigRational| (x * &scale + &half).floor().to_integer();
        let unit = scale.recip();
        self.refine_to(&unit);
        loop {
            let a = round(&self.lo);
            if self.lo == self.hi {
                return format_fixed(&a, digits);
            }
            // The root is in (lo, hi) and lo rounds to a, so the root does too unless it lies
            // at or beyond the next rounding boundary.
            let upper = (BigRational::from_integer(a.clone()) + &half) / &scale;
            if self.hi <= upper {
                return format_fixed(&a, digits);
            }
            match self.cmp_rational(&upper) {
                Ordering::Equal => return format_fixed(&(a + 1), digits),
                Ordering::Less => self.hi = upper,
                Ordering::Greater => {
                    self.sign_lo = self.poly.sign_at(&upper);
                    self.lo = upper;
                }
            }
            self.approx = (approx(&self.lo), approx(&self.hi));
        }
    }
}

/// `n / 10^digits` as a fixed-point decimal string.
pub(super) fn format_fixed(n: &BigInt, digits: u32) -> String {
    let neg = n.is_negative();
    let s = n.abs().to_string();
    let d = digits as usize;
    let s = if s.len() <= d {
        format!("{}{}", "0".repeat(d + 1 - s.len()), s)
    } else {
        s
    };
    let (int, frac) = s.split_at(s.len() - d);
    let sign = if neg { "-" } else { "" };
    if d == 0 {
        format!("{sign}{int}")
    } else {
        format!("{sign}{int}.{frac}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bigint_count(q: &[BigInt]) -> usize {
        let mut t: Vec<BigInt> = q.iter().rev().cloned().collect();
        taylor_shift_1(&mut t);
        variations(&t)
    }

    #[test]
    fn word_descartes_counts_match_bigint_or_decline() {
        // A fixed pseudo-random walk over degrees and coefficient sizes, past i64's edge
        // (where the shift's sums overflow i128 and the words must decline).
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = || {
            x = x.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            x
        };
        let (mut answered, mut declined) = (0, 0);
        for round in 0..2000 {
            let n = 2 + (next() % 40) as usize;
            // Bits of a coefficient; past 63 a word's bits shifted up.
            let bits = [3, 12, 40, 63, 110][round % 5];
            let q: Vec<BigInt> = (0..n)
                .map(|_| {
                    let m = (next() >> (64 - bits.min(63))) as i64;
                    let m = BigInt::from(if next() % 2 == 0 { m } else { -m });
                    m << (bits - bits.min(63))
                })
                .collect();
            match descartes_unit_words(&q) {
                Some(v) => {
                    assert_eq!(v, bigint_count(&q), "{q:?}");
                    answered += 1;
                }
                None => declined += 1,
            }
        }
        assert!(answered > 0 && declined > 0, "{answered} {declined}");
        let huge = vec![BigInt::one() << 130usize, BigInt::from(-1)];
        assert_eq!(descartes_unit_words(&huge), None);
        assert_eq!(descartes_unit(&huge), bigint_count(&huge));
    }
}
