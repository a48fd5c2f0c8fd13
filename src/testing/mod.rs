//! Test support, not part of the library's interface: what the tests, the benchmarks and the
//! hidden `reproduce --fake-runner` flag use to exercise the learner and the experiment
//! plumbing without the real tasks.
//!
//! - [`toy`]: a tiny grid env with MiniGrid-sized feature vectors (a [`crate::gail::LearnEnv`]).
//! - [`fake_runner`]: a deterministic stand-in learner for `reproduce` (learns nothing).

pub mod fake_runner;
pub mod toy;
