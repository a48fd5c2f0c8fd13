//! Integer polynomials and their real roots in `(0, 1)`, exactly.
//!
//! The parametric analysis ([`super::parametric`]) decides where an advantage
//! `r + gamma V(next) - V(s)`, a rational function of `gamma` with positive denominator on
//! `(0, 1)`, changes sign: at the roots of its numerator, an integer polynomial. This module
//! provides exactly what that needs and nothing more:
//!
//! - [`Poly`]: `BigInt` coefficients, lowest degree first, exact `+ - *`, pseudo-remainder,
//!   primitive gcd, square-free part, exact sign at a rational (homogeneous Horner, no gcds).
//! - [`Poly::roots_unit`]: isolation of every root in the open interval `(0, 1)` by
//!   Descartes' rule of signs with bisection (Vincent-Collins-Akritas) on dyadic intervals.
//! - [`Root`]: a real algebraic number as (square-free polynomial, isolating interval), with
//!   exact bisection refinement, exact comparison (two roots are equal iff they are a root of
//!   the gcd of their polynomials inside both intervals), and a correctly rounded decimal.
//!
//! Why not a crate: the maintained computer-algebra crates that isolate roots are whole CAS
//! kernels (or bind C libraries); this is the 1% of one that the analysis needs.
//!
//! # Complexity
//! For degree `d` and coefficients of `b` bits: sign at a rational of `k` bits O(d) products of
//! O(d (b + k)) bits; Taylor shift O(d^2) additions; isolation O(d^2) per node of the
//! bisection tree, whose depth is O(log(1 / root separation)), i.e. O(d (b + log d)) in the
//! worst case and a few dozen levels for the advantages of the tasks' MDPs; gcd by primitive
//! pseudo-remainder sequence O(d^3) big-integer operations, skipped when a gcd modulo the prime
//! 2^61 - 1 already has degree 0 (then the gcd over Z is 1).

use std::cmp::Ordering;
use std::fmt;

use num_bigint::{BigInt, Sign};
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

/// A polynomial with integer coefficients, lowest degree first, without trailing zeros (the
/// zero polynomial has no coefficients).
#[derive(Clone, PartialEq, Eq, Hash, Default)]
pub struct Poly {
    c: Vec<BigInt>,
}

impl fmt::Debug for Poly {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Poly{:?}", self.coeff_strings())
    }
}

impl Poly {
    /// The polynomial `sum_i c[i] x^i` (trailing zeros are dropped).
    pub fn new(mut c: Vec<BigInt>) -> Poly {
        while c.last().is_some_and(Zero::is_zero) {
            c.pop();
        }
        Poly { c }
    }

    /// From small coefficients, lowest degree first.
    pub fn from_i64(c: &[i64]) -> Poly {
        Poly::new(c.iter().map(|&x| BigInt::from(x)).collect())
    }

    /// The zero polynomial.
    pub fn zero() -> Poly {
        Poly { c: Vec::new() }
    }

    /// The constant `k`.
    pub fn constant(k: BigInt) -> Poly {
        Poly::new(vec![k])
    }

    /// `1 - x^n` (the denominator of a cycle of length `n`).
    pub fn one_minus_x_pow(n: usize) -> Poly {
        let mut c = vec![BigInt::zero(); n + 1];
        c[0] = BigInt::one();
        c[n] -= 1;
        Poly::new(c)
    }

    /// Coefficients, lowest degree first.
    pub fn coeffs(&self) -> &[BigInt] {
        &self.c
    }

    /// Coefficients as decimal strings, lowest degree first (the JSON form).
    pub fn coeff_strings(&self) -> Vec<String> {
        self.c.iter().map(|x| x.to_string()).collect()
    }

    /// `true` for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.c.is_empty()
    }

    /// The degree (`None` for zero).
    pub fn degree(&self) -> Option<usize> {
        self.c.len().checked_sub(1)
    }

    fn lead(&self) -> &BigInt {
        self.c.last().expect("nonzero polynomial")
    }

    /// `self + other`.
    pub fn add(&self, other: &Poly) -> Poly {
        let n = self.c.len().max(other.c.len());
        let z = BigInt::zero();
        Poly::new(
            (0..n)
                .map(|i| self.c.get(i).unwrap_or(&z) + other.c.get(i).unwrap_or(&z))
                .collect(),
        )
    }

    /// `self - other`.
    pub fn sub(&self, other: &Poly) -> Poly {
        let n = self.c.len().max(other.c.len());
        let z = BigInt::zero();
        Poly::new(
            (0..n)
                .map(|i| self.c.get(i).unwrap_or(&z) - other.c.get(i).unwrap_or(&z))
                .collect(),
        )
    }

    /// `self * other` (schoolbook; the degrees here are small).
    pub fn mul(&self, other: &Poly) -> Poly {
        if self.is_zero() || other.is_zero() {
            return Poly::zero();
        }
        let mut c = vec![BigInt::zero(); self.c.len() + other.c.len() - 1];
        for (i, a) in self.c.iter().enumerate() {
            if a.is_zero() {
                continue;
            }
            for (j, b) in other.c.iter().enumerate() {
                if !b.is_zero() {
                    c[i + j] += a * b;
                }
            }
        }
        Poly::new(c)
    }

    /// `k * self`.
    pub fn scale(&self, k: &BigInt) -> Poly {
        if k.is_zero() {
            return Poly::zero();
        }
        Poly {
            c: self.c.iter().map(|x| x * k).collect(),
        }
    }

    /// `x^k * self`.
    pub fn shift(&self, k: usize) -> Poly {
        if self.is_zero() {
            return Poly::zero();
        }
        let mut c = vec![BigInt::zero(); k];
        c.extend(self.c.iter().cloned());
        Poly { c }
    }

    /// `-self`.
    pub fn neg(&self) -> Poly {
        Poly {
            c: self.c.iter().map(|x| -x).collect(),
        }
    }

    /// The derivative.
    pub fn derivative(&self) -> Poly {
        Poly::new(
            self.c
                .iter()
                .enumerate()
                .skip(1)
                .map(|(i, x)| x * BigInt::from(i))
                .collect(),
        )
    }

    /// The gcd of the coefficients (positive; 0 for the zero polynomial).
    pub fn content(&self) -> BigInt {
        let mut g = BigInt::zero();
        for x in &self.c {
            g = g.gcd(x);
            if g.is_one() {
                break;
            }
        }
        g
    }

    /// `self / content`, the sign kept.
    pub fn primitive(&self) -> Poly {
        let g = self.content();
        if g.is_zero() || g.is_one() {
            return self.clone();
        }
        Poly {
            c: self.c.iter().map(|x| x / &g).collect(),
        }
    }

    /// Primitive with a positive leading coefficient (the canonical representative of the
    /// polynomial's roots).
    pub fn normalized(&self) -> Poly {
        let p = self.primitive();
        if !p.is_zero() && p.lead().is_negative() {
            p.neg()
        } else {
            p
        }
    }

    /// Sign of `self(x)` at a rational `x`, exactly: `q^d self(p/q) = sum c_i p^i q^(d-i)`.
    pub fn sign_at(&self, x: &BigRational) -> Ordering {
        let Some(d) = self.degree() else {
            return Ordering::Equal;
        };
        let (p, q) = (x.numer(), x.denom());
        let mut acc = self.c[d].clone();
        let mut qpow = q.clone();
        for i in (0..d).rev() {
            acc *= p;
            if !self.c[i].is_zero() {
                acc += &self.c[i] * &qpow;
            }
            if i > 0 {
                qpow *= q;
            }
        }
        // q > 0 (BigRational keeps the denominator positive), so q^d does not flip the sign.
        acc.sign_ord()
    }

    /// `self(x)` as a rational.
    pub fn eval(&self, x: &BigRational) -> BigRational {
        let mut acc = BigRational::zero();
        for c in self.c.iter().rev() {
            acc = acc * x + BigRational::from_integer(c.clone());
        }
        acc
    }

    /// Pseudo-remainder: `lc(b)^(deg a - deg b + 1) a = q b + r`, `deg r < deg b`.
    fn pseudo_rem(&self, b: &Poly) -> Poly {
        let db = b.degree().expect("nonzero divisor");
        let mut r = self.clone();
        let lb = b.lead().clone();
        while let Some(dr) = r.degree() {
            if dr < db {
                break;
            }
            let lr = r.lead().clone();
            // r = lb * r - lr x^(dr-db) b
            let mut c: Vec<BigInt> = r.c.iter().map(|x| x * &lb).collect();
            for (j, bj) in b.c.iter().enumerate() {
                c[j + dr - db] -= &lr * bj;
            }
            r = Poly::new(c);
        }
        r
    }

    /// Exact division `self / b` (panics if `b` does not divide `self` over Z).
    pub fn div_exact(&self, b: &Poly) -> Poly {
        let db = b.degree().expect("nonzero divisor");
        let Some(da) = self.degree() else {
            return Poly::zero();
        };
        assert!(da >= db, "div_exact: degree {da} < {db}");
        let mut r = self.c.clone();
        let mut q = vec![BigInt::zero(); da - db + 1];
        let lb = b.lead();
        for k in (0..=da - db).rev() {
            let (qk, rem) = r[k + db].div_rem(lb);
            assert!(rem.is_zero(), "div_exact: not divisible");
            for (j, bj) in b.c.iter().enumerate() {
                r[k + j] -= &qk * bj;
            }
            q[k] = qk;
        }
        assert!(r.iter().all(Zero::is_zero), "div_exact: nonzero remainder");
        Poly::new(q)
    }

    /// The gcd over Z, primitive with positive leading coefficient (0 if both are 0).
    pub fn gcd(&self, other: &Poly) -> Poly {
        if self.is_zero() {
            return other.normalized();
        }
        if other.is_zero() {
            return self.normalized();
        }
        if self.degree() == Some(0) || other.degree() == Some(0) {
            return Poly::constant(BigInt::one());
        }
        if mod_gcd_is_one(self, other) {
            return Poly::constant(BigInt::one());
        }
        let (mut a, mut b) = if self.degree() >= other.degree() {
            (self.primitive(), other.primitive())
        } else {
            (other.primitive(), self.primitive())
        };
        while !b.is_zero() {
            let r = a.pseudo_rem(&b).primitive();
            a = b;
            b = r;
        }
        a.normalized()
    }

    /// The square-free part `self / gcd(self, self')`, normalized.
    pub fn square_free(&self) -> Poly {
        if self.degree().unwrap_or(0) == 0 {
            return self.normalized();
        }
        let g = self.gcd(&self.derivative());
        if g.degree() == Some(0) {
            self.normalized()
        } else {
            self.div_exact(&g).normalized()
        }
    }

    /// Every root in the open interval `(0, 1)`, each isolated, in increasing order.
    ///
    /// Returns the roots of the square-free part; multiplicities are not reported. The zero
    /// polynomial has no isolated roots (callers treat it as identically zero).
    ///
    /// # Complexity
    /// See the module docs.
    pub fn roots_unit(&self) -> Vec<Root> {
        if self.degree().unwrap_or(0) == 0 {
            return Vec::new();
        }
        // No sign variation: no root in (0, 1), even counted with multiplicity.
        if descartes_unit(&self.c) == 0 {
            return Vec::new();
        }
        // Roots at 0 and 1 are outside the open interval; dividing them out first keeps every
        // isolating interval's ends off the polynomial's roots, and makes the square-free
        // test cheap more often (the factor 1 - x recurs in advantages).
        let mut p = self.clone();
        while p.c[0].is_zero() {
            p = Poly::new(p.c[1..].to_vec());
        }
        let x_minus_1 = Poly::from_i64(&[-1, 1]);
        while p.degree().unwrap_or(0) > 0 && p.c.iter().sum::<BigInt>().is_zero() {
            p = p.div_exact(&x_minus_1);
        }
        if p.degree().unwrap_or(0) == 0 {
            return Vec::new();
        }
        let p = p.square_free();
        let mut out = Vec::new();
        let mut current = p.clone();
        vca(&mut current, p, BigInt::zero(), 0, &mut out);
        out
    }
}

trait SignOrd {
    fn sign_ord(&self) -> Ordering;
}
impl SignOrd for BigInt {
    fn sign_ord(&self) -> Ordering {
        match self.sign() {
            Sign::Minus => Ordering::Less,
            Sign::NoSign => Ordering::Equal,
            Sign::Plus => Ordering::Greater,
        }
    }
}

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
            let t = c[j + 1].clone();
            c[j] += t;
        }
    }
}

/// Descartes' bound on the roots in `(0, 1)` of `q`: variations of `(x+1)^d q(1/(x+1))`.
fn descartes_unit(q: &[BigInt]) -> usize {
    let mut t: Vec<BigInt> = q.iter().rev().cloned().collect();
    taylor_shift_1(&mut t);
    variations(&t)
}

/// Dyadic `num / 2^k`.
fn dyadic(num: &BigInt, k: u32) -> BigRational {
    BigRational::new(num.clone(), BigInt::one() << k as usize)
}

/// Isolates the roots of `q`, where `q(x)` is proportional to `current(a + x / 2^k)` with
/// `a = c / 2^k`, on the node interval `(c/2^k, (c+1)/2^k)`. A root found exactly at a
/// midpoint is recorded as a rational and divided out of `current` (and of both halves), so
/// that no later isolating interval has an end on a root.
fn vca(current: &mut Poly, q: Poly, c: BigInt, k: u32, out: &mut Vec<Root>) {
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

/// `true` when `gcd(a, b) = 1` is certain from a gcd modulo `2^61 - 1` (leading coefficients
/// not divisible by the prime, and the modular gcd constant).
fn mod_gcd_is_one(a: &Poly, b: &Poly) -> bool {
    const P: u64 = (1 << 61) - 1;
    let red = |p: &Poly| -> Option<Vec<u64>> {
        let pb = BigInt::from(P);
        let v: Vec<u64> =
            p.c.iter()
                .map(|x| x.mod_floor(&pb).to_u64().expect("reduced"))
                .collect();
        (*v.last()? != 0).then_some(v)
    };
    let (Some(mut x), Some(mut y)) = (red(a), red(b)) else {
        return false;
    };
    let mul = |a: u64, b: u64| ((a as u128 * b as u128) % P as u128) as u64;
    let inv = |a: u64| {
        let (mut r, mut base, mut e) = (1u64, a, P - 2);
        while e > 0 {
            if e & 1 == 1 {
                r = mul(r, base);
            }
            base = mul(base, base);
            e >>= 1;
        }
        r
    };
    let trim = |v: &mut Vec<u64>| {
        while v.last() == Some(&0) {
            v.pop();
        }
    };
    if x.len() < y.len() {
        std::mem::swap(&mut x, &mut y);
    }
    while !y.is_empty() {
        // x mod y over F_P.
        let ly = inv(*y.last().expect("nonempty"));
        while x.len() >= y.len() {
            let f = mul(*x.last().expect("nonempty"), ly);
            let off = x.len() - y.len();
            for (j, &yj) in y.iter().enumerate() {
                x[off + j] = (x[off + j] + P - mul(f, yj)) % P;
            }
            trim(&mut x);
            if x.is_empty() {
                break;
            }
        }
        std::mem::swap(&mut x, &mut y);
    }
    x.len() == 1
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
fn format_fixed(n: &BigInt, digits: u32) -> String {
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

    fn q(n: i64, d: i64) -> BigRational {
        BigRational::new(n.into(), d.into())
    }

    #[test]
    fn golden_root_and_decimal() {
        let p = Poly::from_i64(&[-1, 1, 1]);
        let mut r = p.roots_unit();
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].decimal(12), "0.618033988750");
        assert_eq!(r[0].cmp_rational(&q(618, 1000)), Ordering::Greater);
        assert_eq!(r[0].cmp_rational(&q(619, 1000)), Ordering::Less);
    }

    #[test]
    fn rational_and_repeated_roots() {
        // (2x - 1)^2 (3x - 1) (x - 1) x: roots 1/3, 1/2 in (0, 1).
        let p = Poly::from_i64(&[-1, 2])
            .mul(&Poly::from_i64(&[-1, 2]))
            .mul(&Poly::from_i64(&[-1, 3]))
            .mul(&Poly::from_i64(&[-1, 1]))
            .mul(&Poly::from_i64(&[0, 1]));
        let mut r = p.roots_unit();
        assert_eq!(r.len(), 2);
        assert_eq!(r[0].cmp_rational(&q(1, 3)), Ordering::Equal);
        assert_eq!(r[1].as_rational(), Some(&q(1, 2)));
        assert_eq!(r[0].decimal(3), "0.333");
        let (a, b) = r.split_at_mut(1);
        assert_eq!(a[0].cmp(&mut b[0]), Ordering::Less);
    }

    #[test]
    fn equal_roots_of_different_polys() {
        let g = Poly::from_i64(&[-1, 1, 1]);
        let a = g.mul(&Poly::from_i64(&[-1, 5]));
        let b = g.mul(&Poly::from_i64(&[-7, 8]));
        let ra = a.roots_unit();
        let rb = b.roots_unit();
        let mut x = ra.into_iter().find(|r| r.to_f64() > 0.6).unwrap();
        let mut y = rb.into_iter().find(|r| r.to_f64() < 0.7).unwrap();
        assert_eq!(x.cmp(&mut y), Ordering::Equal);
        assert!(x.is_root_of(&g));
    }

    #[test]
    fn gcd_and_square_free() {
        let a = Poly::from_i64(&[-1, 1, 1]).mul(&Poly::from_i64(&[2, 3]));
        let b = Poly::from_i64(&[-1, 1, 1]).mul(&Poly::from_i64(&[5, -1, 4]));
        assert_eq!(a.gcd(&b), Poly::from_i64(&[-1, 1, 1]));
        let sq = a.mul(&a).scale(&BigInt::from(-6));
        assert_eq!(sq.square_free(), a.normalized());
        assert_eq!(format_fixed(&BigInt::from(5), 3), "0.005");
        assert_eq!(format_fixed(&BigInt::from(-12345), 2), "-123.45");
    }
}
