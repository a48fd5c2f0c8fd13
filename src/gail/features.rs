//! Flat storage for sparse binary feature vectors and for expert demonstrations.
//!
//! Every state is a short list of active feature indices (binary one-hot features), so all
//! linear models are sums of weight rows over those indices. Rows are stored CSR-style (one
//! index array plus offsets) so a rollout or a demo set is two allocations, not one per state.

use rand::Rng;

use super::{GailError, N_ACTIONS};

/// Rows of sparse binary features in compressed-sparse-row layout.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SparseRows {
    indices: Vec<u32>,
    /// `offsets[i]..offsets[i + 1]` is row `i`; always starts with 0.
    offsets: Vec<u32>,
}

impl Default for SparseRows {
    fn default() -> Self {
        Self::new()
    }
}

impl SparseRows {
    /// No rows.
    pub fn new() -> Self {
        Self {
            indices: Vec::new(),
            offsets: vec![0],
        }
    }

    /// Removes all rows, keeping the allocations.
    pub fn clear(&mut self) {
        self.indices.clear();
        self.offsets.clear();
        self.offsets.push(0);
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    /// True when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Total number of stored indices over all rows.
    pub fn nnz(&self) -> usize {
        self.indices.len()
    }

    /// The active feature indices of row `i`.
    #[inline]
    pub fn row(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i] as usize..self.offsets[i + 1] as usize]
    }

    /// Appends a row.
    pub fn push_row(&mut self, row: &[u32]) {
        self.indices.extend_from_slice(row);
        self.close_row();
    }

    /// Appends a row written in place by `fill` (which appends indices to the given vector),
    /// so an env can write its features straight into the buffer. Returns the new row's index.
    #[inline]
    pub fn push_with(&mut self, fill: impl FnOnce(&mut Vec<u32>)) -> usize {
        fill(&mut self.indices);
        self.close_row();
        self.len() - 1
    }

    /// Appends all rows of `other`.
    pub fn extend_from(&mut self, other: &SparseRows) {
        let base = self.indices.len() as u32;
        self.indices.extend_from_slice(&other.indices);
        self.offsets
            .extend(other.offsets[1..].iter().map(|&o| o + base));
    }

    fn close_row(&mut self) {
        let end = u32::try_from(self.indices.len()).expect("more than 2^32 stored feature indices");
        self.offsets.push(end);
    }
}

/// Expert demonstrations: episodes of (state features, expert action) pairs, stored flat.
///
/// Pair `j` (over all episodes) is `(obs.row(j), actions[j])`; episode `k` is the pair range
/// `episode_starts[k]..episode_starts[k + 1]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Demos {
    obs: SparseRows,
    actions: Vec<u8>,
    episode_starts: Vec<u32>,
}

impl Default for Demos {
    fn default() -> Self {
        Self::new()
    }
}

impl Demos {
    /// No episodes.
    pub fn new() -> Self {
        Self {
            obs: SparseRows::new(),
            actions: Vec::new(),
            episode_starts: vec![0],
        }
    }

    /// Builds the flat store from per-episode lists of `(features, action)`.
    pub fn from_episodes<F: AsRef<[u32]>>(episodes: &[Vec<(F, u8)>]) -> Self {
        let mut d = Self::new();
        for ep in episodes {
            d.push_episode(ep.iter().map(|(f, a)| (f.as_ref(), *a)));
        }
        d
    }

    /// Appends one episode given as `(features, action)` pairs in time order.
    pub fn push_episode<'a>(&mut self, steps: impl IntoIterator<Item = (&'a [u32], u8)>) {
        for (f, a) in steps {
            self.obs.push_row(f);
            self.actions.push(a);
        }
        self.episode_starts.push(self.actions.len() as u32);
    }

    /// Number of (state, action) pairs over all episodes.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// True when there are no pairs.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Number of episodes.
    pub fn n_episodes(&self) -> usize {
        self.episode_starts.len() - 1
    }

    /// Pair range of episode `k`.
    pub fn episode(&self, k: usize) -> std::ops::Range<usize> {
        self.episode_starts[k] as usize..self.episode_starts[k + 1] as usize
    }

    /// Features of pair `j`.
    #[inline]
    pub fn features(&self, j: usize) -> &[u32] {
        self.obs.row(j)
    }

    /// Expert action of pair `j`.
    #[inline]
    pub fn action(&self, j: usize) -> u8 {
        self.actions[j]
    }

    /// Checks every feature index is below `n_features` and every action below 7.
    pub fn validate(&self, n_features: usize) -> Result<(), GailError> {
        for j in 0..self.len() {
            if let Some(&f) = self.features(j).iter().find(|&&f| f as usize >= n_features) {
                return Err(GailError::FeatureOutOfRange {
                    pair: j,
                    index: f,
                    n_features,
                });
            }
            if self.action(j) as usize >= N_ACTIONS {
                return Err(GailError::InvalidAction {
                    pair: j,
                    action: self.action(j),
                });
            }
        }
        Ok(())
    }

    /// The demos padded the way the on-policy DAC env wrapper pads learner episodes: every
    /// episode shorter than `max_steps` is followed by `max_steps - len` pairs whose state is
    /// the single feature `absorbing`. The expert "acts" uniformly at random there (drawn from
    /// `rng`): the expert's behaviour in the absorbing state is undefined, and a uniform
    /// action keeps the discriminator from preferring any particular action there.
    /// (Assumes every demo episode ended by a real terminal step, as the planner's do.)
    pub fn padded_with_absorbing(
        &self,
        absorbing: u32,
        max_steps: u32,
        rng: &mut impl Rng,
    ) -> Self {
        let mut d = Self::new();
        for k in 0..self.n_episodes() {
            let r = self.episode(k);
            let len = r.len();
            for j in r {
                d.obs.push_row(self.features(j));
                d.actions.push(self.action(j));
            }
            for _ in len..max_steps as usize {
                d.obs.push_row(&[absorbing]);
                d.actions.push(rng.gen_range(0..N_ACTIONS as u8));
            }
            d.episode_starts.push(d.actions.len() as u32);
        }
        d
    }
}
