//! `verify --mdp FILE --discriminator equilibrium` on a stochastic file: the rows of
//! [`crate::verify::equilibrium::row`] (the tasks' plan and labels), each question answered
//! exactly by the stochastic solver.
//!
//! - The support is the occupancy support of the expert: its actions in every state its
//!   trajectories reach with positive probability ([`super::stoch::support`]).
//! - **Critical directions.** For a fixed stationary policy its value from each state is
//!   linear in the rewards `(p, q, b)`, so along a segment of directions the weighted optimal
//!   value `W(s) = max_pi sum P(s0) V_pi(s0)` is again convex and piecewise linear, and where
//!   it is linear on an interval every policy optimal at one interior point is optimal on all
//!   of it (it is optimal from its initial states, hence at every state it reaches with
//!   positive probability): the optimal actions on the reachable states, hence the success
//!   range, are constant there. [`directions::sweep_probes`] finds the kinks with the tasks'
//!   search; a probe is one certified exact solve ([`stochastic::solve`]) plus the exact
//!   values of its canonical policy at both ends of the segment (its line).
//! - Values, witness and success: [`super::stoch::evaluate`]; thresholds in gamma:
//!   [`super::stoch_gamma::picture`] (a component over its limit: `thresholds_skipped`).
//! - The premises of `proofs/claim6-equilibrium.md` are checked on every outcome of the
//!   support pairs ([`premises::check_graph`]).
//!
//! # Complexity
//! Per probe: one exact policy iteration, two exact policy evaluations and two exact
//! reachability solves (see [`crate::solve::sparse_exact`]); about `2 K + 2` probes for `K`
//! kinks per moving row.

use num_rational::BigRational;
use num_traits::{One, Zero};
use rayon::prelude::*;

use super::rows::leak_name;
use super::stoch::{evaluate, support};
use super::stoch_gamma::picture;
use super::FileMdp;
use crate::envs::EnvKind;
use crate::error::{Error, Result};
use crate::rational::Gamma;
use crate::rewards::RewardPair;
use crate::solve::step_fn::SuccessRange;
use crate::solve::stochastic::{self, StochMdp};
use crate::solve::{Guarantee, TerminalValues};
use crate::verify::equilibrium::directions::{self, Absorbing, Direction, DirectionSweep, Probe};
use crate::verify::equilibrium::premises;
use crate::verify::equilibrium::row::{self, Target};
use crate::verify::param::GammaPicture;
use crate::verify::{Evaluation, Options, Row};

/// A stochastic file with its support marked (reward index 1), as a [`Target`].
struct Stoch<'a> {
    m: &'a FileMdp,
    base: StochMdp,
    expert: Vec<u8>,
    name: &'static str,
}

fn terminal(gamma: &BigRational, b: &BigRational) -> TerminalValues {
    if b.is_zero() {
        TerminalValues::zero()
    } else {
        TerminalValues::absorbing(gamma, b)
    }
}

impl Stoch<'_> {
    /// The solver input at rewards `p` on the support and `q` off it.
    fn at(&self, p: &BigRational, q: &BigRational) -> StochMdp {
        let mut sm = self.base.clone();
        sm.reward_values = vec![q.clone(), p.clone()];
        sm
    }

    /// The initial-probability-weighted sum of per-state values.
    fn weighted(&self, v: &[BigRational]) -> BigRational {
        self.m
            .initial
            .iter()
            .fold(BigRational::zero(), |acc, (s, p)| acc + p * &v[*s as usize])
    }

    /// The weighted value of `policy` at direction `d`.
    fn line_end(
        &self,
        d: &Direction,
        abs: Absorbing,
        gamma: &BigRational,
        policy: &[usize],
    ) -> Result<BigRational> {
        let sm = self.at(&d.p, &d.q);
        let v = stochastic::evaluate(&sm, gamma, &terminal(gamma, &abs.reward(d)), policy)
            .map_err(Error::Other)?;
        Ok(self.weighted(&v))
    }

    fn probe(
        &self,
        from: &Direction,
        to: &Direction,
        abs: Absorbing,
        gamma: &BigRational,
        s: &BigRational,
    ) -> Result<Probe> {
        let r = BigRational::one() - s;
        let dir = Direction {
            p: &from.p * &r + &to.p * s,
            q: &from.q * &r + &to.q * s,
        };
        let sm = self.at(&dir.p, &dir.q);
        let sol = stochastic::solve(&sm, gamma, &terminal(gamma, &abs.reward(&dir)))
            .map_err(|e| Error::Other(format!("solver: {e}")))?;
        let policy: Vec<usize> = sol
            .optimal
            .iter()
            .map(|&x| x.trailing_zeros() as usize)
            .collect();
        let line = (
            self.line_end(from, abs, gamma, &policy)?,
            self.line_end(to, abs, gamma, &policy)?,
        );
        let value = self.weighted(&sol.values);
        if &line.0 * &r + &line.1 * s != value {
            return Err(Error::Other(format!(
                "equilibrium sweep: the canonical optimal policy's value differs from the optimal value at direction {} (a bug)",
                dir.text()
            )));
        }
        let lo = stochastic::success_extreme(&sm, &sol.optimal, false).map_err(Error::Other)?;
        let hi = stochastic::success_extreme(&sm, &sol.optimal, true).map_err(Error::Other)?;
        Ok(Probe {
            s: s.clone(),
            success: SuccessRange {
                min: self.weighted(&lo),
                max: self.weighted(&hi),
            },
            line,
            value,
        })
    }
}

impl Target for Stoch<'_> {
    fn name(&self) -> String {
        self.name.to_string()
    }
    fn env(&self) -> EnvKind {
        EnvKind::ALL[0]
    }
    fn env_name(&self) -> Option<&'static str> {
        Some(self.name)
    }
    fn initial_states(&self) -> usize {
        self.m.initial_states.unwrap_or(self.m.initial.len())
    }
    fn n_states(&self) -> usize {
        self.m.n_states()
    }
    fn sweep(
        &self,
        from: &Direction,
        to: &Direction,
        abs: Absorbing,
        gamma: &Gamma,
    ) -> Result<DirectionSweep> {
        // The whole file is one component of the search: its W is the sum of its parts'.
        directions::sweep_probes(1, from, to, |_, s| self.probe(from, to, abs, gamma, s))
    }
    fn evaluate(
        &self,
        pair: &RewardPair<BigRational>,
        absorbing: &BigRational,
        gamma: &Gamma,
        guarantee: Guarantee,
    ) -> Result<Evaluation> {
        let sm = self.at(&pair.expert, &pair.other);
        evaluate(
            self.m,
            &sm,
            gamma,
            &terminal(gamma, absorbing),
            &self.expert,
            guarantee,
        )
        .map_err(Error::Other)
    }
    fn picture(
        &self,
        pair: &RewardPair<BigRational>,
        absorbing: &BigRational,
    ) -> Result<std::result::Result<GammaPicture, String>> {
        match picture(self.m, &self.at(&pair.expert, &pair.other), absorbing) {
            Err(e) if e.contains("a bug") => Err(Error::Other(e)),
            p => Ok(p),
        }
    }
    fn premises(&self) -> std::result::Result<(), String> {
        let b = &self.base;
        let initial: Vec<u32> = self.m.initial.iter().map(|&(s, _)| s).collect();
        premises::check_graph(
            b.n_states(),
            |s| b.pairs(s).len(),
            |s, a| b.reward[b.start[s] as usize + a] == 1,
            |s, a| b.outcomes(b.start[s] as usize + a).iter().map(|(t, _)| *t),
            &initial,
        )
        .map_err(|e| e.to_string())
    }
}

/// The equilibrium rows of a stochastic file under `opts` (infinite horizon).
///
/// # Errors
/// A bad expert or a solver failure.
pub fn rows(opts: &Options, m: &FileMdp, progress: &(impl Fn(&str) + Sync)) -> Result<Vec<Row>> {
    let (expert, base) = support(m, opts)?;
    let target = Stoch {
        m,
        base,
        expert,
        name: leak_name(&m.name),
    };
    opts.rewards
        .par_iter()
        .map(|&reward| {
            progress(&format!("{}: {}", target.name, reward.name()));
            row::row(opts, &target, reward)
        })
        .collect()
}
