//! rewardbias: placeholder, replaced by the real crate docs.
