//! One brake-test log as columns on one time base, SI units inside.

use std::collections::BTreeMap;
use std::fmt;

use serde::{Deserialize, Serialize};

/// The four wheels, always in this order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Wheel {
    Fl,
    Fr,
    Rl,
    Rr,
}

impl Wheel {
    pub const ALL: [Wheel; 4] = [Wheel::Fl, Wheel::Fr, Wheel::Rl, Wheel::Rr];

    pub fn name(self) -> &'static str {
        match self {
            Wheel::Fl => "fl",
            Wheel::Fr => "fr",
            Wheel::Rl => "rl",
            Wheel::Rr => "rr",
        }
    }

    pub fn parse(text: &str) -> Option<Wheel> {
        Wheel::ALL.into_iter().find(|w| w.name() == text)
    }

    pub fn index(self) -> usize {
        self as usize
    }

    pub fn is_left(self) -> bool {
        matches!(self, Wheel::Fl | Wheel::Rl)
    }
}

impl fmt::Display for Wheel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Where a run was driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Source {
    Road,
    Bench,
}

impl Source {
    pub fn name(self) -> &'static str {
        match self {
            Source::Road => "road",
            Source::Bench => "bench",
        }
    }

    pub fn parse(text: &str) -> Option<Source> {
        match text.trim().to_ascii_lowercase().as_str() {
            "road" => Some(Source::Road),
            "bench" => Some(Source::Bench),
            _ => None,
        }
    }
}

impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The physical quantity a signal measures; it fixes the SI unit kept inside a [`Run`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// m/s
    Speed,
    /// N
    Force,
    /// N·m
    Torque,
    /// Pa
    Pressure,
    /// m/s²
    Acceleration,
    /// rad/s
    AngularRate,
    /// m
    Distance,
    /// 0/1, held between samples, never interpolated
    Binary,
}

impl Quantity {
    /// The suffix of the canonical signal name (`vehicle_speed` + `_mps`).
    pub fn si_suffix(self) -> &'static str {
        match self {
            Quantity::Speed => "mps",
            Quantity::Force => "n",
            Quantity::Torque => "nm",
            Quantity::Pressure => "pa",
            Quantity::Acceleration => "mps2",
            Quantity::AngularRate => "rps",
            Quantity::Distance => "m",
            Quantity::Binary => "",
        }
    }
}

/// A canonical signal (docs/signals.md, "Canonical signals").
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Signal {
    VehicleSpeed,
    WheelSpeed(Wheel),
    DrumSpeed(Wheel),
    DrumTorque(Wheel),
    MotorTorque(Wheel),
    BrakeTrigger,
    PedalForce,
    BrakePressure(Wheel),
    AccelX,
    YawRate,
    Distance,
}

impl Signal {
    /// Every canonical signal, in a fixed order (the order of CSV columns brakeval writes).
    pub fn all() -> Vec<Signal> {
        let mut all = vec![Signal::VehicleSpeed];
        all.extend(Wheel::ALL.map(Signal::WheelSpeed));
        all.extend(Wheel::ALL.map(Signal::DrumSpeed));
        all.extend(Wheel::ALL.map(Signal::DrumTorque));
        all.extend(Wheel::ALL.map(Signal::MotorTorque));
        all.push(Signal::BrakeTrigger);
        all.push(Signal::PedalForce);
        all.extend(Wheel::ALL.map(Signal::BrakePressure));
        all.extend([Signal::AccelX, Signal::YawRate, Signal::Distance]);
        all
    }

    /// The name without its unit suffix, e.g. `wheel_speed_fl`.
    pub fn base(self) -> String {
        match self {
            Signal::VehicleSpeed => "vehicle_speed".into(),
            Signal::WheelSpeed(w) => format!("wheel_speed_{w}"),
            Signal::DrumSpeed(w) => format!("drum_speed_{w}"),
            Signal::DrumTorque(w) => format!("drum_torque_{w}"),
            Signal::MotorTorque(w) => format!("motor_torque_{w}"),
            Signal::BrakeTrigger => "brake_trigger".into(),
            Signal::PedalForce => "pedal_force".into(),
            Signal::BrakePressure(w) => format!("brake_pressure_{w}"),
            Signal::AccelX => "accel_x".into(),
            Signal::YawRate => "yaw_rate".into(),
            Signal::Distance => "distance".into(),
        }
    }

    /// The canonical name, e.g. `wheel_speed_fl_mps`.
    pub fn canonical(self) -> String {
        match self.quantity() {
            Quantity::Binary => self.base(),
            q => format!("{}_{}", self.base(), q.si_suffix()),
        }
    }

    pub fn quantity(self) -> Quantity {
        match self {
            Signal::VehicleSpeed | Signal::WheelSpeed(_) | Signal::DrumSpeed(_) => Quantity::Speed,
            Signal::DrumTorque(_) | Signal::MotorTorque(_) => Quantity::Torque,
            Signal::BrakeTrigger => Quantity::Binary,
            Signal::PedalForce => Quantity::Force,
            Signal::BrakePressure(_) => Quantity::Pressure,
            Signal::AccelX => Quantity::Acceleration,
            Signal::YawRate => Quantity::AngularRate,
            Signal::Distance => Quantity::Distance,
        }
    }

    /// Look a signal up by its base name (`wheel_speed_fl`).
    pub fn from_base(base: &str) -> Option<Signal> {
        Signal::all().into_iter().find(|s| s.base() == base)
    }

    /// Look a signal up by its canonical name (`wheel_speed_fl_mps`).
    pub fn from_canonical(name: &str) -> Option<Signal> {
        Signal::all().into_iter().find(|s| s.canonical() == name)
    }

    /// Wheel speeds may come as angular speeds and need the dynamic radius.
    pub fn is_wheel_speed(self) -> bool {
        matches!(self, Signal::WheelSpeed(_))
    }
}

impl fmt::Display for Signal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.canonical())
    }
}

/// The highest friction coefficient brakeval accepts anywhere (a log's `mu`, `--mu`, a mapping,
/// a simulated surface, a friction utilisation): a racing tyre on dry asphalt reaches about 1.3;
/// a larger value is a typing error, not a road.
pub const MAX_FRICTION: f64 = 1.5;

/// Whether `k` can be a friction coefficient: in (0, [`MAX_FRICTION`]] (NaN is not).
pub fn is_friction_coefficient(k: f64) -> bool {
    k > 0.0 && k <= MAX_FRICTION
}

/// Peak adhesion coefficient of the surface under each wheel (fl, fr, rl, rr).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceMu(pub [f64; 4]);

impl SurfaceMu {
    pub fn uniform(mu: f64) -> Self {
        SurfaceMu([mu; 4])
    }

    /// The single k of the surface, or `None` on split-μ (left and right differ).
    pub fn uniform_value(&self) -> Option<f64> {
        let first = self.0[0];
        self.0.iter().all(|&m| (m - first).abs() < 1e-9).then_some(first)
    }
}

/// What is known about a run besides its signals.
#[derive(Debug, Clone, Default)]
pub struct RunMeta {
    pub source: Option<Source>,
    pub mu: Option<SurfaceMu>,
    /// The test condition (`high`, `split`, `low`, ...), when the log names it.
    pub condition: Option<String>,
    /// Everything else found in the log's metadata, kept as text.
    pub tags: BTreeMap<String, String>,
}

/// A stretch where a channel had no sample: frames a logger dropped, blank CSV cells, a channel
/// that starts late or ends early. Ingest bridges it on the time base (linearly for continuous
/// signals, held for binary ones) so that every column stays finite, and records it here; the
/// metrics decide, stop by stop, whether it matters (docs/figures.md, "Gaps").
#[derive(Debug, Clone, PartialEq)]
pub struct Gap {
    /// The channel; `None` when the time base itself has the gap (the reference channel's own
    /// samples stopped, so every channel is bridged there).
    pub signal: Option<Signal>,
    /// The last sample before the gap and the first after it, s; the log's first or last time
    /// when the channel starts late or ends early.
    pub from_s: f64,
    pub to_s: f64,
}

impl Gap {
    pub fn duration_s(&self) -> f64 {
        self.to_s - self.from_s
    }
}

/// One log: every signal on the common time base `time_s`, in SI units.
#[derive(Debug, Clone, Default)]
pub struct Run {
    /// Where the run came from (a file path), for messages.
    pub label: String,
    pub time_s: Vec<f64>,
    pub signals: BTreeMap<Signal, Vec<f64>>,
    /// Brake-trigger rising edges known at their own timestamps (MCAP `/brake` messages,
    /// a `brake_trigger_time_s` column). Exact, unlike a sampled `brake_trigger`.
    pub trigger_events_s: Vec<f64>,
    pub meta: RunMeta,
    /// Channels outside the canonical set (the simulator's ABS state, virtual speed), by name, on
    /// the same time base: written to logs, not read by the metrics.
    pub extra: BTreeMap<String, Vec<f64>>,
    /// What ingest noticed and repaired, for the output's notes.
    pub ingest_notes: Vec<String>,
    /// Where channels had no samples (bridged on the time base), in time order per channel.
    pub gaps: Vec<Gap>,
}

impl Run {
    pub fn get(&self, signal: Signal) -> Option<&[f64]> {
        self.signals.get(&signal).map(|v| v.as_slice())
    }

    pub fn has(&self, signal: Signal) -> bool {
        self.signals.contains_key(&signal)
    }

    pub fn len(&self) -> usize {
        self.time_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.time_s.is_empty()
    }

    /// The source from metadata, else inferred: drum speeds mean a bench run.
    pub fn source(&self) -> Source {
        self.meta.source.unwrap_or_else(|| {
            if Wheel::ALL.iter().any(|&w| self.has(Signal::DrumSpeed(w))) {
                Source::Bench
            } else {
                Source::Road
            }
        })
    }

    /// Median sample period, s.
    pub fn sample_period_s(&self) -> f64 {
        crate::signal::median_step(&self.time_s)
    }
}
