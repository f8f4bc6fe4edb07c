//! Settings of the metric engine, with the defaults of docs/figures.md ("Settings").

use crate::run::Wheel;

/// The longest gap in a channel a figure needs that is bridged (with a note on the figure) by
/// default; a longer one voids the figures that need the channel, in the stops it falls in
/// (`MetricsConfig::max_gap_s`, `--max-gap`). Ingest itself never fails on a gap.
pub const MAX_GAP_S: f64 = 0.2;

/// Which wheel the headline slip figures take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WheelChoice {
    /// The mean of the wheels present.
    Mean,
    /// One wheel's own figures.
    One(Wheel),
}

impl WheelChoice {
    /// The name as the command line and the outputs spell it: `mean` or `fl`..`rr`.
    pub fn name(self) -> &'static str {
        match self {
            WheelChoice::Mean => "mean",
            WheelChoice::One(w) => w.name(),
        }
    }
}

impl std::fmt::Display for WheelChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for WheelChoice {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        match text {
            "mean" => Ok(WheelChoice::Mean),
            _ => Wheel::parse(text)
                .map(WheelChoice::One)
                .ok_or_else(|| format!("`{text}` is not mean, fl, fr, rl or rr")),
        }
    }
}

// As its name, `mean` or `fl`..`rr`, as the JSON and CSV show it.
impl serde::Serialize for WheelChoice {
    fn serialize<S: serde::Serializer>(
        &self,
        serializer: S,
    ) -> std::result::Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl<'de> serde::Deserialize<'de> for WheelChoice {
    fn deserialize<D: serde::Deserializer<'de>>(
        deserializer: D,
    ) -> std::result::Result<Self, D::Error> {
        let text = String::deserialize(deserializer)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// Which channel the peak deceleration and the coordination time are read from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecelSource {
    /// The reference speed, differentiated.
    Speed,
    /// The longitudinal accelerometer `accel_x_mps2` (deceleration = −accel_x).
    Accel,
}

impl DecelSource {
    /// The name as the command line and the notes spell it: `speed` or `accel`.
    pub fn name(self) -> &'static str {
        match self {
            DecelSource::Speed => "speed",
            DecelSource::Accel => "accel",
        }
    }
}

/// Settings of the metric engine; `Default` gives the defaults of docs/figures.md ("Settings").
#[derive(Debug, Clone, PartialEq)]
pub struct MetricsConfig {
    /// A stop ends when the reference speed falls below this, km/h.
    pub stop_speed_kmh: f64,
    /// Time stops by the fall through this speed when the log has no brake signal, km/h.
    pub start_speed_kmh: Option<f64>,
    /// Pedal force that marks brake onset, N.
    pub pedal_threshold_n: f64,
    /// Brake pressure that marks brake onset, Pa.
    pub pressure_threshold_pa: f64,
    /// MFDD window: from `v_b = mfdd_from · v0` to `v_e = mfdd_to · v0`.
    pub mfdd_from: f64,
    /// End of the MFDD window, as a fraction of v0 (see `mfdd_from`).
    pub mfdd_to: f64,
    /// Nominal speed for the corrected distance, km/h.
    pub v_nom_kmh: Option<f64>,
    /// Peak adhesion coefficient k, overriding the run's metadata.
    pub mu: Option<f64>,
    /// Which wheel the headline slip figures take.
    pub wheel: WheelChoice,
    /// Width of the centred window of the deceleration estimate behind the peak deceleration and
    /// the coordination time, s; `None`: chosen stop by stop from the channel's update rate and
    /// noise (see `metrics::coordination`).
    pub decel_window_s: Option<f64>,
    /// Which channel the peak deceleration and the coordination time are read from.
    pub decel_source: DecelSource,
    /// Half width of the moving average that times level crossings of the speed, s.
    pub smooth_half_width_s: f64,
    /// Half width of the straight-line fit that refines each level crossing, s (0: none).
    pub crossing_fit_s: f64,
    /// Length of the straight-line fit before onset that gives v0, s.
    pub v0_fit_s: f64,
    /// The longest gap in a channel a figure needs that is bridged, with a note, s; a longer one
    /// voids the figures that need the channel in the stop or event it falls in.
    pub max_gap_s: f64,
    /// A longer gap in the reference speed during a braking is bridged all the same for a figure
    /// whose worst-case error from it (`metrics::bridging`) is at most this share of the figure,
    /// %; 0: never.
    pub max_gap_error_pct: f64,
    /// An application released below this speed and followed by standstill without
    /// re-acceleration is a stop, timed to standstill, km/h (a driver who lifts at 2 km/h).
    pub release_speed_kmh: f64,
    /// List sustained decelerations of at least this much, m/s², held at least
    /// [`DECEL_EVENT_MIN_S`], outside every brake application as events with onset `speed`
    /// (an ACC or engine-brake deceleration); `None`: not looked for.
    pub decel_events_mps2: Option<f64>,
}

/// The shortest deceleration listed as an event by `MetricsConfig::decel_events_mps2`, s.
pub const DECEL_EVENT_MIN_S: f64 = 1.0;

impl Default for MetricsConfig {
    fn default() -> Self {
        MetricsConfig {
            stop_speed_kmh: 0.5,
            start_speed_kmh: None,
            pedal_threshold_n: 50.0,
            pressure_threshold_pa: 1.0e5,
            mfdd_from: 0.8,
            mfdd_to: 0.1,
            v_nom_kmh: None,
            mu: None,
            wheel: WheelChoice::Mean,
            decel_window_s: None,
            decel_source: DecelSource::Speed,
            smooth_half_width_s: 0.02,
            crossing_fit_s: 0.1,
            v0_fit_s: 0.1,
            max_gap_s: MAX_GAP_S,
            max_gap_error_pct: 1.0,
            release_speed_kmh: 5.0,
            decel_events_mps2: None,
        }
    }
}
