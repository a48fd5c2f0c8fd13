//! From a critical direction `(p : q)` of a reward row back to the `d_off` where the row's
//! equilibrium reward has that direction, in closed form and as a rigorous decimal enclosure;
//! and the exact side of a given `d_off` relative to one.
//!
//! With `p = f(1/2)` and `q = f(d_off)`, `k = q / p` is a strictly monotone function of
//! `d_off` on (0, 1/2) for the two rows whose direction moves:
//! - `log D`: `p = -log 2`, `q = log d`: `k = -log2 d` in (1, inf), `d = 2^(-k)`;
//! - `-log(1-D)` (and DAC, whose absorbing state pays `p`): `p = log 2`, `q = -log(1 - d)`:
//!   `k = -log2(1 - d)` in (0, 1), `d = 1 - 2^(-k)`.
//!
//! Every comparison is certified with [`ln_bounds`] (rigorous bounds of `ln` on a 2^-100 grid,
//! with every intermediate rounded outward so the numbers stay small; the same series as
//! [`crate::rewards::ln_enclosure`]); a rational `d` equals `d(k)` only when `k` is an
//! integer, which is decided exactly.
//!
//! # Complexity
//! A handful of `ln` enclosures per threshold (O(1) series terms of rational arithmetic on
//! numbers of O(bits(k)) digits).

use std::cmp::Ordering;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

use crate::rational::to_f64;

/// How a row's direction `k = q / p` depends on `d_off`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Curve {
    /// `k = -log2 d` (the `log D` row), decreasing in `d`.
    LogD,
    /// `k = -log2(1 - d)` (`-log(1-D)` and DAC), increasing in `d`.
    LogOneMinusD,
}

/// Significant digits of the enclosure's ends.
const DIGITS: i32 = 17;

impl Curve {
    /// Whether `d_off` grows with `k`.
    pub fn increasing(self) -> bool {
        self == Curve::LogOneMinusD
    }

    /// `d(k)` in closed form, `k` exact.
    pub fn closed_form(self, k: &BigRational) -> String {
        let pow = format!("2^(-{})", crate::rational::format(k));
        match self {
            Curve::LogD => pow,
            Curve::LogOneMinusD => format!("1 - {pow}"),
        }
    }

    /// `d(k)` exactly when it is rational (`k` an integer), else `None`.
    fn exact(self, k: &BigRational) -> Option<BigRational> {
        if !k.is_integer() || k.is_negative() {
            return None;
        }
        let n = k.to_integer().to_usize()?;
        if n > 4096 {
            return None;
        }
        let t = BigRational::new(BigInt::one(), BigInt::one() << n);
        Some(match self {
            Curve::LogD => t,
            Curve::LogOneMinusD => BigRational::one() - t,
        })
    }

    /// Rigorous bounds of `k(x) = q(x)/p` at a rational `x` in (0, 1/2).
    fn k_bounds(self, x: &BigRational) -> (BigRational, BigRational) {
        let arg = match self {
            Curve::LogD => x.clone(),
            Curve::LogOneMinusD => BigRational::one() - x,
        };
        // ln(arg) < 0: k = -ln(arg) / ln 2, both factors positive.
        let (lo, hi) = ln_bounds(&arg);
        static LN2: std::sync::OnceLock<(BigRational, BigRational)> = std::sync::OnceLock::new();
        let (l2lo, l2hi) = LN2.get_or_init(|| ln_bounds(&BigRational::from_integer(2.into())));
        (-hi / l2hi, -lo / l2lo)
    }

    /// How `x` compares with `d(k)`, certified; `None` if 80-bit enclosures cannot tell.
    pub fn compare(self, x: &BigRational, k: &BigRational) -> Option<Ordering> {
        if let Some(d) = self.exact(k) {
            return Some(x.cmp(&d));
        }
        let (lo, hi) = self.k_bounds(x);
        // k(x) vs k, then through the monotonicity of d(k).
        let kx = if &hi < k {
            Ordering::Less
        } else if &lo > k {
            Ordering::Greater
        } else {
            return None;
        };
        Some(if self.increasing() { kx } else { kx.reverse() })
    }

    /// `d(k)` as f64.
    pub fn approx(self, k: &BigRational) -> f64 {
        let t = (-to_f64(k)).exp2();
        match self {
            Curve::LogD => t,
            Curve::LogOneMinusD => -(-to_f64(k) * std::f64::consts::LN_2).exp_m1(),
        }
    }

    /// A rigorous enclosure `lo < d(k) < hi` (or `lo = hi` when `d(k)` is rational), as
    /// decimals with 17 significant digits.
    pub fn enclosure(self, k: &BigRational) -> (BigRational, BigRational) {
        if let Some(d) = self.exact(k) {
            return (d.clone(), d);
        }
        let x = self.approx(k);
        let mut rel = 1e-14;
        loop {
            let lo = decimal_below(x * (1.0 - rel));
            let hi = decimal_above(x * (1.0 + rel));
            if self.compare(&lo, k) == Some(Ordering::Less)
                && self.compare(&hi, k) == Some(Ordering::Greater)
            {
                return (lo, hi);
            }
            rel *= 1e3;
            assert!(rel < 1e-2, "an 80-bit ln enclosure separates d(k) at 1e-5");
        }
    }
}

fn decimal(x: f64, up: bool) -> BigRational {
    // x = m 10^e with DIGITS significant digits, rounded outward.
    let e = x.abs().log10().floor() as i32 - (DIGITS - 1);
    let scale = 10f64.powi(-e);
    let m = if up {
        (x * scale).ceil()
    } else {
        (x * scale).floor()
    };
    let m = BigRational::from_float(m).unwrap_or_else(BigRational::zero);
    let ten = BigRational::from_integer(10.into());
    let p = num_traits::pow(ten, e.unsigned_abs() as usize);
    if e >= 0 {
        m * p
    } else {
        m / p
    }
}

fn decimal_below(x: f64) -> BigRational {
    decimal(x, false)
}

fn decimal_above(x: f64) -> BigRational {
    decimal(x, true)
}

/// A positive rational with few digits as a plain decimal string (`0.0123`), exactly when
/// its denominator divides a power of ten, else to 20 significant digits.
pub fn decimal_text(x: &BigRational) -> String {
    let mut d = x.denom().clone();
    let mut tens = 0usize;
    let (two, five) = (BigInt::from(2), BigInt::from(5));
    let mut twos = 0usize;
    let mut fives = 0usize;
    while (&d % &two).is_zero() {
        d /= &two;
        twos += 1;
    }
    while (&d % &five).is_zero() {
        d /= &five;
        fives += 1;
    }
    if d.is_one() {
        tens = twos.max(fives);
    }
    if !d.is_one() || tens > 40 {
        return format!("{:.20e}", to_f64(x));
    }
    let scaled = (x * num_traits::pow(BigRational::from_integer(10.into()), tens)).to_integer();
    let s = scaled.abs().to_string();
    let sign = if x.is_negative() { "-" } else { "" };
    if tens == 0 {
        return format!("{sign}{s}");
    }
    let s = format!("{s:0>width$}", width = tens + 1);
    let (i, f) = s.split_at(s.len() - tens);
    let f = f.trim_end_matches('0');
    if f.is_empty() {
        format!("{sign}{i}")
    } else {
        format!("{sign}{i}.{f}")
    }
}

/// Bits of the grid of [`ln_bounds`].
const LN_GRID: usize = 100;

fn grid() -> BigInt {
    BigInt::one() << LN_GRID
}

/// `x` rounded down (`up = false`) or up to the grid `2^-LN_GRID`, as the integer numerator.
fn to_grid(x: &BigRational, up: bool) -> BigInt {
    let y = x * BigRational::from_integer(grid());
    if up {
        y.ceil().to_integer()
    } else {
        y.floor().to_integer()
    }
}

/// `sum_j t^(2j+1) / (2j+1)` = atanh(t) for a rational `t` in [0, 1/3], bounded below and
/// above on the grid: each power and term rounded outward, the tail after the last term
/// bounded by `t^(2n+1) / ((2n+1)(1 - t^2))`.
fn atanh_bounds(t: &BigRational) -> (BigInt, BigInt) {
    let t2 = t * t;
    let (mut plo, mut phi) = (to_grid(t, false), to_grid(t, true));
    let (mut slo, mut shi) = (BigInt::zero(), BigInt::zero());
    let tiny = BigInt::one() << 8; // stop once the tail is below 2^(8 - LN_GRID)
    let mut j: u64 = 0;
    loop {
        let k = BigInt::from(2 * j + 1);
        slo += &plo / &k; // floor (plo >= 0)
        shi += (&phi + &k - BigInt::one()) / &k; // ceil
        let nlo = BigRational::from_integer(plo) * &t2;
        let nhi = BigRational::from_integer(phi) * &t2;
        plo = nlo.floor().to_integer();
        phi = nhi.ceil().to_integer();
        j += 1;
        let k = BigRational::from_integer(BigInt::from(2 * j + 1));
        let tail = BigRational::from_integer(phi.clone()) / (k * (BigRational::one() - &t2));
        if tail.ceil().to_integer() < tiny || j > 200 {
            shi += tail.ceil().to_integer();
            return (slo, shi);
        }
    }
}

/// Rigorous bounds `lo <= ln(x) <= hi` of a positive rational, ends on the grid `2^-100`
/// (width about `2^-90 (1 + |log2 x|)`); `(0, 0)` for `x = 1`.
///
/// # Panics
/// If `x <= 0`.
pub fn ln_bounds(x: &BigRational) -> (BigRational, BigRational) {
    assert!(x.is_positive(), "ln_bounds needs x > 0");
    if x.is_one() {
        return (BigRational::zero(), BigRational::zero());
    }
    let two = BigRational::from_integer(2.into());
    let mut k = x.numer().bits() as i64 - x.denom().bits() as i64;
    let pow2 = |k: i64| {
        let p = BigRational::from_integer(BigInt::one() << k.unsigned_abs() as usize);
        if k >= 0 {
            p
        } else {
            p.recip()
        }
    };
    let mut m = x / pow2(k);
    let (lo_m, hi_m) = (crate::rational::q(2, 3), crate::rational::q(4, 3));
    while m > hi_m {
        m /= &two;
        k += 1;
    }
    while m < lo_m {
        m *= &two;
        k -= 1;
    }
    let one = BigRational::one();
    let atanh = |z: &BigRational| -> (BigInt, BigInt) {
        // ln z = 2 atanh((z - 1) / (z + 1)), odd in its argument.
        let y = (z - &one) / (z + &one);
        let (lo, hi) = atanh_bounds(&y.abs());
        if y.is_negative() {
            (-hi * 2, -lo * 2)
        } else {
            (lo * 2, hi * 2)
        }
    };
    let (mlo, mhi) = atanh(&m);
    // ln 2 = 2 atanh(1/3).
    let (l2lo, l2hi) = atanh(&two);
    let kk = BigInt::from(k);
    let (klo, khi) = if k >= 0 {
        (&kk * l2lo, &kk * l2hi)
    } else {
        (&kk * l2hi, &kk * l2lo)
    };
    let g = BigRational::from_integer(grid());
    (
        BigRational::from_integer(klo + mlo) / &g,
        BigRational::from_integer(khi + mhi) / &g,
    )
}
