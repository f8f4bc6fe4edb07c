//! Gaps judged where they matter (docs/figures.md, "Gaps"). Ingest bridges every gap and records it
//! in [`Run::gaps`]; here each stop and each brake event looks at the gaps in the channels its
//! figures need, over the time they need them. A gap no longer than `MetricsConfig::max_gap_s` is
//! bridged, with a note on each figure that needs the channel; a longer one voids those figures
//! (null, the note saying which channel, from when to when). A gap in a channel no figure needs
//! there is a note under `gaps`; a gap outside every stop and event is only in the ingest note.
//!
//! | channel | over | voids (stop) | voids (event) |
//! |---|---|---|---|
//! | reference speed or time base | t0 − v0 fit .. t0 | v0 | v0 |
//! | reference speed or time base | t0 − v0 fit .. end + crossing fit | every other figure | every speed figure |
//! | onset channel | a gap holding t0 | v0, time, distance, corrected distance, mean deceleration, MFDD, coordination time | v0, duration, distance, deceleration, energy |
//! | release channel | a gap holding the release | — | v at release, duration, distance, deceleration, energy |
//! | wheel speed | the 40→20 km/h window | that wheel's slip; the headline slip when it is that wheel or the mean | — |
//! | `distance_m` | the stop or event | distance, corrected distance, MFDD | distance |

use std::collections::BTreeMap;

use super::adhesion::Window;
use super::bridging::StopBounds;
use super::figure::{figure, FIGURES};
use super::{add_note, EventMetrics, StopMetrics};
use crate::metrics_config::{MetricsConfig, WheelChoice};
use crate::run::{Gap, Run, Signal, Wheel};
use crate::stops::{Applications, Event, Reference, Stop};

/// Every figure of a stop a gap can void but v0, as note keys: the figures with a
/// [`Figure::slot`](super::figure::Figure::slot) and each wheel's slip figures.
fn stop_figures_but_v0() -> Vec<String> {
    let figures = FIGURES
        .iter()
        .filter(|f| f.slot.is_some() && f.key != "v0_kmh")
        .map(|f| f.key.to_string());
    figures
        .chain(Wheel::ALL.map(|w| format!("wheels.{w}")))
        .collect()
}

/// The figures of a stop measured from t0 or scaled by v0 = v(t0).
const STOP_TIMING: [&str; 7] = [
    "v0_kmh",
    "braking_time_s",
    "braking_distance_m",
    "corrected_distance_m",
    "mean_decel_mps2",
    "mfdd_mps2",
    "coordination_time_s",
];

/// The figures of an event that take the speed at onset or release, or the distance.
const EVENT_SPEED_FIGURES: [&str; 4] = [
    "v_release_kmh",
    "distance_m",
    "mean_decel_mps2",
    "energy_j_per_kg",
];

/// When a need meets a gap.
#[derive(Debug, Clone, Copy)]
enum During {
    /// Anywhere in `[from, to]`.
    Overlaps(f64, f64),
    /// A gap that holds this time (a crossing interpolated across it, or a held signal's edge seen
    /// at its end).
    Holds(f64),
}

impl During {
    fn meets(self, gap: &Gap) -> bool {
        match self {
            During::Overlaps(from, to) => gap.from_s < to && gap.to_s > from,
            During::Holds(t) => gap.from_s < t && t <= gap.to_s,
        }
    }
}

/// Figures that need a channel (`None`: the time base) over some time.
struct Need {
    channels: Vec<Option<Signal>>,
    during: During,
    /// What the channel is to these figures, for the notes: "the reference speed".
    role: String,
    figures: Vec<String>,
    /// The reference speed during the braking: a long gap here may be bridged within its worst
    /// case ([`super::bridging`]).
    bounded: bool,
}

/// What one gap is to one figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Length {
    /// Not longer than `--max-gap`: bridged.
    Short,
    /// Longer, but the figure's worst case from it is within `--max-gap-error`: bridged.
    Bounded,
    /// Longer, with a worst case past `--max-gap-error`: voids the figure.
    TooUncertain,
    /// Longer, and not bounded: voids the figure.
    Long,
}

/// The bounds of one stop's long reference gaps, and how to read its figures, for [`judge`].
struct Bounding<'a> {
    bounds: &'a StopBounds,
    value: &'a dyn Fn(&str) -> Option<f64>,
    max_error_pct: f64,
}

impl Bounding<'_> {
    /// The figure's worst-case error from the bounded gaps, when it is within the share allowed.
    fn within(&self, figure: &str) -> Option<f64> {
        let error = *self.bounds.error.get(figure)?;
        let value = (self.value)(share_of(figure))?;
        (error <= self.max_error_pct / 100.0 * value.abs()).then_some(error)
    }
}

/// What the gaps do to one stop's or event's figures.
#[derive(Debug, Default)]
pub struct Verdicts {
    /// Figures voided, with the reasons.
    void: BTreeMap<String, Vec<String>>,
    /// Figures computed across short gaps, with what was bridged.
    bridged: BTreeMap<String, Vec<String>>,
    /// Gaps inside the stop or event in channels no figure needs there.
    unneeded: Vec<String>,
    /// Figures bridged across long gaps within their worst case: that worst case, which joins
    /// their uncertainty.
    bounded: BTreeMap<String, f64>,
}

fn channel_name(signal: Option<Signal>) -> String {
    match signal {
        Some(s) => s.canonical(),
        None => "the time base".to_string(),
    }
}

/// The gaps of one kind, said in one note: one gap from when to when, several by their count and
/// the longest (a log that drops frames all the time gets one line per channel, not hundreds).
fn say(
    gaps: &[&Gap],
    one: impl Fn(&Gap) -> String,
    several: impl Fn(usize, &Gap) -> String,
) -> String {
    let longest = gaps
        .iter()
        .max_by(|a, b| a.duration_s().total_cmp(&b.duration_s()))
        .expect("at least one gap");
    if gaps.len() == 1 {
        one(longest)
    } else {
        several(gaps.len(), longest)
    }
}

/// "… bridged across a 0.150 s gap from … to …", or across several.
fn bridged(gaps: &[&Gap], name: &str, role: &str) -> String {
    say(
        gaps,
        |g| {
            format!(
                "{name} ({role}) bridged across a {:.3} s gap from {:.3} s to {:.3} s",
                g.duration_s(),
                g.from_s,
                g.to_s
            )
        },
        |n, g| {
            format!("{name} ({role}) bridged across {n} gaps, the longest {:.3} s from {:.3} s to {:.3} s", g.duration_s(), g.from_s, g.to_s)
        },
    )
}

fn judge(
    gaps: &[Gap],
    needs: &[Need],
    span: (f64, f64),
    what: &str,
    cfg: &MetricsConfig,
    bounding: Option<&Bounding>,
) -> Verdicts {
    // (figure, channel, role, length) → the gaps; the channels no figure needs → their gaps.
    let mut met: BTreeMap<(String, String, String, Length), Vec<&Gap>> = BTreeMap::new();
    let mut unneeded: BTreeMap<String, Vec<&Gap>> = BTreeMap::new();
    let mut bounded: BTreeMap<String, f64> = BTreeMap::new();
    for gap in gaps {
        let name = channel_name(gap.signal);
        let long = gap.duration_s() > cfg.max_gap_s;
        let mut needed = false;
        for need in needs
            .iter()
            .filter(|n| n.channels.contains(&gap.signal) && n.during.meets(gap))
        {
            needed = true;
            for figure in &need.figures {
                let covered = bounding.filter(|b| need.bounded && b.bounds.covers(gap));
                let length = match (long, covered) {
                    (false, _) => Length::Short,
                    (true, None) => Length::Long,
                    (true, Some(b)) => match b.within(figure) {
                        Some(error) => {
                            bounded.insert(figure.clone(), error);
                            Length::Bounded
                        }
                        None => Length::TooUncertain,
                    },
                };
                met.entry((figure.clone(), name.clone(), need.role.clone(), length))
                    .or_default()
                    .push(gap);
            }
        }
        if !needed && gap.from_s < span.1 && gap.to_s > span.0 {
            unneeded.entry(name).or_default().push(gap);
        }
    }
    let max = cfg.max_gap_s;
    let mut verdicts = Verdicts::default();
    // A figure voided by one gap is not bridged by another's bound.
    let void_keys: Vec<String> = met
        .keys()
        .filter(|k| matches!(k.3, Length::Long | Length::TooUncertain))
        .map(|k| k.0.clone())
        .collect();
    for ((figure, name, role, length), gaps) in met {
        let text = match length {
            Length::Long | Length::TooUncertain => {
                let why = if gaps[0].signal.is_none() {
                    " (the reference channel's frames dropped out)"
                } else {
                    ""
                };
                let worst = if length == Length::TooUncertain {
                    let covered =
                        bounding.is_some_and(|b| b.bounds.among(&gaps).any(|e| e.cover.is_some()));
                    let keeps = if covered {
                        "within the spread of the other speed channels' shape and "
                    } else {
                        ""
                    };
                    format!(
                        "; a braking across it that keeps {keeps}to the deceleration around it can move the figure by more than the {} % bridged (--max-gap-error)",
                        cfg.max_gap_error_pct
                    )
                } else {
                    String::new()
                };
                say(
                    &gaps,
                    |g| {
                        format!(
                            "{name} ({role}) has no samples from {:.3} s to {:.3} s{why}: a gap of {:.3} s, longer than the {max} s bridged (--max-gap){worst}",
                            g.from_s,
                            g.to_s,
                            g.duration_s()
                        )
                    },
                    |n, g| {
                        format!(
                            "{name} ({role}) has {n} gaps longer than the {max} s bridged (--max-gap){why}, the longest {:.3} s from {:.3} s to {:.3} s{worst}",
                            g.duration_s(),
                            g.from_s,
                            g.to_s
                        )
                    },
                )
            }
            Length::Bounded => {
                let b = bounding.expect("a bounded gap has bounds");
                let hardest = b
                    .bounds
                    .among(&gaps)
                    .map(|e| e.decel_max_mps2)
                    .fold(0.0, f64::max);
                let error = bounded.get(&figure).copied().unwrap_or(0.0);
                let unit = figure_unit(&figure);
                let share = (b.value)(share_of(&figure)).map_or(String::new(), |v| {
                    format!(" ({:.2} % of it)", 100.0 * error / v.abs().max(1e-300))
                });
                let what = bridged(&gaps, &name, &role);
                let moves = if error <= 1e-12 {
                    "the figure is the same on every braking the gap allows".to_string()
                } else {
                    format!(
                        "the figure moves by at most {}{unit}{share}, within the {} % allowed (--max-gap-error); its uncertainty includes that bound / √3",
                        crate::number::significant(error, 3),
                        cfg.max_gap_error_pct
                    )
                };
                let covered: Vec<&super::bridging::CoverShape> = b
                    .bounds
                    .among(&gaps)
                    .filter_map(|e| e.cover.as_ref())
                    .collect();
                let (shape, inside) = match covered.first() {
                    None => (String::new(), String::new()),
                    Some(first) => {
                        let channels: Vec<String> =
                            first.channels.iter().map(|c| c.canonical()).collect();
                        let spread = covered.iter().map(|c| c.spread_mps).fold(0.0, f64::max);
                        (
                            format!(
                                "{} with the shape of {} (their mean, offset to meet it at both ends)",
                                if covered.len() == gaps.len() { "" } else { " in part" },
                                channels.join(", ")
                            ),
                            format!("within ±{spread:.3} m/s of that shape (the most their difference strayed around the gap) and "),
                        )
                    }
                };
                format!(
                    "{what}{shape}, longer than {max} s (--max-gap) but within its worst case: {inside}braked at between 0 and {hardest:.2} m/s² inside ({} × the hardest around it), {moves}",
                    super::bridging::DECEL_FACTOR
                )
            }
            Length::Short => bridged(&gaps, &name, &role),
        };
        let target = if matches!(length, Length::Long | Length::TooUncertain) {
            &mut verdicts.void
        } else {
            &mut verdicts.bridged
        };
        target.entry(figure).or_default().push(text);
    }
    bounded.retain(|figure, _| !void_keys.contains(figure));
    verdicts.bounded = bounded;
    for (name, gaps) in unneeded {
        let text = say(
            &gaps,
            |g| {
                format!(
                    "{name} has no samples from {:.3} s to {:.3} s ({:.3} s) in this {what}",
                    g.from_s,
                    g.to_s,
                    g.duration_s()
                )
            },
            |n, g| {
                format!("{name} has {n} gaps in this {what}, the longest {:.3} s from {:.3} s to {:.3} s", g.duration_s(), g.from_s, g.to_s)
            },
        );
        verdicts
            .unneeded
            .push(format!("{text}; no figure needs it there"));
    }
    verdicts
}

/// The figure a figure's error is a share of: the end of a stop is a time on the log's clock,
/// its error a share of the braking time.
fn share_of(figure: &str) -> &str {
    if figure == "t_end_s" {
        "braking_time_s"
    } else {
        figure
    }
}

/// A figure's unit after a number (` m`, ` s`; a wheel's slip ` %`).
fn figure_unit(key: &str) -> String {
    let unit = if key.starts_with("wheels.") {
        "%"
    } else {
        figure(key).map_or("", |f| f.unit)
    };
    match unit {
        "" | "ε" | "z_AL" | "k" => String::new(),
        u => format!(" {u}"),
    }
}

fn reference_channels(reference: &Reference) -> Vec<Option<Signal>> {
    std::iter::once(None)
        .chain(reference.channels.iter().map(|&s| Some(s)))
        .collect()
}

fn strings(keys: &[&str]) -> Vec<String> {
    keys.iter().map(|k| k.to_string()).collect()
}

/// The gaps that matter to one stop. `window` is its 40→20 km/h window, if it has one; `bounds`
/// the worst cases of its long reference gaps ([`super::bridging`]), with `metrics` its figures.
#[allow(clippy::too_many_arguments)]
pub fn judge_stop(
    run: &Run,
    reference: &Reference,
    found: &Applications,
    stop: &Stop,
    window: Option<Window>,
    cfg: &MetricsConfig,
    bounds: Option<&StopBounds>,
    metrics: &StopMetrics,
) -> Verdicts {
    let t_last = run.time_s[run.time_s.len() - 1];
    let t0 = stop.t0_s;
    let span = (
        t0 - cfg.v0_fit_s,
        stop.t_end_s.map_or(t_last, |t| t + cfg.crossing_fit_s),
    );
    let mut needs = vec![
        Need {
            channels: reference_channels(reference),
            during: During::Overlaps(t0 - cfg.v0_fit_s, t0),
            role: "the reference speed".into(),
            figures: strings(&["v0_kmh"]),
            bounded: false,
        },
        Need {
            channels: reference_channels(reference),
            during: During::Overlaps(span.0, span.1),
            role: "the reference speed".into(),
            figures: stop_figures_but_v0(),
            bounded: true,
        },
    ];
    // An onset at the onset channel's first sample sits at the end of the gap its late start leaves:
    // that gap is what the onset's uncertainty already says (see `Stop::onset_note`).
    if stop.onset_note.is_none() {
        needs.push(Need {
            channels: found.onset_channels.iter().map(|&s| Some(s)).collect(),
            during: During::Holds(t0),
            role: "the onset signal, at t0".into(),
            figures: strings(&STOP_TIMING),
            bounded: false,
        });
    }
    if let Some(w) = window {
        for wheel in Wheel::ALL {
            let mut figures = vec![format!("wheels.{wheel}")];
            if matches!(cfg.wheel, WheelChoice::Mean) || cfg.wheel == WheelChoice::One(wheel) {
                figures.extend(strings(&["slip_rms_pct", "slip_optimal_pct"]));
            }
            needs.push(Need {
                channels: vec![Some(Signal::WheelSpeed(wheel))],
                during: During::Overlaps(w.t40_s, w.t20_s),
                role: format!("wheel {wheel}'s speed, in the 40→20 km/h window"),
                figures,
                bounded: false,
            });
        }
    }
    if run.has(Signal::Distance) {
        needs.push(Need {
            channels: vec![Some(Signal::Distance)],
            during: During::Overlaps(span.0, span.1),
            role: "the distance channel".into(),
            figures: strings(&["braking_distance_m", "corrected_distance_m", "mfdd_mps2"]),
            bounded: false,
        });
    }
    let value = |key: &str| metrics.value_of(key);
    let bounding = bounds.map(|bounds| Bounding {
        bounds,
        value: &value,
        max_error_pct: cfg.max_gap_error_pct,
    });
    judge(&run.gaps, &needs, span, "stop", cfg, bounding.as_ref())
}

/// The gaps that matter to one brake event.
pub fn judge_event(
    run: &Run,
    reference: &Reference,
    found: &Applications,
    event: &Event,
    cfg: &MetricsConfig,
) -> Verdicts {
    let (t0, t_release) = (event.t0_s, event.release_s);
    let span = (t0 - cfg.v0_fit_s, t_release);
    let mut needs = vec![
        Need {
            channels: reference_channels(reference),
            during: During::Overlaps(span.0, t0),
            role: "the reference speed".into(),
            figures: strings(&["v0_kmh"]),
            bounded: false,
        },
        Need {
            channels: reference_channels(reference),
            during: During::Overlaps(span.0, span.1),
            role: "the reference speed".into(),
            figures: strings(&EVENT_SPEED_FIGURES),
            bounded: false,
        },
        Need {
            channels: if event.onset_note.is_none() {
                found.onset_channels.iter().map(|&s| Some(s)).collect()
            } else {
                Vec::new()
            },
            during: During::Holds(t0),
            role: "the onset signal, at t0".into(),
            figures: strings(&[
                "v0_kmh",
                "duration_s",
                "distance_m",
                "mean_decel_mps2",
                "energy_j_per_kg",
            ]),
            bounded: false,
        },
        Need {
            channels: found.release_channels.iter().map(|&s| Some(s)).collect(),
            during: During::Holds(t_release),
            role: "the release signal, at the release".into(),
            figures: strings(&[
                "v_release_kmh",
                "duration_s",
                "distance_m",
                "mean_decel_mps2",
                "energy_j_per_kg",
            ]),
            bounded: false,
        },
    ];
    if run.has(Signal::Distance) {
        needs.push(Need {
            channels: vec![Some(Signal::Distance)],
            during: During::Overlaps(span.0, span.1),
            role: "the distance channel".into(),
            figures: strings(&["distance_m"]),
            bounded: false,
        });
    }
    judge(&run.gaps, &needs, span, "brake event", cfg, None)
}

impl Verdicts {
    /// Null the voided figures and write every verdict into the notes. `take(key)` nulls a figure
    /// and says whether it had a value.
    fn apply(
        self,
        notes: &mut BTreeMap<String, String>,
        voided: &mut BTreeMap<String, Vec<String>>,
        mut take: impl FnMut(&str) -> bool,
    ) {
        for (key, reasons) in &self.void {
            // A figure that had a value loses the note on how it was computed; one that was null
            // already keeps its earlier reason. Each reason is said once, with the figures it voids.
            if take(key) {
                notes.remove(key);
            }
            for reason in reasons {
                let figures = voided.entry(reason.clone()).or_default();
                if !figures.contains(key) {
                    figures.push(key.clone());
                }
            }
        }
        for (key, bridged) in &self.bridged {
            if !self.void.contains_key(key) {
                for text in bridged {
                    add_note(notes, key, text.clone());
                }
            }
        }
        for text in self.unneeded {
            add_note(notes, "gaps", text);
        }
    }

    /// Null the stop's voided figures and write every verdict into its notes; a figure bridged
    /// within its worst case takes that bound / √3 into its uncertainty (a uniform distribution
    /// over ± the bound), in quadrature.
    pub fn apply_to_stop(self, m: &mut StopMetrics) {
        for (key, error) in &self.bounded {
            let key = if key.starts_with("wheels.") {
                format!("{key}.slip_rms_pct")
            } else {
                key.clone()
            };
            if let Some(u) = m.uncertainty.get_mut(&key) {
                *u = u.hypot(error / 3f64.sqrt());
            }
        }
        let (mut notes, mut voided) = (std::mem::take(&mut m.notes), std::mem::take(&mut m.voided));
        self.apply(&mut notes, &mut voided, |key| {
            if let Some(wheel) = key.strip_prefix("wheels.") {
                return Wheel::parse(wheel)
                    .and_then(|w| m.wheels.get_mut(&w))
                    .is_some_and(|f| f.take().is_some());
            }
            let slot = figure(key)
                .and_then(|f| f.slot)
                .unwrap_or_else(|| unreachable!("no stop figure {key}"));
            slot(m).take().is_some()
        });
        m.notes = notes;
        m.voided = voided;
    }

    /// Null the event's voided figures and write every verdict into its notes.
    pub fn apply_to_event(self, m: &mut EventMetrics) {
        let (mut notes, mut voided) = (std::mem::take(&mut m.notes), std::mem::take(&mut m.voided));
        self.apply(&mut notes, &mut voided, |key| {
            let slot = match key {
                "v0_kmh" => &mut m.v0_kmh,
                "v_release_kmh" => &mut m.v_release_kmh,
                "duration_s" => &mut m.duration_s,
                "distance_m" => &mut m.distance_m,
                "mean_decel_mps2" => &mut m.mean_decel_mps2,
                "energy_j_per_kg" => &mut m.energy_j_per_kg,
                other => unreachable!("no event figure {other}"),
            };
            slot.take().is_some()
        });
        m.notes = notes;
        m.voided = voided;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gap(signal: Option<Signal>, from_s: f64, to_s: f64) -> Gap {
        Gap {
            signal,
            from_s,
            to_s,
        }
    }

    fn need(channel: Signal, during: During, figures: &[&str]) -> Need {
        Need {
            channels: vec![Some(channel)],
            during,
            role: "test".into(),
            figures: strings(figures),
            bounded: false,
        }
    }

    #[test]
    fn long_gaps_void_short_ones_bridge_and_others_are_noted() {
        let cfg = MetricsConfig::default();
        let needs = [
            need(
                Signal::VehicleSpeed,
                During::Overlaps(1.0, 5.0),
                &["a", "b"],
            ),
            need(Signal::PedalForce, During::Holds(1.0), &["b", "c"]),
        ];
        let gaps = [
            gap(Some(Signal::VehicleSpeed), 2.0, 2.5), // long, inside: voids a and b
            gap(Some(Signal::VehicleSpeed), 3.0, 3.1), // short: bridges a and b
            gap(Some(Signal::PedalForce), 0.9, 1.0), // short, holds t0 at its end: bridges b and c
            gap(Some(Signal::PedalForce), 2.0, 3.0), // long, but not at t0: a note
            gap(Some(Signal::AccelX), 4.0, 6.0),     // no figure needs it: a note
            gap(Some(Signal::VehicleSpeed), 6.0, 9.0), // outside the span: nothing
        ];
        let v = judge(&gaps, &needs, (1.0, 5.0), "stop", &cfg, None);
        assert_eq!(v.void.keys().collect::<Vec<_>>(), ["a", "b"]);
        assert!(
            v.void["a"][0].contains("from 2.000 s to 2.500 s")
                && v.void["a"][0].contains("0.500 s"),
            "{:?}",
            v.void
        );
        assert_eq!(v.bridged.keys().collect::<Vec<_>>(), ["a", "b", "c"]);
        assert_eq!(
            v.bridged["b"].len(),
            2,
            "one note per channel: {:?}",
            v.bridged["b"]
        );
        assert_eq!(v.unneeded.len(), 2, "{:?}", v.unneeded);
    }

    #[test]
    fn many_gaps_of_a_channel_make_one_note() {
        let cfg = MetricsConfig::default();
        let needs = [need(
            Signal::VehicleSpeed,
            During::Overlaps(0.0, 10.0),
            &["a"],
        )];
        let gaps: Vec<Gap> = (0..50)
            .map(|i| {
                gap(
                    Some(Signal::VehicleSpeed),
                    i as f64 * 0.1,
                    i as f64 * 0.1 + 0.04 + 0.001 * i as f64,
                )
            })
            .collect();
        let v = judge(&gaps, &needs, (0.0, 10.0), "stop", &cfg, None);
        assert_eq!(v.bridged["a"], ["vehicle_speed_mps (test) bridged across 50 gaps, the longest 0.089 s from 4.900 s to 4.989 s"]);
    }

    #[test]
    fn a_gap_is_long_only_past_the_configured_length() {
        let needs = [need(
            Signal::VehicleSpeed,
            During::Overlaps(0.0, 10.0),
            &["a"],
        )];
        let gaps = [gap(Some(Signal::VehicleSpeed), 2.0, 2.3)];
        let lenient = MetricsConfig {
            max_gap_s: 0.5,
            ..MetricsConfig::default()
        };
        assert!(judge(&gaps, &needs, (0.0, 10.0), "stop", &lenient, None)
            .void
            .is_empty());
        assert_eq!(
            judge(
                &gaps,
                &needs,
                (0.0, 10.0),
                "stop",
                &MetricsConfig::default(),
                None
            )
            .void
            .len(),
            1
        );
    }
}
