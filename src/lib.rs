//! rewardbias: placeholder, replaced by the real crate docs.
//!
//! [`gail`]: linear PPO and GAIL (all reward rows, on-policy DAC) over sparse binary features.

pub mod gail;
