//! The paper's theoretical claims, checked on the real MDPs.
