//! GAIL reward functions: one table, each row defined once from the discriminator logit.
//!
//! The discriminator outputs `D(s, a)`, its probability that `(s, a)` is an expert pair. Every
//! reward here is written in terms of the logit `h = log D - log(1 - D)` so that no formula ever
//! evaluates `log(D + eps)` or `log(1 - D)` at a rounded `D`: `-log(1 - D) = softplus(h)` and
//! `log D = -softplus(-h)` are both finite for every finite `h` (see `docs/protocol.md`
//! §3).
//!
//! Besides the float formula, each row knows its **oracle discriminator** rewards (the paper's
//! analysis: one exact rational for the expert action, another for any other action) and its
//! **imperfect discriminator** rewards (`D = 1 - eps` on expert actions, `eps` elsewhere), the
//! latter with a rigorous rational enclosure.
//!
//! [`table`] reads a user's own per-pair table (`D`, logit or reward) and converts it to exact
//! per-pair rewards of a row.

pub mod table;

use std::fmt;
use std::str::FromStr;

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

use crate::rational::Guarantee;

/// One GAIL reward function, as a function of the discriminator logit `h`.
///
/// The order of the variants is the order of [`RewardFn::all`]; the paper's Table 1 uses
/// [`RewardFn::paper_rows`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum RewardFn {
    /// GAIL's default `-log(1 - D) = softplus(h)`, always positive (survival bias).
    Positive,
    /// `log D = -softplus(-h)`, always negative (termination bias).
    Negative,
    /// The paper's proposal `log D - log(1 - D) = h`, of either sign (also AIRL's and DAC's).
    Neutral,
    /// `-log 0.5 = log 2`: the positive reward with a frozen discriminator at `D = 0.5`.
    ConstPositive,
    /// `log 0.5 = -log 2`: the negative reward with a frozen discriminator at `D = 0.5`.
    ConstNegative,
    /// The paper authors' on-policy "DAC" (their Table 1's DAC row): the *positive* reward
    /// `-log(1 - D)` plus a learned absorbing state that pads episodes, whose per-step reward the
    /// caller supplies (see [`RewardFn::oracle`]). Not Kostrikov et al.'s DAC, which rewards
    /// the logit: that is [`RewardFn::DacLogit`].
    Dac,
    /// DAC as published (Kostrikov et al., 2019): the neutral reward `h = log D - log(1 - D)`
    /// with the same learned absorbing state and padding as [`RewardFn::Dac`] (not in the
    /// paper's Table 1).
    DacLogit,
    /// Bounded neutral `2D - 1 = tanh(h / 2)`, in `(-1, 1)` (beyond the paper).
    BoundedNeutral,
    /// FAIRL's `-h e^h` (beyond the paper).
    Fairl,
}

/// Oracle rewards have no finite value for this reward function.
///
/// Returned by [`RewardFn::oracle`] for FAIRL: with `D -> 1` on expert actions, `h -> +inf` and
/// `-h e^h -> -inf`, so the oracle limit is degenerate. Use [`RewardFn::imperfect`] instead.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("reward `{}` has no finite oracle-discriminator reward (it diverges as D -> 1); use an imperfect discriminator (--eps) instead", .0.name())]
pub struct NoFiniteOracle(pub RewardFn);

/// An unknown reward name; the message lists the valid ones.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown reward `{0}`; valid names: {}", RewardFn::valid_names())]
pub struct UnknownReward(pub String);

/// `eps` given to [`RewardFn::imperfect`] is outside the open interval `(0, 1/2)`.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("eps = {0} is outside (0, 1/2); pass --eps with a rational strictly between 0 and 1/2")]
pub struct BadEps(pub BigRational);

/// Exact rewards for the expert action and for every other action of a state.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RewardPair<T> {
    /// Reward of an expert action.
    pub expert: T,
    /// Reward of any non-expert action.
    pub other: T,
}

/// A reward value evaluated in `f64`, together with a certified rational enclosure.
#[derive(Clone, Debug, PartialEq)]
pub struct Enclosure {
    /// The `f64` formula's value (through [`RewardFn::from_logit`]).
    pub approx: f64,
    /// The rational the exact solver should use: the exact true value when `guarantee` is
    /// [`Guarantee::Exact`], otherwise the exact rational equal to `approx` (every finite
    /// `f64` is a rational), so that the solver's answer is exact *for that reward*.
    pub value: BigRational,
    /// Certified lower bound on the true (real-valued) reward.
    pub lo: BigRational,
    /// Certified upper bound on the true reward.
    pub hi: BigRational,
    /// [`Guarantee::Exact`] when `lo == hi == value` is the true reward, otherwise
    /// [`Guarantee::Enclosed`] (the true reward is irrational and lies in `[lo, hi]`).
    pub guarantee: Guarantee,
}

/// Numerically stable `softplus(x) = log(1 + e^x)`.
///
/// For `x > 0` it uses `x + log1p(e^-x)` so `e^x` never overflows; for `x <= 0`, `log1p(e^x)`
/// keeps full relative precision when the result is tiny.
pub fn softplus(x: f64) -> f64 {
    if x > 0.0 {
        x + (-x).exp().ln_1p()
    } else {
        x.exp().ln_1p()
    }
}

/// Numerically stable logit `log d - log(1 - d)` of a probability `d` in `(0, 1)`.
pub fn logit(d: f64) -> f64 {
    // `ln_1p(-d)` keeps precision for small d where `1 - d` would round to 1.
    d.ln() - (-d).ln_1p()
}

impl RewardFn {
    /// Every reward function, in declaration order.
    pub fn all() -> [RewardFn; 9] {
        use RewardFn::*;
        [
            Positive,
            Negative,
            Neutral,
            ConstPositive,
            ConstNegative,
            Dac,
            DacLogit,
            BoundedNeutral,
            Fairl,
        ]
    }

    /// The six rows of the paper's Table 1, in the paper's order.
    pub fn paper_rows() -> [RewardFn; 6] {
        use RewardFn::*;
        [
            Positive,
            ConstPositive,
            Negative,
            ConstNegative,
            Dac,
            Neutral,
        ]
    }

    /// The exact CLI name (`positive`, `const-positive`, ...), accepted by [`FromStr`].
    pub fn name(self) -> &'static str {
        match self {
            RewardFn::Positive => "positive",
            RewardFn::Negative => "negative",
            RewardFn::Neutral => "neutral",
            RewardFn::ConstPositive => "const-positive",
            RewardFn::ConstNegative => "const-negative",
            RewardFn::Dac => "dac",
            RewardFn::DacLogit => "dac-logit",
            RewardFn::BoundedNeutral => "bounded-neutral",
            RewardFn::Fairl => "fairl",
        }
    }

    /// The formula as the paper's tables print it (e.g. `-log(1-D)`).
    pub fn label(self) -> &'static str {
        match self {
            RewardFn::Positive => "-log(1-D)",
            RewardFn::Negative => "log(D)",
            RewardFn::Neutral => "log(D)-log(1-D)",
            RewardFn::ConstPositive => "-log(0.5)",
            RewardFn::ConstNegative => "log(0.5)",
            RewardFn::Dac => "-log(1-D)+absorbing",
            RewardFn::DacLogit => "log(D)-log(1-D)+absorbing",
            RewardFn::BoundedNeutral => "2D-1",
            RewardFn::Fairl => "-h*e^h",
        }
    }

    /// A name without `+` or `-`, usable as a Storm reward-model name (`const_positive`).
    pub fn model_name(self) -> String {
        self.name().replace('-', "_")
    }

    /// `true` for the rows that pad episodes with DAC's learned absorbing state.
    pub fn absorbing(self) -> bool {
        matches!(self, RewardFn::Dac | RewardFn::DacLogit)
    }

    /// `true` for the two constant rows, which train with a frozen discriminator (`D = 0.5`).
    pub fn frozen_discriminator(self) -> bool {
        matches!(self, RewardFn::ConstPositive | RewardFn::ConstNegative)
    }

    fn valid_names() -> String {
        let mut names: Vec<&str> = RewardFn::all().iter().map(|r| r.name()).collect();
        names.extend([
            "-log(1-D)",
            "log(D)",
            "logD-log(1-D)",
            "-log(0.5)",
            "log(0.5)",
        ]);
        names.join(", ")
    }

    /// The reward at discriminator logit `h`, in `f64`.
    ///
    /// Stable for every finite `h` (no overflow at `|h| = 700`). The constant rows ignore `h`:
    /// they equal the positive / negative reward at `h = 0` (`D = 0.5`). FAIRL's `-h e^h`
    /// overflows to `-inf` only once `e^h` does (`h > 709`). On real states `dac` rewards like
    /// the positive row and `dac-logit` like the neutral one; their absorbing state is scored
    /// by the same discriminator, so its reward is this formula at the absorbing input's logit.
    pub fn from_logit(self, h: f64) -> f64 {
        match self {
            RewardFn::Positive | RewardFn::Dac => softplus(h),
            RewardFn::Negative => -softplus(-h),
            RewardFn::Neutral | RewardFn::DacLogit => h,
            RewardFn::ConstPositive => std::f64::consts::LN_2,
            RewardFn::ConstNegative => -std::f64::consts::LN_2,
            RewardFn::BoundedNeutral => (0.5 * h).tanh(),
            RewardFn::Fairl => {
                let e = h.exp();
                // e^h underflows to 0 for very negative h; -h * 0 is the right limit (0).
                if e == 0.0 {
                    0.0
                } else {
                    -h * e
                }
            }
        }
    }

    /// The reward at discriminator probability `d` in `(0, 1)`, via the stable logit.
    pub fn from_probability(self, d: f64) -> f64 {
        self.from_logit(logit(d))
    }

    /// Oracle-discriminator rewards at scale `r` (the paper's analysis, default `r = 1`).
    ///
    /// | row | expert | other |
    /// |---|---|---|
    /// | positive, dac | `r` | `0` |
    /// | negative | `0` | `-r` |
    /// | neutral, dac-logit, bounded-neutral | `r` | `-r` |
    /// | const-positive | `r` | `r` |
    /// | const-negative | `-r` | `-r` |
    ///
    /// The oracle is the limit `D -> 1` on expert actions and `D -> 0` elsewhere with the
    /// reward's unbounded end replaced by `±r`, as the paper does. The two DAC rows additionally
    /// have an absorbing state whose per-step reward is a free parameter: the caller passes its
    /// discounted value as the terminal value of [`crate::solve`].
    ///
    /// # Errors
    /// [`NoFiniteOracle`] for FAIRL, whose reward diverges to `-inf` on expert actions
    /// (`-h e^h` as `h -> +inf`) while tending to 0 elsewhere, so no finite oracle keeps its
    /// shape; analyse FAIRL with [`RewardFn::imperfect`].
    pub fn oracle(self, r: &BigRational) -> Result<RewardPair<BigRational>, NoFiniteOracle> {
        let zero = BigRational::zero();
        let (expert, other) = match self {
            RewardFn::Positive | RewardFn::Dac => (r.clone(), zero),
            RewardFn::Negative => (zero, -r),
            RewardFn::Neutral | RewardFn::DacLogit | RewardFn::BoundedNeutral => (r.clone(), -r),
            RewardFn::ConstPositive => (r.clone(), r.clone()),
            RewardFn::ConstNegative => (-r, -r),
            RewardFn::Fairl => return Err(NoFiniteOracle(self)),
        };
        Ok(RewardPair { expert, other })
    }

    /// Imperfect-discriminator rewards: `D = 1 - eps` on expert actions, `D = eps` elsewhere.
    ///
    /// `approx` comes from [`RewardFn::from_logit`] at the `f64` logit; the enclosure is
    /// certified with exact rational arithmetic ([`ln_enclosure`]). Only bounded-neutral
    /// (`2D - 1`, i.e. `1 - 2 eps` and `2 eps - 1`) is rational, hence
    /// [`Guarantee::Exact`]; every other row involves a logarithm of a rational other than 1
    /// and is [`Guarantee::Enclosed`].
    ///
    /// # Errors
    /// [`BadEps`] unless `0 < eps < 1/2`.
    pub fn imperfect(self, eps: &BigRational) -> Result<RewardPair<Enclosure>, BadEps> {
        let half = crate::rational::q(1, 2);
        if !eps.is_positive() || eps >= &half {
            return Err(BadEps(eps.clone()));
        }
        let one = BigRational::one();
        let two = BigRational::from_integer(2.into());
        let de = &one - eps; // D on expert actions
        let eps_f = crate::rational::to_f64(eps);
        let h_f = eps_f.ln_1p_neg_logit();
        let odds = &de / eps; // e^h on expert actions
                              // Each reward is `factor * ln(arg)` or an exact rational.
        let ln_pair = |expert: (BigRational, BigRational), other: (BigRational, BigRational)| {
            (Form::Ln(expert.0, expert.1), Form::Ln(other.0, other.1))
        };
        let (fe, fo) = match self {
            RewardFn::Positive | RewardFn::Dac => {
                ln_pair((eps.recip(), one.clone()), (de.recip(), one.clone()))
            }
            RewardFn::Negative => ln_pair((de.clone(), one.clone()), (eps.clone(), one.clone())),
            RewardFn::Neutral | RewardFn::DacLogit => {
                ln_pair((odds.clone(), one.clone()), (odds.recip(), one.clone()))
            }
            RewardFn::ConstPositive => {
                ln_pair((two.clone(), one.clone()), (two.clone(), one.clone()))
            }
            RewardFn::ConstNegative => {
                ln_pair((half.clone(), one.clone()), (half.clone(), one.clone()))
            }
            RewardFn::BoundedNeutral => (
                Form::Exact(&one - eps * &two),
                Form::Exact(eps * &two - &one),
            ),
            RewardFn::Fairl => ln_pair((odds.clone(), -odds.clone()), (odds.clone(), odds.recip())),
        };
        let expert = fe.enclose(self.from_logit(h_f));
        let other = fo.enclose(self.from_logit(-h_f));
        Ok(RewardPair { expert, other })
    }
}

/// Logit of `1 - eps` for a small `eps`, without forming `1 - eps` in floating point.
trait NegLogit {
    fn ln_1p_neg_logit(self) -> f64;
}
impl NegLogit for f64 {
    fn ln_1p_neg_logit(self) -> f64 {
        (-self).ln_1p() - self.ln()
    }
}

/// A reward value in closed form: exact, or `factor * ln(arg)`.
enum Form {
    Exact(BigRational),
    Ln(BigRational, BigRational),
}

impl Form {
    fn enclose(self, approx: f64) -> Enclosure {
        match self {
            Form::Exact(q) => Enclosure {
                approx: q.to_f64().unwrap_or(approx),
                value: q.clone(),
                lo: q.clone(),
                hi: q,
                guarantee: Guarantee::Exact,
            },
            Form::Ln(arg, factor) => {
                let (lo, hi) = ln_enclosure(&arg);
                let (lo, hi) = if factor.is_negative() {
                    (&hi * &factor, &lo * &factor)
                } else {
                    (&lo * &factor, &hi * &factor)
                };
                // A non-finite approx (FAIRL overflow) has no rational; fall back to the
                // enclosure's midpoint, which is then still within the certified bounds.
                let value = BigRational::from_float(approx)
                    .unwrap_or_else(|| (&lo + &hi) / BigRational::from_integer(2.into()));
                Enclosure {
                    approx,
                    value,
                    lo,
                    hi,
                    guarantee: Guarantee::Enclosed,
                }
            }
        }
    }
}

/// Bits of precision of [`ln_enclosure`]: both ends lie on the grid `2^-LN_BITS`.
const LN_BITS: usize = 80;

/// A certified enclosure `lo <= ln(x) <= hi` of the natural logarithm of a positive rational.
///
/// Width at most about `2^-78 * (1 + |log2 x|)`; `lo == hi == 0` exactly when `x == 1`.
///
/// Why not `f64::ln`: the platform's `ln` has no documented error bound, and the enclosure is
/// what lets a verdict about an irrational reward be certified.
///
/// # Panics
/// If `x <= 0`.
///
/// # Complexity
/// O(1) series terms (about 20) of rational arithmetic on numbers of O(bits(x)) digits.
pub fn ln_enclosure(x: &BigRational) -> (BigRational, BigRational) {
    assert!(x.is_positive(), "ln_enclosure needs x > 0, got {x}");
    if x.is_one() {
        return (BigRational::zero(), BigRational::zero());
    }
    // Argument reduction x = 2^k m with m in [2/3, 4/3], so the atanh series below
    // converges by a factor of at least 25 per term.
    let mut k = x.numer().bits() as i64 - x.denom().bits() as i64;
    let two = BigRational::from_integer(2.into());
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
    let (mlo, mhi) = atanh_log(&m);
    let (l2lo, l2hi) = atanh_log(&two);
    let kq = BigRational::from_integer(k.into());
    let (klo, khi) = if k >= 0 {
        (&kq * &l2lo, &kq * &l2hi)
    } else {
        (&kq * &l2hi, &kq * &l2lo)
    };
    let scale = BigRational::from_integer(BigInt::one() << LN_BITS);
    let lo = ((klo + mlo) * &scale).floor() / &scale;
    let hi = ((khi + mhi) * &scale).ceil() / &scale;
    (lo, hi)
}

fn pow2(k: i64) -> BigRational {
    let p = BigRational::from_integer(BigInt::one() << k.unsigned_abs() as usize);
    if k >= 0 {
        p
    } else {
        p.recip()
    }
}

/// `ln z = 2 atanh(y)`, `y = (z-1)/(z+1)`, summed until the tail bound is below `2^-90`.
///
/// The tail after the terms `j < n` is at most `2 |y|^(2n+1) / ((2n+1)(1 - y^2))`.
fn atanh_log(z: &BigRational) -> (BigRational, BigRational) {
    let one = BigRational::one();
    let y = (z - &one) / (z + &one);
    let y2 = &y * &y;
    let tiny = BigRational::new(1.into(), BigInt::one() << 90);
    let mut power = y.clone(); // y^(2j+1)
    let mut sum = BigRational::zero();
    let mut j: u32 = 0;
    loop {
        sum += &power / BigRational::from_integer((2 * j + 1).into());
        power *= &y2;
        j += 1;
        let two = BigRational::from_integer(2.into());
        let tail =
            power.abs() * &two / (BigRational::from_integer((2 * j + 1).into()) * (&one - &y2));
        if tail < tiny {
            let s = sum * &two;
            return (&s - &tail, &s + &tail);
        }
    }
}

impl fmt::Display for RewardFn {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for RewardFn {
    type Err = UnknownReward;

    /// Accepts the CLI names and the paper's formula aliases (`-log(1-D)`, `log(D)`,
    /// `logD-log(1-D)`, `-log(0.5)`, `log(0.5)`), ignoring ASCII case and spaces.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let key: String = s
            .chars()
            .filter(|c| !c.is_whitespace())
            .collect::<String>()
            .to_ascii_lowercase();
        let found = match key.as_str() {
            "-log(1-d)" => Some(RewardFn::Positive),
            "log(d)" | "logd" => Some(RewardFn::Negative),
            "logd-log(1-d)" | "log(d)-log(1-d)" => Some(RewardFn::Neutral),
            "-log(0.5)" => Some(RewardFn::ConstPositive),
            "log(0.5)" => Some(RewardFn::ConstNegative),
            "2d-1" => Some(RewardFn::BoundedNeutral),
            _ => RewardFn::all()
                .into_iter()
                .find(|r| r.name() == key || r.model_name() == key),
        };
        found.ok_or_else(|| UnknownReward(s.to_string()))
    }
}

#[cfg(test)]
mod tests;
