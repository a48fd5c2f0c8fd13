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

pub(crate) mod modular;
mod roots;

use modular::{gcd_modular, mod_gcd_is_one};
#[cfg(test)]
use roots::format_fixed;
pub use roots::Root;
use roots::{descartes_unit, vca};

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
        // From the shortest coefficient, each next one reduced modulo the running gcd first:
        // the binary gcd is quadratic in its longer operand, and the running gcd soon is
        // much shorter than the coefficients.
        let Some(start) = self
            .c
            .iter()
            .filter(|x| !x.is_zero())
            .min_by_key(|x| x.bits())
        else {
            return BigInt::zero();
        };
        let mut g = start.abs();
        for x in &self.c {
            if g.is_one() {
                break;
            }
            if !x.is_zero() {
                g = gcd_int(&g, &(x % &g));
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
        let da = self.degree().unwrap_or(0);
        assert!(self.is_zero() || da >= db, "div_exact: degree {da} < {db}");
        self.div_checked(b).expect("div_exact: not divisible")
    }

    /// `self / b` if `b` divides `self` over Z, else `None` (stops at the first coefficient
    /// that does not divide).
    pub fn div_checked(&self, b: &Poly) -> Option<Poly> {
        let db = b.degree().expect("nonzero divisor");
        let Some(da) = self.degree() else {
            return Some(Poly::zero());
        };
        if da < db {
            return None;
        }
        let mut r = self.c.clone();
        let mut q = vec![BigInt::zero(); da - db + 1];
        let lb = b.lead();
        for k in (0..=da - db).rev() {
            let (qk, rem) = r[k + db].div_rem(lb);
            if !rem.is_zero() {
                return None;
            }
            if !qk.is_zero() {
                for (j, bj) in b.c.iter().enumerate() {
                    r[k + j] -= &qk * bj;
                }
            }
            q[k] = qk;
        }
        r.iter().all(Zero::is_zero).then(|| Poly::new(q))
    }

    /// The gcd over Z, primitive with positive leading coefficient (0 if both are 0).
    ///
    /// By the modular method ([`modular`]), verified by exact division: the same polynomial
    /// as [`Poly::gcd_prs`], much faster when the pseudo-remainders' coefficients would grow.
    pub fn gcd(&self, other: &Poly) -> Poly {
        if let Some(g) = self.gcd_trivial(other) {
            return g;
        }
        gcd_modular(self, other)
    }

    /// The gcd over Z by the primitive pseudo-remainder sequence: the textbook algorithm,
    /// kept as the reference the modular [`Poly::gcd`] is tested against.
    pub fn gcd_prs(&self, other: &Poly) -> Poly {
        if let Some(g) = self.gcd_trivial(other) {
            return g;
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

    /// The gcd when a zero, a constant or a gcd modulo a prime decides it at once.
    fn gcd_trivial(&self, other: &Poly) -> Option<Poly> {
        if self.is_zero() {
            return Some(other.normalized());
        }
        if other.is_zero() {
            return Some(self.normalized());
        }
        if self.degree() == Some(0) || other.degree() == Some(0) || mod_gcd_is_one(self, other) {
            return Some(Poly::constant(BigInt::one()));
        }
        None
    }

    /// The square-free part `self / gcd(self, self')`, normalized.
    ///
    /// The advantages' repeated factors are mostly cyclotomic (from products of `1 - x^L`
    /// denominators), so those are divided out first: when what remains is square-free (a
    /// gcd modulo a prime decides it), the answer is the product of the distinct cyclotomic
    /// factors found and the rest, without the gcd over Z.
    pub fn square_free(&self) -> Poly {
        if self.degree().unwrap_or(0) == 0 {
            return self.normalized();
        }
        let d = self.derivative();
        if mod_gcd_is_one(self, &d) {
            return self.normalized();
        }
        if let Some(s) = self.square_free_cyclotomic() {
            return s;
        }
        let g = self.gcd(&d);
        if g.degree() == Some(0) {
            self.normalized()
        } else {
            self.div_exact(&g).normalized()
        }
    }

    /// [`Poly::square_free`] when every repeated factor is one of the cyclotomic polynomials
    /// `Phi_2 ..= Phi_CYCLOTOMIC_MAX` (`None` otherwise).
    fn square_free_cyclotomic(&self) -> Option<Poly> {
        let mut rest = self.clone();
        let mut found = Poly::constant(BigInt::one());
        for phi in cyclotomics() {
            let mut hit = false;
            while let Some(q) = rest.div_monic_small(phi) {
                rest = q;
                hit = true;
            }
            if hit {
                found = found.mul(&Poly::from_i64(phi));
            }
        }
        if found.degree() == Some(0) {
            return None;
        }
        let square_free = rest.degree() == Some(0) || mod_gcd_is_one(&rest, &rest.derivative());
        square_free.then(|| found.mul(&rest.normalized()).normalized())
    }

    /// `self / m` if the monic `m` (small coefficients, lowest degree first) divides `self`.
    fn div_monic_small(&self, m: &[i64]) -> Option<Poly> {
        let dm = m.len() - 1;
        let da = self.degree()?;
        if da < dm {
            return None;
        }
        let mut r = self.c.clone();
        let mut q = vec![BigInt::zero(); da - dm + 1];
        for k in (0..=da - dm).rev() {
            let qk = std::mem::take(&mut r[k + dm]);
            if !qk.is_zero() {
                for (j, &mj) in m[..dm].iter().enumerate() {
                    match mj {
                        0 => {}
                        1 => r[k + j] -= &qk,
                        -1 => r[k + j] += &qk,
                        _ => r[k + j] -= &qk * mj,
                    }
                }
            }
            q[k] = qk;
        }
        r[..dm].iter().all(Zero::is_zero).then(|| Poly::new(q))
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

/// Largest `n` of the cyclotomic factors [`Poly::square_free`] divides out directly.
const CYCLOTOMIC_MAX: usize = 12;

/// `Phi_2 ..= Phi_CYCLOTOMIC_MAX`, lowest degree first: `Phi_n` is `x^n - 1` divided by
/// every `Phi_d` for a proper divisor `d` of `n`.
fn cyclotomics() -> &'static [Vec<i64>] {
    static PHI: std::sync::OnceLock<Vec<Vec<i64>>> = std::sync::OnceLock::new();
    PHI.get_or_init(|| {
        let mut phi: Vec<Poly> = vec![Poly::zero(), Poly::from_i64(&[-1, 1])];
        for n in 2..=CYCLOTOMIC_MAX {
            let mut p = Poly::one_minus_x_pow(n).neg();
            for (d, f) in phi.iter().enumerate().skip(1) {
                if n % d == 0 {
                    p = p.div_exact(f);
                }
            }
            phi.push(p);
        }
        phi[2..]
            .iter()
            .map(|p| p.c.iter().map(|x| x.to_i64().expect("small")).collect())
            .collect()
    })
}

/// `gcd(a, b)` for `a > 0`, in machine words when both fit in 128 bits.
fn gcd_int(a: &BigInt, b: &BigInt) -> BigInt {
    if b.is_zero() {
        return a.clone();
    }
    match (a.to_u128(), b.abs().to_u128()) {
        (Some(mut x), Some(mut y)) => {
            // Binary gcd: both odd after the common power of two is set aside.
            let k = (x | y).trailing_zeros();
            x >>= x.trailing_zeros();
            while y != 0 {
                y >>= y.trailing_zeros();
                if x > y {
                    std::mem::swap(&mut x, &mut y);
                }
                y -= x;
            }
            BigInt::from(x << k)
        }
        _ => a.gcd(b),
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

#[cfg(test)]
mod tests;
