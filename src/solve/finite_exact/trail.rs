//! What the finite-horizon paths record from step to step besides the values ([`Trail`]):
//! the distinct canonical policies, the success flags ([`success_step`]) and, at the end, how
//! the canonical policy ends from every state ([`canonical_ends`], a merged forward walk).
//!
//! # Complexity
//! O(n_states * n_actions) per step whose decisions or flags change; the final walk
//! O(sum over t of the occupied states).

use num_rational::BigRational;

use super::{FiniteSolution, OTHER_END, SUCCESS};
use crate::solve::{DetMdp, Next, TerminalKind};

/// Success flags at one level from the optimal sets and the flags of the level below:
/// every optimal action ends in success (`lo`), some does (`hi`); whether any flag differs
/// from the level below. O(n_states * n_actions).
pub(super) fn success_step(
    succ: &[u32],
    na: usize,
    masks: &[u8],
    below: (&[bool], &[bool]),
    lo: &mut [bool],
    hi: &mut [bool],
) -> bool {
    let (min_next, max_next) = below;
    let mut changed = false;
    for s in 0..masks.len() {
        let (mut all, mut any) = (true, false);
        let mut m = masks[s];
        while m != 0 {
            let a = m.trailing_zeros() as usize;
            m &= m - 1;
            let (l, h) = match succ[s * na + a] {
                SUCCESS => (true, true),
                OTHER_END => (false, false),
                j => (min_next[j as usize], max_next[j as usize]),
            };
            all &= l;
            any |= h;
        }
        changed |= all != min_next[s] || any != max_next[s];
        lo[s] = all;
        hi[s] = any;
    }
    changed
}

/// What both paths record from step to step besides the values: the distinct canonical
/// policies and which one applies at each step, the success flags, the keys evaluated; and
/// the solution they make with the final values ([`Trail::solution`]).
pub(super) struct Trail {
    /// The canonical policy, one entry per distinct policy, and which one applies at each t.
    pub(super) canon: Vec<Vec<u8>>,
    pub(super) canon_at: Vec<u32>,
    /// Success flags of the level last closed: every optimal action ends in success (`min`),
    /// some does (`max`).
    pub(super) smin: Vec<bool>,
    pub(super) smax: Vec<bool>,
    /// The next level's flags while they are computed (kept to save allocations).
    pub(super) next_min: Vec<bool>,
    pub(super) next_max: Vec<bool>,
    /// The optimal sets of the last step given to [`Trail::step`].
    pub(super) last_masks: Vec<u8>,
    /// The flags changed in the last step, so they must be recomputed even when the decisions
    /// repeat.
    pub(super) success_dirty: bool,
    /// Distinct Q-keys evaluated so far.
    pub(super) keys: usize,
}

impl Trail {
    pub(super) fn new(mdp: &DetMdp, t_max: usize) -> Trail {
        let n = mdp.n_states;
        Trail {
            canon: Vec::new(),
            canon_at: vec![0; t_max],
            smin: vec![false; n],
            smax: vec![false; n],
            next_min: vec![false; n],
            next_max: vec![false; n],
            last_masks: Vec::new(),
            success_dirty: true,
            keys: 0,
        }
    }

    /// A step decided anew, with these optimal sets: its canonical policy (the lowest optimal
    /// action per state), kept when it differs from the last one.
    pub(super) fn decided(&mut self, masks: &[u8]) {
        let lowest = |m: u8| m.trailing_zeros() as u8;
        let same = self.canon.last().is_some_and(|last| {
            last.len() == masks.len() && last.iter().zip(masks).all(|(&a, &m)| a == lowest(m))
        });
        if !same {
            self.canon.push(masks.iter().map(|&m| lowest(m)).collect());
        }
    }

    /// A step of the float paths, which decide every state anew: when its optimal sets repeat
    /// the last step's, the canonical policy does too and [`Self::close`] may skip the flags.
    pub(super) fn step(&mut self, t: usize, masks: &[u8], succ: &[u32]) {
        let repeated = self.last_masks == masks;
        if !repeated {
            self.decided(masks);
            self.last_masks.clear();
            self.last_masks.extend_from_slice(masks);
        }
        self.close(t, !repeated, masks, succ);
    }

    /// Closes step `t`, whose optimal sets are `masks`: which canonical policy applies, and
    /// the success flags from the optimal sets, the [`super::successors`] `succ` and the flags of
    /// the level below (unless the decisions and those flags both repeat).
    pub(super) fn close(&mut self, t: usize, decided_anew: bool, masks: &[u8], succ: &[u32]) {
        self.canon_at[t] = (self.canon.len() - 1) as u32;
        if !decided_anew && !self.success_dirty {
            return;
        }
        let na = succ.len() / masks.len();
        let below = (self.smin.as_slice(), self.smax.as_slice());
        let (lo, hi) = (&mut self.next_min, &mut self.next_max);
        self.success_dirty = success_step(succ, na, masks, below, lo, hi);
        std::mem::swap(&mut self.smin, &mut self.next_min);
        std::mem::swap(&mut self.smax, &mut self.next_max);
    }

    /// The answer: `values` of time 0, the optimal sets of the last step closed (none when
    /// the horizon is 0), the success flags and how the canonical policy ends.
    pub(super) fn solution(
        self,
        mdp: &DetMdp,
        values: Vec<BigRational>,
        masks: Option<Vec<u8>>,
    ) -> FiniteSolution {
        FiniteSolution {
            values,
            optimal0: masks.unwrap_or_else(|| vec![0; mdp.n_states]),
            canonical_end: canonical_ends(mdp, &self.canon, &self.canon_at),
            success_min: self.smin,
            success_max: self.smax,
            keys: self.keys,
        }
    }
}

/// Walkers of a forward walk along a time-dependent policy, one per distinct state a step
/// reaches: walkers that reach the same state merge, so a walk costs the occupied states, not
/// the starts times the horizon.
pub(super) struct WalkerSlots {
    slot: Vec<u32>,
    stamp: Vec<usize>,
}

impl WalkerSlots {
    pub(super) fn new(n_states: usize) -> WalkerSlots {
        WalkerSlots {
            slot: vec![0; n_states],
            stamp: vec![usize::MAX; n_states],
        }
    }

    /// The index in `next` of the walker at state `j` after step `t`, added on first arrival.
    pub(super) fn of(&mut self, j: usize, t: usize, next: &mut Vec<u32>) -> u32 {
        if self.stamp[j] != t {
            self.stamp[j] = t;
            self.slot[j] = next.len() as u32;
            next.push(j as u32);
        }
        self.slot[j]
    }
}

/// How the canonical policy ends from every state at time 0: all starts walked forward
/// together, one walker per distinct occupied state (walks that meet stay merged), then the
/// ends resolved backwards. O(sum over t of the occupied states) time and memory.
pub(super) fn canonical_ends(
    mdp: &DetMdp,
    canon: &[Vec<u8>],
    canon_at: &[u32],
) -> Vec<Option<TerminalKind>> {
    const END: u32 = u32::MAX - 3; // END + kind index: the walker ended in that terminal
    let n = mdp.n_states;
    let mut walkers: Vec<u32> = (0..n as u32).collect();
    let mut fates: Vec<Vec<u32>> = Vec::with_capacity(canon_at.len());
    let mut slots = WalkerSlots::new(n);
    for (t, &ci) in canon_at.iter().enumerate() {
        if walkers.is_empty() {
            break;
        }
        let policy = &canon[ci as usize];
        let mut next_walkers = Vec::new();
        let fate = walkers
            .iter()
            .map(
                |&s| match mdp.next(s as usize, policy[s as usize] as usize) {
                    Next::Terminal(k) => END + k.index() as u32,
                    Next::State(j) => slots.of(j as usize, t, &mut next_walkers),
                },
            )
            .collect();
        fates.push(fate);
        walkers = next_walkers;
    }
    // Walkers alive after the last recorded step time out.
    let mut ends: Vec<Option<TerminalKind>> = vec![None; walkers.len()];
    for fate in fates.iter().rev() {
        ends = fate
            .iter()
            .map(|&f| {
                if f >= END {
                    Some(TerminalKind::ALL[(f - END) as usize])
                } else {
                    ends[f as usize]
                }
            })
            .collect();
    }
    ends
}
