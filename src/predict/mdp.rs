//! The finite MDP the game is played on: deterministic transitions over states and actions,
//! an initial distribution, a step limit, the expert's action per state and the learner's
//! binary features per state. Not MiniGrid-specific ([`super::task`] builds one from a task;
//! tests build toys by hand).
//!
//! **Blocks.** States joined by a transition are in one block (union-find): no probability
//! mass crosses blocks, so the finite-horizon passes of [`super::occupancy`] run block by
//! block (in parallel, each in cache) and add the blocks' totals in block order.
//!
//! # Complexity
//! [`GameMdp::new`]: O(|pairs| · α) for the union-find, O(|pairs|) space.
//! [`GameMdp::with_absorbing`]: O(|pairs|).

/// `next` of a pair whose step ends the episode.
pub const END: u32 = u32::MAX;

/// Why a hand-built MDP is inconsistent.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MdpError {
    /// A table has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    BadLength {
        /// Which table.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length it should have.
        expected: usize,
    },
    /// A successor outside the states.
    #[error("pair {pair} leads to state {to}, but there are {n} states")]
    BadNext {
        /// The pair.
        pair: usize,
        /// Its successor.
        to: u32,
        /// Number of states.
        n: usize,
    },
    /// A feature index outside the inputs.
    #[error("state {state} has feature {feature}, but there are {n} inputs")]
    BadFeature {
        /// The state.
        state: usize,
        /// The feature.
        feature: u32,
        /// Number of inputs.
        n: usize,
    },
    /// No action, no step, or a distribution that is not one.
    #[error("{0}")]
    Invalid(String),
}

/// A finite deterministic MDP with the learner's features (module docs).
#[derive(Clone, Debug)]
pub struct GameMdp {
    /// Actions per state.
    pub n_actions: usize,
    /// `next[s * n_actions + a]`: the successor, or [`END`] when the step ends the episode.
    pub next: Vec<u32>,
    /// Per pair: the step ends the episode with the env's reward (success).
    pub success: Vec<bool>,
    /// Probability of each state at reset.
    pub initial: Vec<f64>,
    /// The step limit T: an episode is cut (a time-out, terminal for the learner) after T steps.
    pub horizon: u32,
    /// The expert's action per state (`None`: the expert never acts there).
    pub expert: Vec<Option<u8>>,
    /// The learner's active binary inputs per state, each below `n_inputs`.
    pub features: Vec<Vec<u32>>,
    /// Number of binary inputs of the linear classes (a bias per action comes on top).
    pub n_inputs: usize,
    /// Per state: how many real states of the task it stands for (1 unless the tabular game
    /// runs on a quotient, [`super::task`]); the tabular discriminator's per-pair gradient is
    /// the occupancy divided by it, which is the real pairs' own gradient.
    pub multiplicity: Vec<f64>,
    /// The DAC absorbing state, once [`GameMdp::with_absorbing`] added it.
    pub absorbing: Option<u32>,
    /// The blocks, each its states increasing, in order of their first state.
    pub(crate) blocks: Vec<Vec<u32>>,
    /// Each state's index within its block.
    pub(crate) local: Vec<u32>,
    /// Each block's transition tables for the passes, in block order.
    pub(crate) tables: Vec<BlockTables>,
    /// The absorbing state's block cut into parts, where exact ([`GameMdp::with_absorbing`]).
    pub(crate) split: Option<AbsorbingSplit>,
    /// The blocks in groups of twins ([`twin_groups`]), each group increasing, groups in
    /// order of their first block.
    pub(crate) groups: Vec<Vec<u32>>,
}

/// A block's transitions in local indices, pair `k = x * nb + l` (action-major) for action
/// `x` in the block's `l`-th state: what the passes of [`super::occupancy`] read, fixed for
/// the MDP so that no pass rebuilds them.
///
/// A target's predecessor pairs, in increasing `(l, x)` (the order in which a scatter over
/// the states and then the actions adds them), fill its `width` slots, slot-major
/// (`slot_l[e * nb + j]` is the `e`-th predecessor state of target `j`; a padding slot
/// points at state 0 with no pair and adds `+0`); the predecessors beyond `width` (only
/// targets entered by very many pairs, e.g. the absorbing state) follow in `overflow`, in
/// order, per target after its slots.
#[derive(Clone, Debug, Default)]
pub(crate) struct BlockTables {
    /// Local successor per pair; an ended episode goes to slot `nb`, a sink whose mass is
    /// dropped and whose value is 0.
    pub(crate) next: Vec<u32>,
    /// The success pairs, in increasing `(l, x)` (the order the forward pass adds them).
    pub(crate) succ: Vec<u32>,
    /// Slots per target.
    pub(crate) width: usize,
    /// Predecessor state per slot (`width x nb`).
    pub(crate) slot_l: Vec<u32>,
    /// Predecessor pair per slot, [`NO_PAIR`] for padding.
    pub(crate) slot_k: Vec<u32>,
    /// `(target, state, pair)` of the predecessors beyond the slots, by target then in order.
    pub(crate) overflow: Vec<(u32, u32, u32)>,
}

/// The DAC absorbing state's block cut back into the blocks of the MDP without it: every
/// step that ends an episode leads to the absorbing state, which joins all blocks into one,
/// but the absorbing state only keeps its own mass and value, so the other states' masses
/// and values are the parts' own, with the absorbing state's value at the sink slot
/// (`super::occupancy` then adds the absorbing state's inflow and the successes in the
/// joined block's order).
#[derive(Clone, Debug)]
pub(crate) struct AbsorbingSplit {
    /// The joined block's index.
    pub(crate) block: usize,
    /// The parts, in order: their first local index in the joined block, their tables (a
    /// step into the absorbing state goes to the sink) and their pairs into the absorbing
    /// state, `(l, k)` local, in increasing `(l, x)`.
    pub(crate) parts: Vec<Part>,
    /// Per part: the first part it is a twin of ([`twin_of`], its pairs into the
    /// absorbing state included), itself when none.
    pub(crate) twin: Vec<u32>,
}

/// A part of an [`AbsorbingSplit`]: its first local index in the joined block, its tables,
/// its pairs into the absorbing state.
pub(crate) type Part = (u32, BlockTables, Vec<(u32, u32)>);

/// A padding slot of [`BlockTables`].
pub(crate) const NO_PAIR: u32 = u32::MAX;

/// Most slots per target; predecessors beyond go to the overflow list.
const MAX_WIDTH: usize = 16;

impl BlockTables {
    fn build(m: &GameMdp, states: &[u32]) -> BlockTables {
        let local = &m.local;
        BlockTables::build_mapped(m, states, |g| Some(local[g as usize]))
    }

    /// [`BlockTables::build`] with `local_of` giving a successor's local index, `None` for
    /// the sink (an ended episode, or a state the tables leave out).
    fn build_mapped(
        m: &GameMdp,
        states: &[u32],
        local_of: impl Fn(u32) -> Option<u32>,
    ) -> BlockTables {
        let (next, a) = (&m.next, m.n_actions);
        let nb = states.len();
        let mut t = BlockTables {
            next: vec![nb as u32; nb * a],
            ..BlockTables::default()
        };
        let mut preds: Vec<Vec<(u32, u32)>> = vec![Vec::new(); nb];
        // (l, x) increasing: each target's list comes out in that order.
        for (l, &s) in states.iter().enumerate() {
            for x in 0..a {
                let k = x * nb + l;
                let g = next[s as usize * a + x];
                if let Some(j) = (g != END).then(|| local_of(g)).flatten() {
                    assert!((j as usize) < nb, "a successor outside its block (a bug)");
                    t.next[k] = j;
                    preds[j as usize].push((l as u32, k as u32));
                }
                if m.success[s as usize * a + x] {
                    t.succ.push(k as u32);
                }
            }
        }
        t.width = preds.iter().map(Vec::len).max().unwrap_or(0).min(MAX_WIDTH);
        t.slot_l = vec![0; t.width * nb];
        t.slot_k = vec![NO_PAIR; t.width * nb];
        for (j, list) in preds.iter().enumerate() {
            for (e, &(l, k)) in list.iter().enumerate() {
                if e < t.width {
                    t.slot_l[e * nb + j] = l;
                    t.slot_k[e * nb + j] = k;
                } else {
                    t.overflow.push((j as u32, l, k));
                }
            }
        }
        t
    }
}

impl BlockTables {
    /// The tables the forward and backward passes read, all but the success list.
    fn same_moves(&self, o: &BlockTables) -> bool {
        self.next == o.next
            && self.width == o.width
            && self.slot_l == o.slot_l
            && self.slot_k == o.slot_k
            && self.overflow == o.overflow
    }
}

/// Twins: blocks (or parts) whose passes are the same computation whenever the policy and
/// rewards agree on their states, local index by local index: the same transitions in
/// local indices (every table of [`BlockTables`] but the success list) and the same
/// initial probabilities, bit for bit. GoToDoor's layouts that differ only by the mission
/// are twins (the mission is not in the state's features, so a linear policy and
/// discriminator agree on them too, bit for bit: the same feature lists in the same order).
/// `same(i, j)` compares two items; `key(i)` hashes what it compares.
///
/// Returns, per item, the first item it is a twin of (itself when none).
///
/// # Complexity
/// O(n) hashes and, per item, one comparison with each earlier representative of its hash
/// (one, unless hashes collide).
fn twin_of(n: usize, key: impl Fn(usize) -> u64, same: impl Fn(usize, usize) -> bool) -> Vec<u32> {
    let mut reps: std::collections::HashMap<u64, Vec<u32>> = std::collections::HashMap::new();
    let mut twin = Vec::with_capacity(n);
    for i in 0..n {
        let list = reps.entry(key(i)).or_default();
        match list.iter().find(|&&r| same(r as usize, i)) {
            Some(&r) => twin.push(r),
            None => {
                list.push(i as u32);
                twin.push(i as u32);
            }
        }
    }
    twin
}

/// The groups of [`twin_of`]'s answer: each representative with its twins, increasing.
fn twin_groups(twin: &[u32]) -> Vec<Vec<u32>> {
    let mut at = vec![u32::MAX; twin.len()];
    let mut groups: Vec<Vec<u32>> = Vec::new();
    for (i, &r) in twin.iter().enumerate() {
        if r as usize == i {
            at[i] = groups.len() as u32;
            groups.push(vec![i as u32]);
        } else {
            groups[at[r as usize] as usize].push(i as u32);
        }
    }
    groups
}

/// A hash of a block's (or part's) moves and initial probabilities ([`twin_of`]).
fn moves_key(tb: &BlockTables, initial: &[f64], states: &[u32]) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    tb.next.hash(&mut h);
    tb.width.hash(&mut h);
    tb.slot_l.hash(&mut h);
    for &s in states {
        initial[s as usize].to_bits().hash(&mut h);
    }
    h.finish()
}

fn same_initial(initial: &[f64], a: &[u32], b: &[u32]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(&x, &y)| initial[x as usize].to_bits() == initial[y as usize].to_bits())
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        parent[x as usize] = parent[parent[x as usize] as usize];
        x = parent[x as usize];
    }
    x
}

impl GameMdp {
    /// Checks the tables and cuts the states into blocks. `multiplicity` is all ones.
    ///
    /// # Errors
    /// [`MdpError`] for inconsistent lengths, a successor or feature out of range, an empty
    /// action set, a zero horizon, or an initial distribution that does not sum to 1 (1e-9).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        n_actions: usize,
        next: Vec<u32>,
        success: Vec<bool>,
        initial: Vec<f64>,
        horizon: u32,
        expert: Vec<Option<u8>>,
        features: Vec<Vec<u32>>,
        n_inputs: usize,
    ) -> Result<GameMdp, MdpError> {
        let n = initial.len();
        if n_actions == 0 || horizon == 0 || n == 0 {
            return Err(MdpError::Invalid(
                "a game needs at least one state, one action and a step limit of at least 1".into(),
            ));
        }
        let len = |what, got, expected| {
            if got == expected {
                Ok(())
            } else {
                Err(MdpError::BadLength {
                    what,
                    got,
                    expected,
                })
            }
        };
        len("next", next.len(), n * n_actions)?;
        len("success", success.len(), n * n_actions)?;
        len("expert", expert.len(), n)?;
        len("features", features.len(), n)?;
        for (pair, &to) in next.iter().enumerate() {
            if to != END && to as usize >= n {
                return Err(MdpError::BadNext { pair, to, n });
            }
            if success[pair] && to != END {
                return Err(MdpError::Invalid(format!(
                    "pair {pair} is a success but does not end the episode (set next to END)"
                )));
            }
        }
        for (state, f) in features.iter().enumerate() {
            if let Some(&feature) = f.iter().find(|&&f| f as usize >= n_inputs) {
                return Err(MdpError::BadFeature {
                    state,
                    feature,
                    n: n_inputs,
                });
            }
        }
        if let Some((s, _)) = expert
            .iter()
            .enumerate()
            .find(|(_, a)| a.is_some_and(|a| a as usize >= n_actions))
        {
            return Err(MdpError::Invalid(format!(
                "state {s}: expert action out of range"
            )));
        }
        let total: f64 = initial.iter().sum();
        if initial.iter().any(|p| !(p.is_finite() && *p >= 0.0)) || (total - 1.0).abs() > 1e-9 {
            return Err(MdpError::Invalid(format!(
                "initial probabilities must be >= 0 and sum to 1 (they sum to {total})"
            )));
        }
        let mut m = GameMdp {
            n_actions,
            next,
            success,
            initial,
            horizon,
            expert,
            features,
            n_inputs,
            multiplicity: vec![1.0; n],
            absorbing: None,
            blocks: Vec::new(),
            local: Vec::new(),
            tables: Vec::new(),
            split: None,
            groups: Vec::new(),
        };
        m.cut_blocks();
        Ok(m)
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.initial.len()
    }

    /// Number of pairs.
    pub fn n_pairs(&self) -> usize {
        self.next.len()
    }

    /// Number of blocks.
    pub fn n_blocks(&self) -> usize {
        self.blocks.len()
    }

    fn cut_blocks(&mut self) {
        let n = self.n_states();
        let mut parent: Vec<u32> = (0..n as u32).collect();
        for (k, &t) in self.next.iter().enumerate() {
            if t != END {
                let (a, b) = (
                    find(&mut parent, (k / self.n_actions) as u32),
                    find(&mut parent, t),
                );
                parent[a.max(b) as usize] = a.min(b);
            }
        }
        let mut index = vec![u32::MAX; n];
        let mut blocks: Vec<Vec<u32>> = Vec::new();
        for s in 0..n as u32 {
            let r = find(&mut parent, s) as usize;
            if index[r] == u32::MAX {
                index[r] = blocks.len() as u32;
                blocks.push(Vec::new());
            }
            blocks[index[r] as usize].push(s);
        }
        self.local = vec![0; n];
        for b in &blocks {
            for (l, &s) in b.iter().enumerate() {
                self.local[s as usize] = l as u32;
            }
        }
        self.tables = blocks.iter().map(|b| BlockTables::build(self, b)).collect();
        self.blocks = blocks;
        let (bs, ts, init) = (&self.blocks, &self.tables, &self.initial);
        let twin = twin_of(
            bs.len(),
            |i| moves_key(&ts[i], init, &bs[i]),
            |i, j| ts[i].same_moves(&ts[j]) && same_initial(init, &bs[i], &bs[j]),
        );
        self.groups = twin_groups(&twin);
    }

    /// The MDP of the DAC rows (protocol §3): one more state, the absorbing state (input
    /// `absorbing_input`, no real state uses it), entered by every step that ends the episode
    /// (success stays counted on that step) and kept by every action until the step limit;
    /// the expert acts uniformly at random there (its demos are padded so).
    pub fn with_absorbing(&self, absorbing_input: u32) -> GameMdp {
        let a = self.n_actions;
        let abs = self.n_states() as u32;
        let mut m = self.clone();
        for t in m.next.iter_mut() {
            if *t == END {
                *t = abs;
            }
        }
        m.next.extend(std::iter::repeat_n(abs, a));
        m.success.extend(std::iter::repeat_n(false, a));
        m.initial.push(0.0);
        m.expert.push(None);
        m.features.push(vec![absorbing_input]);
        m.n_inputs = m.n_inputs.max(absorbing_input as usize + 1);
        m.multiplicity.push(1.0);
        m.absorbing = Some(abs);
        m.cut_blocks();
        m.split = self.absorbing_split(&m, abs);
        if let Some(b) = m.split.as_ref().map(|sp| sp.block as u32) {
            // The joined block is passed part by part, on its own.
            for g in m.groups.iter_mut() {
                g.retain(|&x| x != b);
            }
            m.groups.retain(|g| !g.is_empty());
            m.groups.push(vec![b]);
        }
        m
    }

    /// The absorbing state's block of `m` (this MDP with the absorbing state `abs`) cut into
    /// this MDP's blocks, when they lie in it whole, in order, as consecutive runs of its
    /// states before `abs` (its last state); `None` otherwise.
    fn absorbing_split(&self, m: &GameMdp, abs: u32) -> Option<AbsorbingSplit> {
        if self.absorbing.is_some() {
            return None;
        }
        let block = m.blocks.iter().position(|b| b.last() == Some(&abs))?;
        let joined = &m.blocks[block];
        let mut owner = vec![0usize; self.n_states()];
        for (i, b) in self.blocks.iter().enumerate() {
            for &s in b {
                owner[s as usize] = i;
            }
        }
        let mut parts = Vec::new();
        let mut at = 0usize;
        while at + 1 < joined.len() {
            let ob = &self.blocks[owner[joined[at] as usize]];
            if joined.get(at..at + ob.len()) != Some(ob.as_slice()) {
                return None;
            }
            let local = &self.local;
            let tb = BlockTables::build_mapped(m, ob, |g| (g != abs).then(|| local[g as usize]));
            let nb = ob.len();
            let mut into = Vec::new();
            for (l, &s) in ob.iter().enumerate() {
                for x in 0..m.n_actions {
                    if m.next[s as usize * m.n_actions + x] == abs {
                        into.push((l as u32, (x * nb + l) as u32));
                    }
                }
            }
            parts.push((at as u32, tb, into));
            at += nb;
        }
        if at + 1 != joined.len() {
            return None;
        }
        let states = |i: usize| {
            let (start, tb, _) = &parts[i];
            let nb = tb.next.len() / m.n_actions;
            &joined[*start as usize..*start as usize + nb]
        };
        let twin = twin_of(
            parts.len(),
            |i| moves_key(&parts[i].1, &m.initial, states(i)),
            |i, j| {
                parts[i].1.same_moves(&parts[j].1)
                    && parts[i].2 == parts[j].2
                    && same_initial(&m.initial, states(i), states(j))
            },
        );
        Some(AbsorbingSplit { block, parts, twin })
    }

    /// The expert's policy as probabilities per pair: its action with probability 1, uniform
    /// where it has none (the absorbing state; states it never reaches do not matter).
    pub fn expert_policy(&self) -> Vec<f64> {
        let a = self.n_actions;
        let mut p = vec![0.0; self.n_pairs()];
        for (s, e) in self.expert.iter().enumerate() {
            match e {
                Some(x) => p[s * a + *x as usize] = 1.0,
                None => p[s * a..(s + 1) * a].fill(1.0 / a as f64),
            }
        }
        p
    }
}
