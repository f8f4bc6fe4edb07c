//! The figures of a brake event, an application released before standstill (docs/figures.md,
//! "Figures of a brake event"): from onset to release, the speed at both, duration, distance, mean
//! deceleration and the kinetic energy per unit mass taken out, ½·(v_on² − v_off²). No ECE figure:
//! those are for stops.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{add_note, samples_around};
use crate::run::{Run, Signal, Source};
use crate::signal::{cumulative_integral, integral_at, interp};
use crate::stops::{Applications, Event, OnsetSource, Reference};
use crate::units::mps_to_kmh;

/// Every figure of one brake event. JSON keys are the field names (docs/output.md, "JSON output").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EventMetrics {
    /// The log the event is in (the run's label).
    pub file: String,
    /// 1-based index of the event in its file.
    pub event: usize,
    /// Where the run was driven.
    pub source: Source,
    /// The test condition (`high`, `split`, `low`, ...), when the log names it.
    pub condition: Option<String>,
    /// How the onset was found (as for stops), and how well it is known (s).
    pub onset: OnsetSource,
    /// How well t0 is known, s: 0 for interpolated or exact onsets, one sample period for a sampled
    /// trigger.
    pub onset_uncertainty_s: f64,
    /// Onset, s.
    pub t0_s: f64,
    /// Release, s.
    pub t_release_s: f64,
    /// How well the release is known, s: 0 when interpolated, one sample period for a sampled
    /// trigger.
    pub release_uncertainty_s: f64,
    /// Speed at onset and at release (each from a straight line fitted to the samples before it).
    pub v0_kmh: Option<f64>,
    /// Speed at release, km/h.
    pub v_release_kmh: Option<f64>,
    /// t_release − t0, s.
    pub duration_s: Option<f64>,
    /// Distance travelled from t0 to the release, m.
    pub distance_m: Option<f64>,
    /// (v0 − v_release) / duration; negative when the vehicle gained speed under the brake.
    pub mean_decel_mps2: Option<f64>,
    /// ½·(v0² − v_release²), J/kg (m²/s²): the kinetic energy per unit mass the application took out.
    pub energy_j_per_kg: Option<f64>,
    /// Why a figure is null, and what else is worth knowing, keyed by figure.
    pub notes: BTreeMap<String, String>,
    /// Reasons that void several figures, each said once with the figures it voids.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub voided: BTreeMap<String, Vec<String>>,
}

impl EventMetrics {
    /// The keys of the event's figures that are null.
    pub fn null_figures(&self) -> Vec<String> {
        let figures = [
            ("v0_kmh", self.v0_kmh),
            ("v_release_kmh", self.v_release_kmh),
            ("duration_s", self.duration_s),
            ("distance_m", self.distance_m),
            ("mean_decel_mps2", self.mean_decel_mps2),
            ("energy_j_per_kg", self.energy_j_per_kg),
        ];
        figures
            .iter()
            .filter(|(_, v)| v.is_none())
            .map(|(k, _)| k.to_string())
            .collect()
    }
}

/// The figures of `event`, the `index`-th (1-based) brake event of the run, before its gaps are
/// judged.
pub fn compute(
    run: &Run,
    reference: &Reference,
    event: &Event,
    index: usize,
    found: &Applications,
) -> EventMetrics {
    let duration = event.release_s - event.t0_s;
    let distance = distance_between(run, reference, event.t0_s, event.release_s);
    let (v_on, v_off) = (event.v0_mps, event.v_release_mps);
    let mut notes = BTreeMap::new();
    add_note(
        &mut notes,
        "reference",
        format!("speeds and distance against {}", reference.description),
    );
    if let Some(rule) = &found.release_rule {
        add_note(&mut notes, "release", rule.clone());
    }
    if let Some(note) = &event.onset_note {
        add_note(&mut notes, "onset", note.clone());
    } else if event.onset_uncertainty_s > 0.0 {
        add_note(
            &mut notes,
            "onset",
            format!(
                "t0 from a sampled brake_trigger: known only to one sample period ({:.4} s)",
                event.onset_uncertainty_s
            ),
        );
    }
    EventMetrics {
        file: run.label.clone(),
        event: index,
        source: run.source(),
        condition: run.meta.condition.clone(),
        onset: event.onset,
        onset_uncertainty_s: event.onset_uncertainty_s,
        t0_s: event.t0_s,
        t_release_s: event.release_s,
        release_uncertainty_s: event.release_uncertainty_s,
        v0_kmh: Some(mps_to_kmh(v_on)),
        v_release_kmh: Some(mps_to_kmh(v_off)),
        duration_s: Some(duration),
        distance_m: Some(distance),
        mean_decel_mps2: (duration > 0.0).then(|| (v_on - v_off) / duration),
        energy_j_per_kg: Some(0.5 * (v_on * v_on - v_off * v_off)),
        notes,
        voided: BTreeMap::new(),
    }
}

/// Distance travelled from `from_s` to `to_s`, m: the trapezoid integral of the reference speed
/// (exact between samples), or differences of the log's own distance channel when it has one.
fn distance_between(run: &Run, reference: &Reference, from_s: f64, to_s: f64) -> f64 {
    let window = samples_around(&run.time_s, from_s, to_s);
    let time = &run.time_s[window.clone()];
    if let Some(d) = run.get(Signal::Distance) {
        let d = &d[window];
        return interp(time, d, to_s) - interp(time, d, from_s);
    }
    let speed = &reference.speed_mps[window];
    let cumulative = cumulative_integral(time, speed);
    integral_at(time, speed, &cumulative, to_s) - integral_at(time, speed, &cumulative, from_s)
}
