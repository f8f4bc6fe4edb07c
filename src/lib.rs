//! brakeval: braking-performance evaluation of bench and road brake-test logs.
//!
//! Data flows one way: [`ingest`] (CSV, MCAP) → [`run::Run`] → [`stops`] → [`metrics`] →
//! [`export`]. [`write`] turns a `Run` back into a log; [`sim`] makes runs without a track. The `brakeval` binary only parses
//! arguments and calls these.

pub mod calibrate;
pub mod check;
pub mod compare;
pub mod config;
pub mod demo;
pub mod error;
pub mod export;
pub mod ingest;
pub mod inspect;
pub mod metrics;
pub mod output;
pub mod plot;
pub mod run;
pub mod signal;
pub mod sim;
pub mod stops;
pub mod traces;
pub mod units;
pub mod write;

pub use config::{MetricsConfig, WheelChoice};
pub use error::{Error, Result};
pub use run::{Run, Signal, Source, Wheel};
