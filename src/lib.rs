//! rewardbias: placeholder, replaced by the real crate docs.

pub mod gail;
