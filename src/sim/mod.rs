//! The embedded simulator of the source paper: a road vehicle with UniTire tyres, hydraulic
//! brakes and ABS, and the double-drum bench that emulates load transfer by placement angle and
//! the vehicle's inertia by flywheels and motors. One model per file, each a pure function of
//! state, input and parameters; [`integrate`] steps them; [`scenario`] runs a test and logs it.

pub mod abs;
pub mod bench;
pub mod brake;
pub mod cycle;
pub mod driver;
pub mod inertia;
pub mod integrate;
pub mod log;
pub mod params;
pub mod scenario;
pub mod sensors;
pub mod stepper;
pub mod tire;
pub mod validate;
pub mod vehicle;

pub use bench::InertiaMode;
pub use params::SimParams;
pub use scenario::{prepare, simulate, Finished, Outcome, Prepared, Rig, Scenario, Surface};
