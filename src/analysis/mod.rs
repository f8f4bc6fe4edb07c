//! What is worked out from the figures of many stops: numbers only, no formatting.
//!
//! - [`compare`]: bench against road, the difference table and the audit of a printed one;
//!   [`repeats`]: the same over repeated stops, with Welch's interval of each difference;
//! - [`check`]: a metrics table against a golden one, within tolerances;
//! - [`summary`]: repeated stops grouped, with n, mean, spread and the 95 % interval; [`inputs`]:
//!   the logs, tables and directories a campaign command reads;
//! - [`traces`]: the time series of a stop that the plots draw;
//! - [`calibrate`]: simulator parameters fitted to target figures;
//! - [`demo`]: the embedded default run, simulated, measured and compared.

#[cfg(feature = "sim")]
pub mod calibrate;
pub mod check;
pub mod compare;
#[cfg(feature = "sim")]
pub mod demo;
pub mod inputs;
pub mod repeats;
pub mod summary;
pub mod traces;
