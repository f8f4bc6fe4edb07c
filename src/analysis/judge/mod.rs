//! A series of runs held to a test procedure (docs/judge.md): each stop assigned to a test and a
//! load, its validity checked, each test's requirements judged on the stops that count, the
//! requirements linked between tests judged against the reference test's result, and a verdict:
//! `pass`, `fail`, or `incomplete` when a test has too few valid stops to decide.
//!
//! Numbers only: `crate::export::judgement` formats them.

pub mod procedure;
pub mod stop_figures;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::{Error, Result};
use crate::evaluate::{Evaluated, Options};
use procedure::{Counts, Link, LinkRule, Procedure, Requirement, Rule, Test, Validity};
use stop_figures::StopFigures;

/// The validity FMVSS 122 S5.3.1(b) gives its speed correction: within ±5 km/h of the test speed.
pub const FMVSS122_WINDOW_KMH: f64 = 5.0;

/// A log and the test it is a run of.
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// The log.
    pub path: PathBuf,
    /// The test's id; none: the log's own `test` tag.
    pub test: Option<String>,
    /// The load (`GVWR`, `laden`); none: the log's `load` tag, or the test's only load.
    pub load: Option<String>,
    /// Order of its stops in the test's sequence; none: the order the logs are given in.
    pub order: Option<f64>,
}

/// Read a judge manifest: a CSV `file,test[,load][,order]` with that header; paths relative to
/// the manifest's folder.
pub fn read_manifest(path: &Path) -> Result<Vec<Assignment>> {
    let label = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::usage(&label, format!("cannot read the manifest: {e}")).caused_by(e))?;
    let base = path.parent().unwrap_or(Path::new(""));
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(crate::text::without_bom(&text).as_bytes());
    let headers: Vec<String> = reader
        .headers()
        .map_err(|e| Error::input(&label, format!("not a CSV manifest: {e}")))?
        .iter()
        .map(|h| h.to_ascii_lowercase())
        .collect();
    let column = |name: &str| headers.iter().position(|h| h == name);
    let (Some(file_at), Some(test_at)) = (column("file"), column("test")) else {
        return Err(Error::input(
            &label,
            "a judge manifest has the header file,test[,load][,order]",
        ));
    };
    let (load_at, order_at) = (column("load"), column("order"));
    let mut out = Vec::new();
    for (row, record) in reader.records().enumerate() {
        let line = row + 2;
        let record = record.map_err(|e| Error::input(&label, format!("line {line}: {e}")))?;
        let cell = |at: Option<usize>| {
            at.and_then(|i| record.get(i))
                .filter(|c| !c.is_empty())
                .map(str::to_string)
        };
        let Some(file) = cell(Some(file_at)) else {
            return Err(Error::input(&label, format!("line {line}: no file")));
        };
        let order =
            match cell(order_at) {
                None => None,
                Some(o) => Some(o.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(
                    || Error::input(&label, format!("line {line}: order {o:?} is not a number")),
                )?),
            };
        out.push(Assignment {
            path: base.join(file),
            test: cell(Some(test_at)),
            load: cell(load_at),
            order,
        });
    }
    if out.is_empty() {
        return Err(Error::input(&label, "the manifest lists no log"));
    }
    Ok(out)
}

/// The runs of a series as the command line names them: a manifest's (if any), then `logs`, each
/// put into `test` (with `load`) when given, else assigned by its own tags. A test the procedure
/// lacks (`--test` in the error, with the tests it has) and a series of no logs are refused.
pub fn series(
    procedure: &Procedure,
    logs: &[PathBuf],
    test: Option<&str>,
    load: Option<&str>,
    manifest: Option<&Path>,
) -> Result<Vec<Assignment>> {
    let mut assignments = match manifest {
        Some(m) => read_manifest(m)?,
        None => Vec::new(),
    };
    if let Some(test) = test {
        if procedure.test(test).is_none() {
            return Err(Error::usage(
                "--test",
                format!(
                    "{} has no test {test:?}; its tests are {}",
                    procedure.id,
                    procedure.test_names()
                ),
            ));
        }
    }
    assignments.extend(logs.iter().map(|path| Assignment {
        path: path.clone(),
        test: test.map(str::to_string),
        load: load.map(str::to_string),
        order: None,
    }));
    if assignments.is_empty() {
        return Err(Error::usage(
            "judge",
            "no logs given: name them, or give --manifest FILE.csv",
        ));
    }
    Ok(assignments)
}

/// How a series is judged beyond the procedure.
#[derive(Debug, Clone, Default)]
pub struct JudgeOptions {
    /// The vehicle's maximum speed, km/h, for tests whose speed follows from it.
    pub vmax_kmh: Option<f64>,
    /// The vehicle's width and length, m, for a lane rule.
    pub vehicle_size_m: Option<(f64, f64)>,
}

impl JudgeOptions {
    /// The options as `--vmax`, `--vehicle-width` and `--vehicle-length` give them, checked:
    /// positive, and the width and length both or neither.
    pub fn checked(
        vmax_kmh: Option<f64>,
        width_m: Option<f64>,
        length_m: Option<f64>,
    ) -> Result<JudgeOptions> {
        if let Some(v) = vmax_kmh {
            if !(v > 0.0 && v.is_finite()) {
                return Err(Error::usage(
                    "--vmax",
                    "the maximum speed must be positive, km/h",
                ));
            }
        }
        let vehicle_size_m = match (width_m, length_m) {
            (Some(w), Some(l)) if w > 0.0 && l > 0.0 && w.is_finite() && l.is_finite() => {
                Some((w, l))
            }
            (None, None) => None,
            _ => {
                return Err(Error::usage(
                    "--vehicle-width/--vehicle-length",
                    "the vehicle's width and length must both be positive, m",
                ))
            }
        };
        Ok(JudgeOptions {
            vmax_kmh,
            vehicle_size_m,
        })
    }
}

/// The errors of [`judge_files`] as one: the error itself when there is one, else one saying
/// how many logs could not be read (each is in `errors`, for the caller to name).
pub fn one_error(errors: &[Error]) -> Error {
    match errors {
        [one] => one.clone(),
        _ => Error::input(
            "judge",
            format!(
                "{} logs could not be read: no verdict is given for a series with runs missing",
                errors.len()
            ),
        ),
    }
}

/// What a requirement came to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Status {
    /// Met.
    Pass,
    /// Not met.
    Fail,
    /// Too few valid stops (or no reference result) to decide.
    Incomplete,
    /// The figure is not in the logs (wheel speeds for a lock rule): not judged.
    NotJudged,
    /// The test does not apply to this vehicle (FMVSS 135 S7.6 below 125 km/h).
    NotApplicable,
}

/// The overall verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Every requirement judged passes.
    Pass,
    /// One fails.
    Fail,
    /// None fails, but one could not be decided.
    Incomplete,
}

/// One stop of the series as judged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JudgedRun {
    /// The log.
    pub file: String,
    /// The stop's number in its log, from 1; 0 for a log without a stop.
    pub stop: usize,
    /// The test it is a run of.
    pub test: String,
    /// Its load.
    pub load: Option<String>,
    /// Its place in the test's sequence, from 1.
    pub order: usize,
    /// Does it count?
    pub valid: bool,
    /// Why not (and what could not be checked).
    pub reasons: Vec<String>,
    /// Its figures.
    #[serde(flatten)]
    pub figures: Option<StopFigures>,
    #[serde(skip)]
    order_key: (f64, usize, usize),
}

/// A requirement judged.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RequirementResult {
    /// The requirement's id.
    pub id: String,
    /// The test whose stops it judges.
    pub test: String,
    /// The load judged.
    pub load: Option<String>,
    /// Clause of the official text.
    pub clause: String,
    /// What is required, in words and numbers.
    pub rule: String,
    /// The stops that count.
    pub counts: Counts,
    /// What was measured (the counted figure).
    pub measured: Option<f64>,
    /// The bound the margin is taken to.
    pub limit: Option<f64>,
    /// Lower bound, where there is one.
    pub limit_min: Option<f64>,
    /// Upper bound, where there is one.
    pub limit_max: Option<f64>,
    /// Unit of measured and limit.
    pub unit: &'static str,
    /// How far inside the limit (positive) or outside it (negative), in `unit`.
    pub margin: Option<f64>,
    /// Met (none when not decided).
    pub pass: Option<bool>,
    /// What it came to.
    pub status: Status,
    /// The runs it was judged on (`file#stop`).
    pub runs: Vec<String>,
    /// A speed correction applied, or "none".
    pub correction: &'static str,
    /// False when the numbers could not be confirmed in the official text.
    pub confirmed: bool,
    /// What the reader should know: why it is not decided, where a number comes from.
    pub notes: Vec<String>,
    /// Is it a stopping-distance limit (what a plot of distances draws against)?
    #[serde(skip)]
    pub judges_distance: bool,
}

impl RequirementResult {
    /// A requirement of `test` not decided yet: nothing measured, status incomplete.
    #[allow(clippy::too_many_arguments)]
    fn open(
        id: &str,
        test: &Test,
        load: Option<&String>,
        clause: &str,
        rule: String,
        counts: Counts,
        unit: &'static str,
        correction: &'static str,
        confirmed: bool,
        note: Option<&String>,
    ) -> RequirementResult {
        RequirementResult {
            id: id.to_string(),
            test: test.id.clone(),
            load: load.cloned(),
            clause: clause.to_string(),
            rule,
            counts,
            measured: None,
            limit: None,
            limit_min: None,
            limit_max: None,
            unit,
            margin: None,
            pass: None,
            status: Status::Incomplete,
            runs: Vec::new(),
            correction,
            confirmed,
            notes: note.into_iter().cloned().collect(),
            judges_distance: false,
        }
    }
}

/// A test's stops, by load.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TestResult {
    /// The test's id.
    pub id: String,
    /// Its title.
    pub title: String,
    /// Its clause.
    pub clause: String,
    /// The load.
    pub load: Option<String>,
    /// Prescribed speed, km/h.
    pub speed_kmh: Option<f64>,
    /// Stops prescribed.
    pub stops_prescribed: usize,
    /// Stops given.
    pub stops_given: usize,
    /// Valid stops.
    pub stops_valid: usize,
    /// What the series of its valid stops shows.
    pub series: SeriesFigures,
    /// The test's own notes.
    pub notes: Vec<String>,
}

/// A test's valid stops as a series (a heating or fade sequence), in their order.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct SeriesFigures {
    /// Each valid stop's MFDD, m/s².
    pub mfdd_mps2: Vec<Option<f64>>,
    /// Each valid stop's mean control force, N.
    pub control_force_mean_n: Vec<Option<f64>>,
    /// The fade trend: the least-squares slope of MFDD over the application number, m/s² per
    /// application (negative: the brakes fade); none with fewer than two MFDDs.
    pub fade_mps2_per_stop: Option<f64>,
    /// The last valid stop's MFDD over the first's.
    pub last_over_first: Option<f64>,
    /// The first valid stop's MFDD over the best MFDD of the procedure's first test run at the
    /// same load (hot against cold); none for that first test itself.
    pub hot_over_cold: Option<f64>,
    /// Mean control force per unit deceleration over the valid stops, N per m/s².
    pub gain_n_per_mps2: Option<f64>,
    /// Mean brake pressure at which ABS started cycling, Pa, over the stops where it did.
    pub abs_start_pressure_pa: Option<f64>,
}

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let v: Vec<f64> = values.collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

impl SeriesFigures {
    fn of(valid: &[&JudgedRun]) -> SeriesFigures {
        let figures: Vec<&StopFigures> = valid.iter().filter_map(|r| r.figures.as_ref()).collect();
        let mfdd: Vec<Option<f64>> = figures.iter().map(|f| f.mfdd_mps2).collect();
        let points: Vec<(f64, f64)> = mfdd
            .iter()
            .enumerate()
            .filter_map(|(i, d)| d.map(|d| (i as f64 + 1.0, d)))
            .collect();
        let fade_mps2_per_stop = (points.len() >= 2).then(|| {
            let n = points.len() as f64;
            let mx = points.iter().map(|p| p.0).sum::<f64>() / n;
            let my = points.iter().map(|p| p.1).sum::<f64>() / n;
            let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
            let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
            sxy / sxx
        });
        let known: Vec<f64> = mfdd.iter().flatten().copied().collect();
        SeriesFigures {
            last_over_first: match (known.first(), known.last()) {
                (Some(a), Some(b)) if known.len() >= 2 && *a > 0.0 => Some(b / a),
                _ => None,
            },
            mfdd_mps2: mfdd,
            control_force_mean_n: figures.iter().map(|f| f.control_force_mean_n).collect(),
            fade_mps2_per_stop,
            hot_over_cold: None,
            gain_n_per_mps2: mean(figures.iter().filter_map(|f| f.gain_n_per_mps2)),
            abs_start_pressure_pa: mean(figures.iter().filter_map(|f| f.abs_start_pressure_pa)),
        }
    }
}

/// A series judged against a procedure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Judgement {
    /// The procedure's id.
    pub procedure: String,
    /// Its title.
    pub title: String,
    /// Its source.
    pub source: String,
    /// The verdict.
    pub verdict: Verdict,
    /// The tests run, by load.
    pub tests: Vec<TestResult>,
    /// Every requirement judged.
    pub requirements: Vec<RequirementResult>,
    /// Every stop.
    pub runs: Vec<JudgedRun>,
}

impl Judgement {
    /// Exit status of `brakeval judge`: 0 pass, 1 fail or incomplete.
    pub fn exit_code(&self) -> i32 {
        match self.verdict {
            Verdict::Pass => 0,
            Verdict::Fail | Verdict::Incomplete => 1,
        }
    }
}

/// Every speed above which a wheel lock is timed, over the procedure's wheel-lock rules.
pub fn lock_speeds_kmh(procedure: &Procedure) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    let every_test = procedure.tests.iter().flat_map(|t| &t.requirements);
    for r in every_test.chain(&procedure.requirements) {
        if let Rule::WheelLock { above_kmh, .. } = r.rule {
            if !out.contains(&above_kmh) {
                out.push(above_kmh);
            }
        }
    }
    out
}

/// Read, measure and judge the logs as `brakeval judge` does: each log evaluated in parallel,
/// then the series judged. Errors are every log's that could not be read, in input order.
pub fn judge_files(
    procedure: &Procedure,
    assignments: &[Assignment],
    options: &Options,
    judge_options: &JudgeOptions,
    progress: &(dyn Fn() + Sync),
) -> std::result::Result<Judgement, Vec<Error>> {
    let locks = lock_speeds_kmh(procedure);
    let results = crate::batch::map(assignments, progress, |a| {
        let evaluated = crate::evaluate(&a.path, options)?;
        Ok(stops_of(
            &evaluated,
            &options.metrics,
            &locks,
            judge_options.vehicle_size_m,
        ))
    });
    let (logs, errors) = crate::batch::split(results);
    if !errors.is_empty() {
        return Err(errors);
    }
    let series: Vec<(Assignment, LogStops)> = assignments.iter().cloned().zip(logs).collect();
    judge(procedure, &series, judge_options).map_err(|e| vec![e])
}

/// A log's stops as a procedure judges them, with the tags that may assign it.
#[derive(Debug, Clone, PartialEq)]
pub struct LogStops {
    /// The log's label.
    pub file: String,
    /// Its `test` tag.
    pub test_tag: Option<String>,
    /// Its `load` tag.
    pub load_tag: Option<String>,
    /// Each stop: its number and figures.
    pub stops: Vec<(usize, StopFigures)>,
    /// Why the log has no stop, when it has none.
    pub without_stop: Option<String>,
}

/// The stops of an evaluated log, with what a procedure asks of each.
pub fn stops_of(
    evaluated: &Evaluated,
    cfg: &crate::metrics_config::MetricsConfig,
    lock_speeds_kmh: &[f64],
    vehicle_size_m: Option<(f64, f64)>,
) -> LogStops {
    let run = &evaluated.run;
    let tag = |k: &str| run.meta.tags.get(k).cloned();
    // One reference speed for all the log's stops.
    let reference = crate::stops::Reference::of(run, cfg).ok();
    LogStops {
        file: run.label.clone(),
        test_tag: tag("test"),
        load_tag: tag("load"),
        stops: evaluated
            .evaluation
            .stops
            .iter()
            .map(|s| {
                (
                    s.stop,
                    stop_figures::of(run, s, reference.as_ref(), lock_speeds_kmh, vehicle_size_m),
                )
            })
            .collect(),
        without_stop: evaluated
            .evaluation
            .without_braking
            .first()
            .map(|w| w.note.clone())
            .or_else(|| {
                (evaluated.evaluation.stops.is_empty() && !evaluated.evaluation.events.is_empty())
                    .then(|| "brake events only: no stop held to standstill".to_string())
            }),
    }
}

/// Judge a series: each log's stops with its assignment.
pub fn judge(
    procedure: &Procedure,
    series: &[(Assignment, LogStops)],
    options: &JudgeOptions,
) -> Result<Judgement> {
    // Assign every stop to a test and a load.
    let mut runs: Vec<JudgedRun> = Vec::new();
    for (index, (a, log)) in series.iter().enumerate() {
        let Some(test_id) = a.test.clone().or_else(|| log.test_tag.clone()) else {
            return Err(Error::usage(
                &log.file,
                format!(
                    "no test given for this log: use --test NAME, a manifest (file,test[,load][,order]) or a `test` tag in the log's metadata; the tests of {} are {}",
                    procedure.id,
                    procedure.test_names()
                ),
            ));
        };
        let Some(test) = procedure.test(&test_id) else {
            return Err(Error::usage(
                &log.file,
                format!(
                    "{} has no test {test_id:?}; its tests are {}",
                    procedure.id,
                    procedure.test_names()
                ),
            ));
        };
        let mut load = a.load.clone().or_else(|| log.load_tag.clone());
        if let Some(l) = &load {
            match test.loads.iter().find(|x| x.eq_ignore_ascii_case(l)) {
                Some(known) => load = Some(known.clone()),
                None if test.loads.is_empty() => {}
                None => {
                    return Err(Error::usage(
                        &log.file,
                        format!(
                            "test {test_id} is made at {}, not at load {l:?}",
                            test.loads.join(", ")
                        ),
                    ))
                }
            }
        } else if test.loads.len() == 1 {
            load = test.loads.first().cloned();
        }
        let order = a.order.unwrap_or(index as f64);
        if log.stops.is_empty() {
            runs.push(JudgedRun {
                file: log.file.clone(),
                stop: 0,
                test: test_id.clone(),
                load: load.clone(),
                order: 0,
                valid: false,
                reasons: vec![format!(
                    "no stop: {}",
                    log.without_stop.as_deref().unwrap_or("none found")
                )],
                figures: None,
                order_key: (order, index, 0),
            });
        }
        for (stop, figures) in &log.stops {
            runs.push(JudgedRun {
                file: log.file.clone(),
                stop: *stop,
                test: test_id.clone(),
                load: load.clone(),
                order: 0,
                valid: true,
                reasons: Vec::new(),
                figures: Some(figures.clone()),
                order_key: (order, index, *stop),
            });
        }
    }
    runs.sort_by(|a, b| {
        a.order_key
            .0
            .total_cmp(&b.order_key.0)
            .then(a.order_key.1.cmp(&b.order_key.1))
            .then(a.order_key.2.cmp(&b.order_key.2))
    });

    // Groups: a test at a load, in the procedure's order.
    let mut groups: Vec<(&Test, Option<String>)> = Vec::new();
    for t in &procedure.tests {
        let mut loads: Vec<Option<String>> = Vec::new();
        for r in runs.iter().filter(|r| r.test == t.id) {
            if !loads.contains(&r.load) {
                loads.push(r.load.clone());
            }
        }
        loads.sort();
        groups.extend(loads.into_iter().map(|l| (t, l)));
    }

    let mut tests = Vec::new();
    let mut requirements = Vec::new();
    let mut speeds: BTreeMap<(String, Option<String>), Option<f64>> = BTreeMap::new();
    for (test, load) in &groups {
        let speed = prescribed_speed(test, options)?;
        speeds.insert(
            (test.id.clone(), load.clone()),
            speed.as_ref().ok().copied(),
        );
        let validity = procedure.validity.overridden_by(test.validity.as_ref());
        let mut position = 0;
        for r in runs
            .iter_mut()
            .filter(|r| r.test == test.id && r.load == *load)
        {
            position += 1;
            r.order = position;
            if let (Ok(v), Some(f)) = (&speed, &r.figures) {
                check_validity(&validity, *v, f, &mut r.valid, &mut r.reasons);
            } else if let Err(why) = &speed {
                r.valid = false;
                r.reasons.push(why.clone());
            }
        }
        let members: Vec<&JudgedRun> = runs
            .iter()
            .filter(|r| r.test == test.id && r.load == *load)
            .collect();
        let valid = members.iter().filter(|r| r.valid).count();
        let mut notes = Vec::new();
        if load.is_none() && test.loads.len() > 1 {
            notes.push(format!(
                "load not given (the test is made at {}): give it in a manifest or a `load` tag",
                test.loads.join(", ")
            ));
        }
        notes.extend(test.note.clone());
        if let Some(n) = &validity.note {
            notes.push(format!("validity: {n}"));
        }
        let valid_runs: Vec<&JudgedRun> = members.iter().copied().filter(|r| r.valid).collect();
        tests.push(TestResult {
            series: SeriesFigures::of(&valid_runs),
            id: test.id.clone(),
            title: test.title.clone(),
            clause: test.clause.clone(),
            load: load.clone(),
            speed_kmh: speed.as_ref().ok().copied(),
            stops_prescribed: test.stops,
            stops_given: members.len(),
            stops_valid: valid,
            notes,
        });
        for req in test.requirements.iter().chain(&procedure.requirements) {
            requirements.push(judge_requirement(
                test,
                load.as_ref(),
                req,
                speed.as_ref().ok().copied(),
                speed.as_ref().err(),
                &members,
            ));
        }
    }
    // Hot against cold: each test's first MFDD over the best of the first test run at its load.
    let best_mfdd = |t: &TestResult| {
        t.series
            .mfdd_mps2
            .iter()
            .flatten()
            .copied()
            .reduce(f64::max)
    };
    for k in 0..tests.len() {
        let first_at_load = tests.iter().position(|t| t.load == tests[k].load);
        if let Some(c) = first_at_load.filter(|&c| tests[c].id != tests[k].id) {
            let first = tests[k].series.mfdd_mps2.iter().flatten().next().copied();
            tests[k].series.hot_over_cold = match (first, best_mfdd(&tests[c])) {
                (Some(h), Some(c)) if c > 0.0 => Some(h / c),
                _ => None,
            };
        }
    }
    for link in &procedure.links {
        for (test, load) in groups.iter().filter(|(t, _)| t.id == link.test) {
            requirements.push(judge_link(
                procedure,
                link,
                test,
                load.as_ref(),
                &runs,
                &speeds,
            ));
        }
    }

    let verdict = if requirements.iter().any(|r| r.status == Status::Fail) {
        Verdict::Fail
    } else if requirements.iter().any(|r| r.status == Status::Incomplete)
        || !requirements.iter().any(|r| r.status == Status::Pass)
    {
        Verdict::Incomplete
    } else {
        Verdict::Pass
    };
    Ok(Judgement {
        procedure: procedure.id.clone(),
        title: procedure.title.clone(),
        source: procedure.source.clone(),
        verdict,
        tests,
        requirements,
        runs,
    })
}

/// The prescribed speed of a test, km/h; the error says why there is none (the text of a
/// reason, not a failure of the command: a test that does not apply).
fn prescribed_speed(
    test: &Test,
    options: &JudgeOptions,
) -> Result<std::result::Result<f64, String>> {
    if let Some(v) = test.speed_kmh {
        return Ok(Ok(v));
    }
    let rule = test.speed_from_vmax.as_ref().expect("checked at parse");
    let Some(vmax) = options.vmax_kmh else {
        return Err(Error::usage(
            "--vmax",
            format!(
                "test {}'s speed follows from the vehicle's maximum speed: give --vmax KMH",
                test.id
            ),
        ));
    };
    if let Some(above) = rule.applies_above_vmax_kmh {
        if vmax <= above {
            return Ok(Err(format!(
                "the test applies only to vehicles faster than {above} km/h (vmax {vmax} km/h)"
            )));
        }
    }
    if let (Some(fixed), Some(at)) = (rule.fixed_kmh, rule.fixed_at_vmax_kmh) {
        if vmax >= at {
            return Ok(Ok(fixed));
        }
    }
    let v = rule.fraction * vmax;
    Ok(Ok(rule.max_kmh.map_or(v, |m| v.min(m))))
}

fn check_validity(
    rules: &Validity,
    speed_kmh: f64,
    f: &StopFigures,
    valid: &mut bool,
    reasons: &mut Vec<String>,
) {
    let mut invalid = |why: String, reasons: &mut Vec<String>| {
        *valid = false;
        reasons.push(why);
    };
    match f.v0_kmh {
        None => invalid("no initial speed".into(), reasons),
        Some(v0) => {
            if let Some(fr) = rules.initial_speed_min_fraction {
                if v0 < fr * speed_kmh {
                    invalid(
                        format!(
                            "initial speed {v0:.1} km/h below {:.0} % of the prescribed {speed_kmh} km/h",
                            fr * 100.0
                        ),
                        reasons,
                    );
                }
            }
            if let Some(tol) = rules.initial_speed_tolerance_kmh {
                if (v0 - speed_kmh).abs() > tol {
                    invalid(
                        format!("initial speed {v0:.1} km/h outside {speed_kmh} ± {tol} km/h"),
                        reasons,
                    );
                }
            }
        }
    }
    if let Some([lo, hi]) = rules.control_force_n {
        match f.control_force_max_n {
            Some(x) if x < lo || x > hi => invalid(
                format!("control force {x:.0} N outside {lo}–{hi} N"),
                reasons,
            ),
            Some(_) => {}
            None => reasons.push("control force not logged: its range not checked".into()),
        }
    }
    if let Some(tol) = rules.acceleration_tolerance_kmh {
        match f.speed_rise_kmh {
            Some(rise) if rise > tol => invalid(
                format!("the vehicle accelerated inside the stop (+{rise:.1} km/h, more than {tol} km/h)"),
                reasons,
            ),
            _ => {}
        }
    }
}

/// One stop's value for a rule, its bounds, and why it has none.
struct Measure {
    value: Option<f64>,
    limit_min: Option<f64>,
    limit_max: Option<f64>,
    why_not: Option<String>,
}

impl Measure {
    fn margin(&self) -> Option<f64> {
        let x = self.value?;
        let below = self.limit_max.map(|m| m - x);
        let above = self.limit_min.map(|m| x - m);
        match (below, above) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }
}

fn measure(rule: &Rule, speed_kmh: f64, f: &StopFigures) -> Measure {
    let none = |why: &str| Measure {
        value: None,
        limit_min: None,
        limit_max: None,
        why_not: Some(why.to_string()),
    };
    // A figure against its limits, or, where the stop has none, why.
    let held =
        |value: Option<f64>, limit_min: Option<f64>, limit_max: Option<f64>, why: &str| match value
        {
            Some(x) => Measure {
                value: Some(x),
                limit_min,
                limit_max,
                why_not: None,
            },
            None => none(why),
        };
    match *rule {
        Rule::StoppingDistance { a, b, correction } => {
            let limit = a * speed_kmh + b * speed_kmh * speed_kmh;
            let Some(s) = f.braking_distance_m else {
                return none("no stopping distance");
            };
            let value = match correction {
                None => s,
                Some(procedure::Correction::Fmvss122) => {
                    let Some(va) = f.v0_kmh.filter(|v| *v > 0.0) else {
                        return none("no initial speed");
                    };
                    if (va - speed_kmh).abs() > FMVSS122_WINDOW_KMH {
                        return none(&format!(
                            "initial speed {va:.1} km/h more than {FMVSS122_WINDOW_KMH} km/h from {speed_kmh} km/h: the FMVSS 122 correction does not hold"
                        ));
                    }
                    0.1 * speed_kmh + (s - 0.1 * va) * speed_kmh * speed_kmh / (va * va)
                }
            };
            held(Some(value), None, Some(limit), "")
        }
        Rule::Mfdd { min_mps2 } => held(f.mfdd_mps2, Some(min_mps2), None, "no MFDD"),
        Rule::ControlForce { min_n, max_n } => held(
            f.control_force_max_n,
            min_n,
            max_n,
            "no control force logged",
        ),
        Rule::YawAngle { max_deg } => held(
            f.directional.map(|d| d.yaw_angle_max_deg),
            None,
            Some(max_deg),
            "no yaw rate logged",
        ),
        Rule::LateralDeviation { max_m } => held(
            f.directional.map(|d| d.lateral_deviation_max_m),
            None,
            Some(max_m),
            "no yaw rate logged",
        ),
        Rule::Lane { width_m } => held(
            f.directional.and_then(|d| d.corner_reach_max_m),
            None,
            Some(0.5 * width_m),
            if f.directional.is_none() {
                "no yaw rate or heading logged"
            } else {
                "the vehicle's size is not given: --vehicle-width M --vehicle-length M"
            },
        ),
        Rule::SteeringCorrection { max_deg, first_2s } => held(
            f.directional.and_then(|d| {
                if first_2s {
                    d.steering_correction_first_2s_deg
                } else {
                    d.steering_correction_deg
                }
            }),
            None,
            Some(max_deg),
            "no steering-wheel angle logged",
        ),
        Rule::WheelLock { max_s, above_kmh } => held(
            f.wheel_lock_s
                .iter()
                .find(|(a, _)| *a == above_kmh)
                .and_then(|(_, t)| *t),
            None,
            Some(max_s),
            "no wheel speeds logged",
        ),
    }
}

fn describe(rule: &Rule, speed_kmh: Option<f64>) -> (String, &'static str, &'static str) {
    let at = speed_kmh.map_or(String::new(), |v| format!(" at v = {v} km/h"));
    match rule {
        Rule::StoppingDistance { a, b, correction } => (
            format!("s ≤ {}·v + {}{at}", coefficient(*a, 2), quadratic(*b)),
            "m",
            match correction {
                None => "none",
                Some(procedure::Correction::Fmvss122) => "fmvss122",
            },
        ),
        Rule::Mfdd { min_mps2 } => (format!("d_m ≥ {min_mps2} m/s²"), "m/s²", "none"),
        Rule::ControlForce { min_n, max_n } => (
            format!(
                "control force {}–{} N",
                min_n.unwrap_or(0.0),
                max_n.map_or("∞".to_string(), |m| m.to_string())
            ),
            "N",
            "none",
        ),
        Rule::YawAngle { max_deg } => (
            format!("yaw angle within ±{max_deg}° of the heading at onset"),
            "°",
            "none",
        ),
        Rule::LateralDeviation { max_m } => (
            format!("path within ±{max_m} m of the line at onset"),
            "m",
            "none",
        ),
        Rule::Lane { width_m } => (
            format!(
                "no corner beyond the {width_m} m lane: reach ≤ {} m",
                width_m / 2.0
            ),
            "m",
            "none",
        ),
        Rule::SteeringCorrection { max_deg, first_2s } => (
            format!(
                "steering correction at most {max_deg}° {}",
                if *first_2s {
                    "in the first 2 s"
                } else {
                    "over the stop"
                }
            ),
            "°",
            "none",
        ),
        Rule::WheelLock { max_s, above_kmh } => (
            format!("no wheel locked longer than {max_s} s above {above_kmh} km/h"),
            "s",
            "none",
        ),
    }
}

/// A coefficient as the regulations write it: with `decimals` decimals when it has no more
/// (0.10, 0.0060), else as Rust's shortest text.
fn coefficient(x: f64, decimals: i32) -> String {
    let scaled = x * 10f64.powi(decimals);
    if (scaled - scaled.round()).abs() < 1e-9 * scaled.abs().max(1.0) {
        format!("{x:.*}", decimals as usize)
    } else {
        x.to_string()
    }
}

/// The v² term: `0.0060·v²` when the factor has four decimals or fewer, `v²/130` when it is the
/// inverse of a number with one decimal at most (R13's v²/130, v²/103.5).
fn quadratic(b: f64) -> String {
    let scaled = b * 1e4;
    if (scaled - scaled.round()).abs() < 1e-9 * scaled.abs().max(1.0) {
        return format!("{b:.4}·v²");
    }
    let inverse = 1.0 / b;
    let tenths = (inverse * 10.0).round() / 10.0;
    if (tenths - inverse).abs() < 1e-9 * inverse {
        format!("v²/{tenths}")
    } else {
        format!("{b}·v²")
    }
}

fn run_name(r: &JudgedRun) -> String {
    format!("{}#{}", r.file, r.stop)
}

/// The counted value of per-stop measures: (index of the stop that counts, or none for the mean;
/// the measure), by `counts`.
fn counted(measures: &[(usize, Measure)], counts: Counts) -> Option<(Option<usize>, Measure)> {
    let judged: Vec<&(usize, Measure)> =
        measures.iter().filter(|(_, m)| m.value.is_some()).collect();
    let first = judged.first()?;
    let by_margin = |best: bool| {
        judged
            .iter()
            .copied()
            .reduce(|x, y| {
                let (mx, my) = (x.1.margin().unwrap(), y.1.margin().unwrap());
                if (best && my > mx) || (!best && my < mx) {
                    y
                } else {
                    x
                }
            })
            .expect("not empty")
    };
    let pick = |(i, m): &(usize, Measure)| {
        (
            Some(*i),
            Measure {
                value: m.value,
                limit_min: m.limit_min,
                limit_max: m.limit_max,
                why_not: None,
            },
        )
    };
    Some(match counts {
        Counts::AtLeastOne | Counts::Best => pick(by_margin(true)),
        Counts::All => pick(by_margin(false)),
        Counts::Mean => (
            None,
            Measure {
                value: Some(
                    judged.iter().map(|(_, m)| m.value.unwrap()).sum::<f64>() / judged.len() as f64,
                ),
                limit_min: first.1.limit_min,
                limit_max: first.1.limit_max,
                why_not: None,
            },
        ),
    })
}

/// The status of a counted measure: what the stops show, and whether more stops could change it.
fn status_of(counted: &Measure, counts: Counts, valid: usize, prescribed: usize) -> Status {
    let pass = counted.margin().is_some_and(|m| m >= 0.0);
    let short = valid < prescribed;
    match counts {
        // One stop inside the limit decides; more stops cannot undo it.
        Counts::AtLeastOne | Counts::Best if pass => Status::Pass,
        // One stop outside decides.
        Counts::All if !pass => Status::Fail,
        _ if short => Status::Incomplete,
        _ if pass => Status::Pass,
        _ => Status::Fail,
    }
}

fn judge_requirement(
    test: &Test,
    load: Option<&String>,
    req: &Requirement,
    speed_kmh: Option<f64>,
    not_applicable: Option<&String>,
    members: &[&JudgedRun],
) -> RequirementResult {
    let counts = req.counts.unwrap_or(test.counts);
    let (rule_text, unit, correction) = describe(&req.rule, speed_kmh);
    let mut result = RequirementResult::open(
        &req.id,
        test,
        load,
        &req.clause,
        rule_text,
        counts,
        unit,
        correction,
        req.confirmed,
        req.note.as_ref(),
    );
    result.judges_distance = matches!(req.rule, Rule::StoppingDistance { .. });
    let Some(speed) = speed_kmh else {
        result.status = Status::NotApplicable;
        result.notes.extend(not_applicable.cloned());
        return result;
    };
    let valid: Vec<&&JudgedRun> = members.iter().filter(|r| r.valid).collect();
    let measures: Vec<(usize, Measure)> = valid
        .iter()
        .enumerate()
        .map(|(i, r)| {
            (
                i,
                measure(
                    &req.rule,
                    speed,
                    r.figures.as_ref().expect("a valid run has figures"),
                ),
            )
        })
        .collect();
    for (i, m) in &measures {
        if let Some(why) = &m.why_not {
            result.notes.push(format!("{}: {why}", run_name(valid[*i])));
        }
    }
    let Some((which, m)) = counted(&measures, counts) else {
        result.status = if valid.is_empty() {
            result
                .notes
                .push(format!("no valid stop of the {} prescribed", test.stops));
            Status::Incomplete
        } else {
            Status::NotJudged
        };
        return result;
    };
    let judged: usize = measures.iter().filter(|(_, m)| m.value.is_some()).count();
    result.status = status_of(&m, counts, judged, test.stops);
    if result.status == Status::Incomplete {
        result.notes.push(format!(
            "{judged} valid stop(s) of the {} prescribed",
            test.stops
        ));
    }
    result.runs = match which {
        Some(i) => vec![run_name(valid[i])],
        None => measures
            .iter()
            .filter(|(_, m)| m.value.is_some())
            .map(|(i, _)| run_name(valid[*i]))
            .collect(),
    };
    fill(&mut result, &m);
    result
}

fn fill(result: &mut RequirementResult, m: &Measure) {
    result.measured = m.value;
    result.limit_min = m.limit_min;
    result.limit_max = m.limit_max;
    result.margin = m.margin();
    result.limit = match (m.limit_min, m.limit_max, m.value) {
        (Some(lo), Some(hi), Some(x)) => Some(if hi - x <= x - lo { hi } else { lo }),
        (lo, hi, _) => hi.or(lo),
    };
    result.pass = match result.status {
        Status::Pass => Some(true),
        Status::Fail => Some(false),
        _ => None,
    };
}

fn judge_link(
    procedure: &Procedure,
    link: &Link,
    test: &Test,
    load: Option<&String>,
    runs: &[JudgedRun],
    speeds: &BTreeMap<(String, Option<String>), Option<f64>>,
) -> RequirementResult {
    let reference = procedure
        .test(&link.reference_test)
        .expect("checked at parse");
    let counts = link.counts.unwrap_or(test.counts);
    let speed = speeds
        .get(&(test.id.clone(), load.cloned()))
        .copied()
        .flatten();
    let (rule_text, unit) = match &link.rule {
        LinkRule::DecelerationRatio {
            min_fraction,
            max_fraction,
            ..
        } => (
            format!(
                "deceleration {} of the shortest {}{} stop's",
                match (min_fraction, max_fraction) {
                    (Some(a), Some(b)) => format!("within {:.0}–{:.0} %", a * 100.0, b * 100.0),
                    (Some(a), None) => format!("at least {:.0} %", a * 100.0),
                    (None, Some(b)) => format!("at most {:.0} %", b * 100.0),
                    (None, None) => unreachable!("checked at parse"),
                },
                link.reference_load
                    .as_deref()
                    .map_or(String::new(), |l| format!("{l} ")),
                reference.id
            ),
            "m",
        ),
        LinkRule::MfddRatio { min_fraction } => (
            format!(
                "d_m at least {:.0} % of the {}{} result",
                min_fraction * 100.0,
                link.reference_load
                    .as_deref()
                    .map_or(String::new(), |l| format!("{l} ")),
                reference.id
            ),
            "m/s²",
        ),
    };
    let mut result = RequirementResult::open(
        &link.id,
        test,
        load,
        &link.clause,
        rule_text,
        counts,
        unit,
        "none",
        link.confirmed,
        link.note.as_ref(),
    );
    let Some(speed) = speed else {
        result.status = Status::NotApplicable;
        return result;
    };
    let reference_runs: Vec<&JudgedRun> = runs
        .iter()
        .filter(|r| {
            r.test == reference.id
                && r.valid
                && link
                    .reference_load
                    .as_ref()
                    .is_none_or(|l| r.load.as_ref() == Some(l))
        })
        .collect();
    let members: Vec<&JudgedRun> = runs
        .iter()
        .filter(|r| r.test == test.id && r.load.as_ref() == load)
        .collect();
    let judged: Vec<&JudgedRun> = match link.stop {
        Some(k) => match members.get(k - 1) {
            Some(r) if r.valid => vec![*r],
            Some(r) => {
                result
                    .notes
                    .push(format!("stop {k} ({}) is not valid", run_name(r)));
                return result;
            }
            None => {
                result
                    .notes
                    .push(format!("no stop {k} of {} given", test.id));
                return result;
            }
        },
        None => members.into_iter().filter(|r| r.valid).collect(),
    };
    let reference_speed = speeds
        .iter()
        .find(|((t, _), _)| *t == reference.id)
        .and_then(|(_, v)| *v);
    let fig = |r: &JudgedRun| r.figures.clone().expect("a valid run has figures");
    let measures: Vec<(usize, Measure)> = match &link.rule {
        LinkRule::DecelerationRatio {
            a,
            min_fraction,
            max_fraction,
        } => {
            let shortest = reference_runs
                .iter()
                .filter_map(|r| fig(r).braking_distance_m.map(|s| (s, *r)))
                .min_by(|x, y| x.0.total_cmp(&y.0));
            let (Some((s_ref, ref_run)), Some(v_ref)) = (shortest, reference_speed) else {
                result.notes.push(format!(
                    "no valid {}{} stop to hold it to",
                    link.reference_load
                        .as_deref()
                        .map_or(String::new(), |l| format!("{l} ")),
                    reference.id
                ));
                return result;
            };
            if s_ref <= a * v_ref {
                result.notes.push(format!(
                    "the reference stop's distance {s_ref} m is not above {a}·v"
                ));
                return result;
            }
            result
                .notes
                .push(format!("reference: {} ({s_ref:.2} m)", run_name(ref_run)));
            // d = c·v²/(s − a·v) for both stops; c cancels: the limit on s for a ratio f is
            // a·v + (v/v_ref)²·(s_ref − a·v_ref)/f.
            let excess = (speed / v_ref).powi(2) * (s_ref - a * v_ref);
            let limit_max = min_fraction.map(|f| a * speed + excess / f);
            let limit_min = max_fraction.map(|f| a * speed + excess / f);
            judged
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    let value = fig(r).braking_distance_m;
                    (
                        i,
                        Measure {
                            value,
                            limit_min,
                            limit_max,
                            why_not: value.is_none().then(|| "no stopping distance".to_string()),
                        },
                    )
                })
                .collect()
        }
        LinkRule::MfddRatio { min_fraction } => {
            let values: Vec<f64> = reference_runs
                .iter()
                .filter_map(|r| fig(r).mfdd_mps2)
                .collect();
            let reference_value = match reference.counts {
                _ if values.is_empty() => None,
                Counts::AtLeastOne | Counts::Best => values.iter().copied().reduce(f64::max),
                Counts::All => values.iter().copied().reduce(f64::min),
                Counts::Mean => Some(values.iter().sum::<f64>() / values.len() as f64),
            };
            let Some(d_ref) = reference_value else {
                result.notes.push(format!(
                    "no valid {} stop with an MFDD to hold it to",
                    reference.id
                ));
                return result;
            };
            result
                .notes
                .push(format!("reference: {} d_m {d_ref:.3} m/s²", reference.id));
            judged
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    let value = fig(r).mfdd_mps2;
                    (
                        i,
                        Measure {
                            value,
                            limit_min: Some(min_fraction * d_ref),
                            limit_max: None,
                            why_not: value.is_none().then(|| "no MFDD".to_string()),
                        },
                    )
                })
                .collect()
        }
    };
    let Some((which, m)) = counted(&measures, counts) else {
        result.notes.push("no valid stop to judge".into());
        return result;
    };
    let needed = if link.stop.is_some() { 1 } else { test.stops };
    let n = measures.iter().filter(|(_, m)| m.value.is_some()).count();
    result.status = status_of(&m, counts, n, needed);
    result.runs = match which {
        Some(i) => vec![run_name(judged[i])],
        None => judged.iter().map(|r| run_name(r)).collect(),
    };
    fill(&mut result, &m);
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_read_as_the_regulations_write_them() {
        assert_eq!(quadratic(0.0060), "0.0060·v²");
        assert_eq!(quadratic(0.0158), "0.0158·v²");
        assert_eq!(quadratic(1.0 / 130.0), "v²/130");
        assert_eq!(quadratic(1.0 / 103.5), "v²/103.5");
        assert_eq!(quadratic(0.000123456), "0.000123456·v²");
        assert_eq!(coefficient(0.1, 2), "0.10");
        assert_eq!(coefficient(0.15, 2), "0.15");
        assert_eq!(coefficient(0.125, 2), "0.125");
    }
}
