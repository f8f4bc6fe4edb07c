//! Hostile parameter files: every field of every section of `--params FILE.toml`, set to values
//! no vehicle has (NaN, ±∞, −1, 0, 1e−300, ±1e300, …), is either refused at load with a message
//! naming its section and field, or simulated without a panic and with finite figures.
//!
//! The fields are not listed here: they are found by serialising `SimParams::default()` to a TOML
//! table and walking it, so a field added later is covered without touching this file.

mod common;

use std::panic::{catch_unwind, AssertUnwindSafe};

use brakeval::metrics_config::MetricsConfig;
use brakeval::run::Run;
use brakeval::sim::cycle::Schedule;
use brakeval::sim::{simulate, InertiaMode, Rig, Scenario, SimParams, Surface};
use common::{assert_bad, brakeval, path_str, scratch};
use toml::{Table, Value};

const FLOATS: [f64; 8] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    -1.0,
    0.0,
    1e-300,
    1e300,
    -1e300,
];
const INTEGERS: [i64; 4] = [-1, 0, i64::MAX, i64::MIN];

/// The defaults as a TOML table. Optional fields are absent from a serialised default, so they
/// are given a valid value first; `placement_angles_deg` is the only one.
fn walked_table() -> Table {
    let mut p = SimParams::default();
    p.bench.placement_angles_deg = Some([30.0; 4]);
    Table::try_from(&p).expect("the parameters serialise to a TOML table")
}

/// How a value is written in a case's label.
fn show(v: &Value) -> String {
    match v {
        Value::Float(x) => format!("{x:e}"),
        Value::Array(a) if a.len() > 4 => format!("[{} values]", a.len()),
        Value::Array(a) => format!("[{}]", a.iter().map(show).collect::<Vec<_>>().join(", ")),
        other => other.to_string(),
    }
}

/// The hostile values for one field, from its default.
fn hostile_values(default: &Value) -> Vec<Value> {
    let floats = || FLOATS.iter().map(|&x| Value::Float(x));
    match default {
        Value::Float(_) => floats().collect(),
        Value::Integer(_) => INTEGERS.iter().map(|&i| Value::Integer(i)).collect(),
        Value::Boolean(b) => vec![Value::Boolean(!b)],
        Value::Array(items) => {
            let mut out = vec![Value::Array(Vec::new())];
            for h in floats() {
                // One bad element among good ones, and all of them bad.
                let mut one = items.clone();
                if let Some(first) = one.first_mut() {
                    *first = h.clone();
                }
                out.push(Value::Array(one));
                out.push(Value::Array(vec![h; items.len().max(1)]));
            }
            // Too many elements, and one too few.
            let first = items.first().cloned().unwrap_or(Value::Float(1.0));
            out.push(Value::Array(vec![first.clone(); 17]));
            out.push(Value::Array(vec![first; 1000]));
            if items.len() > 1 {
                out.push(Value::Array(items[1..].to_vec()));
            }
            out
        }
        _ => Vec::new(),
    }
}

/// One hostile case: the defaults with one field replaced.
struct Case {
    section: String,
    field: String,
    value: Value,
}

impl Case {
    fn label(&self) -> String {
        format!("{}.{} = {}", self.section, self.field, show(&self.value))
    }

    /// The parameter file's text.
    fn toml(&self, defaults: &Table) -> String {
        let mut table = defaults.clone();
        let section = table
            .entry(self.section.clone())
            .or_insert_with(|| Value::Table(Table::new()));
        section
            .as_table_mut()
            .expect("a section is a table")
            .insert(self.field.clone(), self.value.clone());
        toml::to_string(&table).expect("the case serialises")
    }
}

fn cases() -> Vec<Case> {
    let mut out = Vec::new();
    for (section, fields) in walked_table() {
        let Value::Table(fields) = fields else {
            panic!("[{section}] is not a table")
        };
        for (field, default) in fields {
            let values = hostile_values(&default);
            assert!(
                !values.is_empty(),
                "no hostile values for {section}.{field} = {default}"
            );
            // A value of the wrong type, whatever the field.
            out.push(Case {
                section: section.clone(),
                field: field.clone(),
                value: Value::String("x".into()),
            });
            for value in values {
                out.push(Case {
                    section: section.clone(),
                    field: field.clone(),
                    value,
                });
            }
        }
    }
    out
}

/// A short trace for the cycle driver: away from rest to 20 km/h, held, and back to rest.
fn short_cycle() -> Schedule {
    let v = 20.0 / 3.6;
    Schedule::from_samples(
        "short",
        vec![0.0, 0.5, 2.0, 2.5, 4.0, 4.5],
        vec![0.0, 0.0, v, v, 0.0, 0.0],
    )
    .unwrap()
}

/// The short runs every accepted parameter set is simulated in: each rig, each inertia mode, each
/// surface (from 45 km/h, so that every figure of the 40→20 km/h window is measured), and the
/// cycle driver on the road and on the bench.
fn scenarios() -> Vec<(&'static str, Scenario)> {
    let stop = Scenario {
        v0_kmh: 45.0,
        trigger_s: 0.1,
        rate_hz: 100.0,
        max_time_s: 8.0,
        ..Scenario::default()
    };
    let cycle = Scenario {
        cycle: Some(short_cycle()),
        rate_hz: 100.0,
        ..stop.clone()
    };
    vec![
        (
            "road split",
            Scenario {
                rig: Rig::Road,
                surface: Surface::Split,
                ..stop.clone()
            },
        ),
        (
            "bench em split",
            Scenario {
                rig: Rig::Bench(InertiaMode::Em),
                surface: Surface::Split,
                ..stop.clone()
            },
        ),
        (
            "bench coupled high",
            Scenario {
                rig: Rig::Bench(InertiaMode::Coupled),
                surface: Surface::High,
                ..stop.clone()
            },
        ),
        (
            "bench mech low",
            Scenario {
                rig: Rig::Bench(InertiaMode::Mech),
                surface: Surface::Low,
                ..stop.clone()
            },
        ),
        (
            "quarter",
            Scenario {
                rig: Rig::Quarter { equivalent_mu: 0.5 },
                surface: Surface::High,
                ..stop.clone()
            },
        ),
        (
            "road cycle",
            Scenario {
                rig: Rig::Road,
                ..cycle.clone()
            },
        ),
        (
            "bench em cycle",
            Scenario {
                rig: Rig::Bench(InertiaMode::Em),
                ..cycle
            },
        ),
    ]
}

/// The first non-finite sample of a run, if any.
fn non_finite(run: &Run) -> Option<String> {
    if let Some(t) = run.time_s.iter().find(|t| !t.is_finite()) {
        return Some(format!("time {t}"));
    }
    for (signal, values) in &run.signals {
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Some(format!("{signal} = {v}"));
        }
    }
    for (name, values) in &run.extra {
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Some(format!("{name} = {v}"));
        }
    }
    None
}

/// The first non-finite figure of a run's stops, if any (a run without a stop has none).
fn non_finite_figure(run: &Run) -> Option<String> {
    let Ok(stops) = brakeval::metrics::compute(run, &MetricsConfig::default()) else {
        return None;
    };
    for s in &stops {
        let figures = [
            ("t0_s", Some(s.t0_s)),
            ("t_end_s", s.t_end_s),
            ("v0_kmh", s.v0_kmh),
            ("braking_time_s", s.braking_time_s),
            ("braking_distance_m", s.braking_distance_m),
            ("corrected_distance_m", s.corrected_distance_m),
            ("mfdd_mps2", s.mfdd_mps2),
            ("mean_decel_mps2", s.mean_decel_mps2),
            ("peak_decel_mps2", s.peak_decel_mps2),
            ("coordination_time_s", s.coordination_time_s),
            ("z_al", s.z_al),
            ("k", s.k),
            ("adhesion_utilization", s.adhesion_utilization),
            ("slip_rms_pct", s.slip_rms_pct),
            ("slip_optimal_pct", s.slip_optimal_pct),
        ];
        if let Some((name, v)) = figures
            .iter()
            .find_map(|(n, v)| v.filter(|x| !x.is_finite()).map(|x| (n, x)))
        {
            return Some(format!("stop {}: {name} = {v}", s.stop));
        }
        for (wheel, slip) in s.wheels.iter().filter_map(|(w, s)| s.map(|s| (w, s))) {
            if !(slip.slip_rms_pct.is_finite() && slip.slip_optimal_pct.is_finite()) {
                return Some(format!("stop {}: wheel {wheel} slip {slip:?}", s.stop));
            }
        }
    }
    None
}

enum Verdict {
    /// Not read at all: a wrong type or array length, which TOML or serde refuses.
    Unreadable,
    /// Read, and refused by validation.
    Refused,
    /// Accepted, and every scenario ran with finite samples and figures.
    Simulated,
}

/// Loads a case the way `--params` does and, if accepted, runs every scenario on it.
fn judge(
    case: &Case,
    defaults: &Table,
    scenarios: &[(&'static str, Scenario)],
) -> Result<Verdict, String> {
    let text = case.toml(defaults);
    let params: SimParams = match toml::from_str(&text) {
        Ok(p) => p,
        Err(e) => {
            // A value TOML or serde cannot take (wrong type, wrong array length): the message
            // points at the field's line.
            let message = e.to_string();
            return if message.contains(&case.field) {
                Ok(Verdict::Unreadable)
            } else {
                Err(format!("refused without naming the field: {message}"))
            };
        }
    };
    if let Err(message) = params.validate() {
        let named =
            message.contains(&format!("[{}]", case.section)) && message.contains(&case.field);
        return if named {
            Ok(Verdict::Refused)
        } else {
            Err(format!(
                "refused without naming [{}] {}: {message}",
                case.section, case.field
            ))
        };
    }
    for (name, scenario) in scenarios {
        let outcome = catch_unwind(AssertUnwindSafe(|| simulate(&params, scenario)))
            .map_err(|panic| format!("{name}: panicked: {}", panic_message(&panic)))?;
        let run = match outcome {
            Ok(outcome) => outcome.run,
            // The single-wheel test refuses a μ' the bench's angle range cannot give.
            Err(_) if matches!(scenario.rig, Rig::Quarter { .. }) => continue,
            Err(message) => {
                return Err(format!(
                    "{name}: accepted by validation but not simulated: {message}"
                ))
            }
        };
        if let Some(bad) = non_finite(&run) {
            return Err(format!("{name}: non-finite sample {bad}"));
        }
        let figure = catch_unwind(AssertUnwindSafe(|| non_finite_figure(&run)))
            .map_err(|panic| format!("{name}: metrics panicked: {}", panic_message(&panic)))?;
        if let Some(bad) = figure {
            return Err(format!("{name}: non-finite figure {bad}"));
        }
    }
    Ok(Verdict::Simulated)
}

fn panic_message(panic: &Box<dyn std::any::Any + Send>) -> String {
    panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_default()
}

#[test]
fn defaults_are_valid_and_their_short_stops_have_figures() {
    assert_eq!(SimParams::default().validate(), Ok(()));
    let walked: SimParams = toml::from_str(&toml::to_string(&walked_table()).unwrap()).unwrap();
    assert_eq!(walked.validate(), Ok(()));
    // The finite-figure check is not empty: the short stops are stops that metrics measures.
    for (name, scenario) in scenarios().iter().filter(|(_, s)| s.cycle.is_none()) {
        let run = simulate(&SimParams::default(), scenario).unwrap().run;
        let stops = brakeval::metrics::compute(&run, &MetricsConfig::default()).unwrap();
        let figures = stops
            .first()
            .map(|s| [s.braking_distance_m, s.mfdd_mps2, s.slip_rms_pct]);
        assert!(
            figures.is_some_and(|f| f.iter().all(Option::is_some)),
            "{name}: {stops:?}"
        );
    }
}

#[test]
fn every_hostile_value_of_every_field_is_refused_or_simulated() {
    let defaults = Table::try_from(SimParams::default()).unwrap();
    let cases = cases();
    let scenarios = scenarios();
    // Panics are caught and reported below; the default hook would print each one as well.
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(cases.len());
    let verdicts: Vec<Result<Verdict, String>> = std::thread::scope(|scope| {
        let chunk = cases.len().div_ceil(threads);
        let handles: Vec<_> = cases
            .chunks(chunk)
            .map(|part| {
                scope.spawn(|| {
                    part.iter()
                        .map(|c| judge(c, &defaults, &scenarios))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("a worker ran"))
            .collect()
    });
    std::panic::set_hook(hook);

    let mut failures = Vec::new();
    let (mut unreadable, mut refused, mut simulated) = (0, 0, 0);
    for (case, verdict) in cases.iter().zip(verdicts) {
        match verdict {
            Ok(Verdict::Unreadable) => unreadable += 1,
            Ok(Verdict::Refused) => refused += 1,
            Ok(Verdict::Simulated) => simulated += 1,
            Err(why) => failures.push(format!("{}: {why}", case.label())),
        }
    }
    eprintln!(
        "{} hostile (field, value) cases: {unreadable} not read (wrong type or length), {refused} refused by validation, \
         {simulated} simulated in {} scenarios",
        cases.len(),
        scenarios.len()
    );
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// The ends of a field's allowed range, read from the message that refuses `value` in it: the
/// lower end if it is allowed (closed), and the upper one.
fn range_ends(message: &str, section: &str, field: &str) -> Vec<f64> {
    let head = format!("[{section}] {field} = ");
    let Some(line) = message.lines().find(|l| l.starts_with(&head)) else {
        return Vec::new();
    };
    let Some(at) = line.find(" in [").or_else(|| line.find(" in (")) else {
        return Vec::new();
    };
    let closed = line[at..].starts_with(" in [");
    let rest = &line[at + 5..];
    let Some(end) = rest.find(']') else {
        return Vec::new();
    };
    let bounds: Vec<f64> = rest[..end]
        .split(", ")
        .filter_map(|b| b.parse().ok())
        .collect();
    match bounds[..] {
        [lo, hi] if closed => vec![lo, hi],
        [_, hi] => vec![hi],
        _ => Vec::new(),
    }
}

/// Every float field at the ends of its allowed range (others at their defaults): accepted and
/// simulated with finite figures, or refused by a relation with another field that names it.
#[test]
fn every_field_at_the_ends_of_its_range_is_refused_or_simulated() {
    let defaults = Table::try_from(SimParams::default()).unwrap();
    let mut ends = Vec::new();
    for case in cases()
        .into_iter()
        .filter(|c| c.value.as_float() == Some(1e300))
    {
        let params: SimParams = toml::from_str(&case.toml(&defaults)).unwrap();
        let message = params.validate().expect_err("±1e300 is out of every range");
        for end in range_ends(&message, &case.section, &case.field) {
            ends.push(Case {
                section: case.section.clone(),
                field: case.field.clone(),
                value: Value::Float(end),
            });
        }
    }
    let cases = ends;
    assert!(cases.len() > 100, "only {} range ends found", cases.len());
    let scenarios = scenarios();
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let verdicts: Vec<_> = cases
        .iter()
        .map(|c| judge(c, &defaults, &scenarios))
        .collect();
    std::panic::set_hook(hook);
    let mut failures = Vec::new();
    let (mut refused, mut simulated) = (0, 0);
    for (case, verdict) in cases.iter().zip(verdicts) {
        match verdict {
            Ok(Verdict::Unreadable) => failures.push(format!("{}: not read", case.label())),
            Ok(Verdict::Refused) => refused += 1,
            Ok(Verdict::Simulated) => simulated += 1,
            Err(why) => failures.push(format!("{}: {why}", case.label())),
        }
    }
    eprintln!(
        "{} range ends: {refused} refused by a relation with another field, {simulated} simulated",
        cases.len()
    );
    assert!(
        failures.is_empty(),
        "{} of {} range ends failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// The cases the issue names, through the binary: exit 2, and a message naming the file, the
/// section, the field, the value and the allowed range.
#[test]
fn named_cases_exit_2_through_the_cli() {
    let dir = scratch();
    let out = dir.path().join("x.csv");
    let cases = [
        (
            "[driver]\nmax_steer_rad = -0.1\n",
            "[driver] max_steer_rad = -0.1",
        ),
        (
            "[brake]\nmaster_pressure_max_pa = -1\n",
            "[brake] master_pressure_max_pa = -1",
        ),
        (
            "[brake]\nmaster_fall_rate_max_pa_per_s = nan\n",
            "[brake] master_fall_rate_max_pa_per_s = NaN",
        ),
        (
            "[bench]\nalpha_max_deg = nan\n",
            "[bench] alpha_max_deg = NaN",
        ),
        (
            "[sensors]\nspeed_noise_mps = inf\n",
            "[sensors] speed_noise_mps = inf",
        ),
    ];
    for (i, (text, named)) in cases.iter().enumerate() {
        let file = dir.path().join(format!("hostile_{i}.toml"));
        std::fs::write(&file, text).unwrap();
        for rig in ["road", "bench"] {
            let r = brakeval(&[
                "simulate",
                "--rig",
                rig,
                "--params",
                path_str(&file),
                "-o",
                path_str(&out),
            ]);
            assert_bad(&r, &[path_str(&file), named, "must be"]);
            // The allowed range, as an interval.
            assert!(
                r.stderr.contains(" in [") || r.stderr.contains(" in ("),
                "no range in: {}",
                r.stderr
            );
        }
    }
    assert!(
        !out.exists(),
        "nothing is written for a refused parameter file"
    );
}
