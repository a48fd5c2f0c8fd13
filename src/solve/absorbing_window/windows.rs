//! Windows of DAC's absorbing reward: the maximal intervals where a success step function
//! (summed over components, breakpoints rational) says every optimal policy succeeds from
//! every start.
//!
//! # Complexity
//! [`full_success_windows`]: one pass over the breakpoints.

use num_rational::BigRational;

use super::super::step_fn::{StepFn, SuccessRange};

/// An interval of absorbing rewards; `None` ends are infinite.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Window {
    /// Lower end.
    pub lo: Option<BigRational>,
    /// Whether `lo` itself belongs to the window.
    pub lo_closed: bool,
    /// Upper end.
    pub hi: Option<BigRational>,
    /// Whether `hi` itself belongs to the window.
    pub hi_closed: bool,
}

impl Window {
    /// `true` iff `x` lies in the window.
    pub fn contains(&self, x: &BigRational) -> bool {
        let above = match &self.lo {
            None => true,
            Some(l) => x > l || (self.lo_closed && x == l),
        };
        let below = match &self.hi {
            None => true,
            Some(h) => x < h || (self.hi_closed && x == h),
        };
        above && below
    }
}

/// The maximal windows where `f`'s worst-case success equals `total` (every optimal policy
/// succeeds from every start), from a step function over rational breakpoints.
pub fn full_success_windows(f: &StepFn<SuccessRange>, total: &BigRational) -> Vec<Window> {
    let full = |v: &SuccessRange| &v.min == total;
    let pt = |i: usize| -> BigRational {
        f.points[i]
            .as_rational()
            .expect("absorbing-reward breakpoints are rational")
            .clone()
    };
    let mut out = Vec::new();
    let mut open: Option<(Option<BigRational>, bool)> =
        full(&f.between[0]).then_some((None, false));
    for i in 0..f.points.len() {
        let (at, after) = (full(&f.at[i]), full(&f.between[i + 1]));
        match (open.is_some(), at, after) {
            (true, true, true) => {}
            (true, true, false) => {
                let (lo, lc) = open.take().expect("open");
                out.push(Window {
                    lo,
                    lo_closed: lc,
                    hi: Some(pt(i)),
                    hi_closed: true,
                });
            }
            (true, false, a) => {
                let (lo, lc) = open.take().expect("open");
                out.push(Window {
                    lo,
                    lo_closed: lc,
                    hi: Some(pt(i)),
                    hi_closed: false,
                });
                if a {
                    open = Some((Some(pt(i)), false));
                }
            }
            (false, true, true) => open = Some((Some(pt(i)), true)),
            (false, true, false) => out.push(Window {
                lo: Some(pt(i)),
                lo_closed: true,
                hi: Some(pt(i)),
                hi_closed: true,
            }),
            (false, false, true) => open = Some((Some(pt(i)), false)),
            (false, false, false) => {}
        }
    }
    if let Some((lo, lc)) = open {
        out.push(Window {
            lo,
            lo_closed: lc,
            hi: None,
            hi_closed: false,
        });
    }
    out
}
