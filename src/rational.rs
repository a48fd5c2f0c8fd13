//! Exact numbers: the one place rationals are built, parsed, printed and rounded, and the
//! validated discount factor [`Gamma`] that the solver trusts, and the [`Guarantee`] every
//! value is tagged with.
//!
//! Text form: a decimal is read exactly (`0.99` is 99/100, no binary rounding), `a/b` as the
//! fraction; [`format`] writes `a/b`, or `a` for an integer, so that [`parse`] reads it back.

use std::fmt;
use std::ops::Deref;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, ToPrimitive, Zero};

/// `n / d` (reduced). Panics if `d == 0`, like [`BigRational::new`].
pub fn q(n: i64, d: i64) -> BigRational {
    BigRational::new(n.into(), d.into())
}

/// Parses a rational exactly: a decimal with an optional exponent (`0.99`, `-1.5`, `.5`,
/// `-2.5e-3`, `1E+2`; `0.99` is 99/100, no binary rounding) or `a/b`. No `NaN`/`inf`, no
/// exponent beyond ±4000 (far past any double; refused rather than building a huge integer);
/// `None` for anything else.
pub fn parse(s: &str) -> Option<BigRational> {
    let s = s.trim();
    if let Some((a, b)) = s.split_once('/') {
        let a: BigInt = a.trim().parse().ok()?;
        let b: BigInt = b.trim().parse().ok()?;
        return (!b.is_zero()).then(|| BigRational::new(a, b));
    }
    let (neg, body) = match s.strip_prefix('-') {
        Some(r) => (true, r),
        None => (false, s.strip_prefix('+').unwrap_or(s)),
    };
    let (mantissa, exp) = match body.find(['e', 'E']) {
        Some(k) => (&body[..k], body[k + 1..].parse::<i32>().ok()?),
        None => (body, 0),
    };
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    if int.is_empty() && frac.is_empty() {
        return None;
    }
    if !int.bytes().all(|c| c.is_ascii_digit()) || !frac.bytes().all(|c| c.is_ascii_digit()) {
        return None;
    }
    if exp.unsigned_abs() > 4000 {
        return None;
    }
    let n: BigInt = format!("{int}{frac}").parse().ok()?;
    let e10 = exp - frac.len() as i32;
    let p = num_traits::pow(BigInt::from(10), e10.unsigned_abs() as usize);
    let q = if e10 >= 0 {
        BigRational::from_integer(n * p)
    } else {
        BigRational::new(n, p)
    };
    Some(if neg { -q } else { q })
}

/// The rational a finite double is exactly, in lowest terms without a gcd: `m 2^e` with the
/// common factors of two cancelled by counting trailing zeros (`None` if not finite).
pub fn exact_double(x: f64) -> Option<BigRational> {
    if !x.is_finite() {
        return None;
    }
    if x == 0.0 {
        return Some(BigRational::zero());
    }
    let bits = x.to_bits();
    let neg = bits >> 63 == 1;
    let exp_bits = ((bits >> 52) & 0x7ff) as i64;
    let frac = bits & ((1u64 << 52) - 1);
    // Subnormals have no implicit leading one and the minimum exponent.
    let (mut m, mut e) = if exp_bits == 0 {
        (frac, -1074)
    } else {
        (frac | (1u64 << 52), exp_bits - 1075)
    };
    let tz = (m.trailing_zeros() as i64).min(if e < 0 { -e } else { 0 });
    m >>= tz;
    e += tz;
    let n = if neg {
        -BigInt::from(m)
    } else {
        BigInt::from(m)
    };
    Some(if e >= 0 {
        BigRational::from_integer(n << e as usize)
    } else {
        BigRational::new_raw(n, BigInt::from(1) << (-e) as usize)
    })
}

/// An exact rational as `a/b` (or `a` for an integer).
pub fn format(q: &BigRational) -> String {
    if q.denom().is_one() {
        q.numer().to_string()
    } else {
        format!("{}/{}", q.numer(), q.denom())
    }
}

/// The nearest double to `q` (`num-rational` rounds correctly, also for huge numerators);
/// NaN if the conversion fails, so that a float filter defers to exact arithmetic.
pub fn to_f64(q: &BigRational) -> f64 {
    q.to_f64().unwrap_or(f64::NAN)
}

/// A discount factor checked once to lie strictly between 0 and 1; everything downstream
/// (the solver included) relies on that without checking again.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Gamma(BigRational);

/// Why a discount factor was refused.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GammaError {
    /// The text is not a rational.
    NotANumber(String),
    /// The value is not in (0, 1).
    OutOfRange(String),
}

const GAMMA_HINT: &str =
    "use a rational strictly between 0 and 1, e.g. --gamma 0.99 or --gamma 99/100";

impl fmt::Display for GammaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            GammaError::NotANumber(s) => write!(f, "--gamma '{s}' is not a number: {GAMMA_HINT}"),
            GammaError::OutOfRange(s) => write!(f, "--gamma {s} is outside (0, 1): {GAMMA_HINT}"),
        }
    }
}

impl std::error::Error for GammaError {}

impl Gamma {
    /// `g` if `0 < g < 1`.
    pub fn new(g: BigRational) -> Result<Gamma, GammaError> {
        if g.is_zero() || g < BigRational::zero() || g >= BigRational::one() {
            return Err(GammaError::OutOfRange(format(&g)));
        }
        Ok(Gamma(g))
    }

    /// Parses and checks a discount factor given as text (see [`parse`]).
    pub fn parse(s: &str) -> Result<Gamma, GammaError> {
        let g = parse(s).ok_or_else(|| GammaError::NotANumber(s.to_string()))?;
        Gamma::new(g).map_err(|_| GammaError::OutOfRange(s.to_string()))
    }

    /// The discount factor a double was written as: the shortest decimal that reads back as
    /// `x` (Rust's round-trip form), exactly: 0.99 -> 99/100, not the double's own
    /// 0.98999999999999999111.... A learner's gamma is a double (`gail::GailConfig`) given as a
    /// decimal, and the exact analyses of its runs mean that decimal.
    pub fn of_double(x: f64) -> Result<Gamma, GammaError> {
        Gamma::parse(&x.to_string())
    }

    /// Parses a sweep of discount factors: a comma list of rationals (`0.5,0.9,99/100`) or
    /// `LO:HI:N`, N evenly spaced values from LO to HI inclusive (2 <= N <= 10000).
    ///
    /// # Errors
    /// A message that starts with `--gamma-grid '<spec>'` and names the fix.
    pub fn parse_grid(spec: &str) -> Result<Vec<Gamma>, String> {
        let bad = |why: &str| {
            format!(
                "--gamma-grid '{spec}': {why}; use a comma list like 0.5,0.9,0.99 or LO:HI:N like 0.5:0.99:8, all strictly between 0 and 1"
            )
        };
        let parts: Vec<&str> = spec.split(':').collect();
        let values: Vec<BigRational> = if parts.len() == 3 {
            let lo = parse(parts[0]).ok_or_else(|| bad("LO is not a number"))?;
            let hi = parse(parts[1]).ok_or_else(|| bad("HI is not a number"))?;
            let n: usize = parts[2]
                .trim()
                .parse()
                .map_err(|_| bad("N is not a whole number"))?;
            if !(2..=10_000).contains(&n) || hi <= lo {
                return Err(bad("need LO < HI and 2 <= N <= 10000"));
            }
            let step = (&hi - &lo) / BigRational::from_integer((n as i64 - 1).into());
            (0..n)
                .map(|k| &lo + &step * BigRational::from_integer((k as i64).into()))
                .collect()
        } else if parts.len() == 1 {
            spec.split(',')
                .map(|x| parse(x).ok_or_else(|| bad("a value is not a number")))
                .collect::<Result<_, _>>()?
        } else {
            return Err(bad("malformed"));
        };
        values
            .into_iter()
            .map(|g| Gamma::new(g).map_err(|_| bad("a value is outside (0, 1)")))
            .collect()
    }

    /// The value.
    pub fn get(&self) -> &BigRational {
        &self.0
    }
}

impl Deref for Gamma {
    type Target = BigRational;
    fn deref(&self) -> &BigRational {
        &self.0
    }
}

impl fmt::Display for Gamma {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&format(&self.0))
    }
}

/// `--gamma`'s default, the paper's discount factor.
pub const DEFAULT_GAMMA: &str = "0.99";

/// `--gamma` as typed (clap), for every command that reads one discount factor; checked by
/// [`GammaArg::gamma`] in the command's `options()`, so a bad value is the one-line usage
/// error of [`GammaError`], not clap's. A command that words the flag's `--help` differently
/// flattens this and overrides the text with `#[command(mut_arg("gamma", |a| a.help(..)))]`.
#[derive(clap::Args, Clone, Debug)]
pub struct GammaArg {
    /// Discount factor, strictly between 0 and 1: a decimal (read exactly: 0.99 = 99/100) or a/b.
    #[arg(long, default_value = DEFAULT_GAMMA, allow_hyphen_values = true)]
    pub gamma: String,
}

impl GammaArg {
    /// The checked discount factor, or `--gamma`'s usage error.
    pub fn gamma(&self) -> crate::error::Result<Gamma> {
        Gamma::parse(&self.gamma).map_err(|e| crate::error::Error::Usage(e.to_string()))
    }
}

/// What a value (or a reward, or a verdict) is known to be.
///
/// Storm's `SolverGuarantee` distinguishes sound bounds from plain numbers; we need three.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Guarantee {
    /// Exactly the mathematical value (exact rational arithmetic throughout).
    Exact,
    /// A certified enclosure: the true value lies within the stated rational bounds.
    Enclosed,
    /// A floating-point result with no certified error bound.
    Float,
}

impl fmt::Display for Guarantee {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Guarantee::Exact => "exact",
            Guarantee::Enclosed => "enclosed",
            Guarantee::Float => "float",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_round_trips_exactly() {
        for s in ["0", "7", "-3/4", "99/100", "1/3"] {
            assert_eq!(format(&parse(s).unwrap()), s);
        }
        assert_eq!(parse("0.99"), Some(q(99, 100)));
        assert_eq!(parse("1/0"), None);
    }

    #[test]
    fn gamma_is_checked_once() {
        assert!(Gamma::new(q(1, 2)).is_ok());
        for bad in [q(0, 1), q(1, 1), q(-1, 2), q(3, 2)] {
            assert!(Gamma::new(bad).is_err());
        }
        assert_eq!(
            Gamma::parse("x").unwrap_err().to_string(),
            "--gamma 'x' is not a number: use a rational strictly between 0 and 1, e.g. --gamma 0.99 or --gamma 99/100"
        );
        assert_eq!(Gamma::parse_grid("0.5:0.75:3").unwrap().len(), 3);
        assert!(Gamma::parse_grid("0.5,1")
            .unwrap_err()
            .contains("outside (0, 1)"));
    }
}
