//! What the user sees while work runs.

pub mod progress;
