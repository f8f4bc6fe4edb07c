//! What the user sees while work runs, and the streams it is written to.

pub mod progress;
pub mod stdout;
