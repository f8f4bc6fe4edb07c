//! Drive-cycle speed schedules: a target speed over time, read from EPA's published text files or
//! from a CSV/TSV whose header names the speed unit, and the FTP-75 built from the UDDS.
//!
//! A schedule is a list of (time, speed) knots joined by straight lines, which is how a
//! dynamometer driver's aid draws a 1 Hz trace; between knots the target acceleration is the
//! slope of that line. Before the first knot and after the last one the trace holds its end value
//! (a vehicle at rest before and after the cycle), so a caller that looks ahead of the end, as a
//! driver with preview does, never reads anything made up.
//!
//! Everything here but [`load`] (which reads a schedule file) is a pure function of its inputs;
//! parse errors are returned as messages that name the source, the line and what is wrong, fit to
//! print before exiting with status 2.

use serde::{Deserialize, Serialize};

use crate::signal::lerp;

/// Metres per international mile.
pub const M_PER_MILE: f64 = 1609.344;
/// Metres per second per mile per hour (exact: 1609.344 m / 3600 s).
pub const MPS_PER_MPH: f64 = 0.44704;
/// Metres per second per kilometre per hour.
pub const MPS_PER_KMH: f64 = crate::units::MPS_PER_KMH;

/// Number of 1 Hz samples of the EPA UDDS (40 CFR 86, Appendix I(a)): t = 0, 1, …, 1369 s.
pub const UDDS_SAMPLES: usize = 1370;
/// Driven length of the UDDS, s.
pub const UDDS_DURATION_S: f64 = 1369.0;
/// Nominal length of the UDDS as EPA states it, 7.45 mi, in m.
pub const UDDS_DISTANCE_M: f64 = 7.45 * M_PER_MILE;
/// End of FTP-75 phase 1 (cold-start transient), the first 505 s of the UDDS, which phase 3
/// repeats hot.
pub const FTP75_TRANSIENT_S: f64 = 505.0;
/// The hot soak between the UDDS and phase 3, engine off, s. Not driven, so not in the schedule.
pub const FTP75_HOT_SOAK_S: f64 = 600.0;
/// Driven length of FTP-75: 505 + 864 + 505 s.
pub const FTP75_DURATION_S: f64 = UDDS_DURATION_S + FTP75_TRANSIENT_S;
/// Nominal length of FTP-75 as EPA states it, 11.04 mi, in m.
pub const FTP75_DISTANCE_M: f64 = 11.04 * M_PER_MILE;
/// The three phases of the driven FTP-75 schedule, (start, end) in s of its own time axis:
/// cold-start transient, stabilized, hot-start transient.
pub const FTP75_PHASES_S: [(f64, f64); 3] = [
    (0.0, FTP75_TRANSIENT_S),
    (FTP75_TRANSIENT_S, UDDS_DURATION_S),
    (UDDS_DURATION_S, FTP75_DURATION_S),
];

/// A target-speed trace: knots at strictly increasing times, speeds ≥ 0, at least two of them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    /// Knot times, s, strictly increasing.
    pub time_s: Vec<f64>,
    /// Target speed at each knot, m/s, ≥ 0.
    pub speed_mps: Vec<f64>,
    /// What the trace is (a file name, "FTP-75", …), for messages and logs.
    pub name: String,
}

impl Schedule {
    /// A schedule from knots, checked the way [`parse`] checks a file (same length, at least two
    /// knots, finite, times strictly increasing, speeds ≥ 0); the error names the knot index.
    pub fn from_samples(
        name: &str,
        time_s: Vec<f64>,
        speed_mps: Vec<f64>,
    ) -> Result<Schedule, String> {
        if time_s.len() != speed_mps.len() {
            return Err(format!(
                "{name}: {} times but {} speeds",
                time_s.len(),
                speed_mps.len()
            ));
        }
        if time_s.len() < 2 {
            return Err(format!(
                "{name}: {} knot(s); a schedule needs at least two",
                time_s.len()
            ));
        }
        for (i, (&t, &v)) in time_s.iter().zip(&speed_mps).enumerate() {
            if !t.is_finite() || !v.is_finite() {
                return Err(format!(
                    "{name}: knot {i}: time {t} s / speed {v} m/s is not a finite number"
                ));
            }
            if v < 0.0 {
                return Err(format!("{name}: knot {i}: negative speed {v} m/s"));
            }
            if i > 0 && t <= time_s[i - 1] {
                return Err(format!(
                    "{name}: knot {i}: time {t} s is not after the previous {} s",
                    time_s[i - 1]
                ));
            }
        }
        Ok(Schedule {
            time_s,
            speed_mps,
            name: name.to_string(),
        })
    }

    /// Time of the first knot, s.
    pub fn start_s(&self) -> f64 {
        self.time_s.first().copied().unwrap_or(0.0)
    }

    /// Time of the last knot, s.
    pub fn end_s(&self) -> f64 {
        self.time_s.last().copied().unwrap_or(0.0)
    }

    /// Length of the trace, s.
    pub fn duration_s(&self) -> f64 {
        self.end_s() - self.start_s()
    }

    /// Distance covered by a vehicle that follows the trace exactly, m: the integral of the
    /// piecewise-linear speed, which the trapezoid rule gives exactly.
    pub fn distance_m(&self) -> f64 {
        self.time_s
            .windows(2)
            .zip(self.speed_mps.windows(2))
            .map(|(t, v)| 0.5 * (v[0] + v[1]) * (t[1] - t[0]))
            .sum()
    }

    /// Highest target speed, m/s.
    pub fn max_speed_mps(&self) -> f64 {
        self.speed_mps.iter().copied().fold(0.0, f64::max)
    }

    /// Index `i` of the segment [t_i, t_{i+1}) holding `t`, or `None` outside [start, end).
    /// A binary search: a driver at 1 ms asks ~10⁶ times per cycle.
    fn segment(&self, t: f64) -> Option<usize> {
        let n = self.time_s.len();
        if n < 2 || t.is_nan() || t < self.time_s[0] || t >= self.time_s[n - 1] {
            return None;
        }
        // Number of knots at or before t, ≥ 1 here; the segment starts at the last of them.
        Some(self.time_s.partition_point(|&tk| tk <= t) - 1)
    }

    /// [`Schedule::segment`] starting from where `cursor` last landed: a run that asks at rising
    /// times finds its segment in a step or two, where the binary search costs a dozen
    /// comparisons (a twentieth of the em bench's time over FTP-75 at 1 kHz). The same segment
    /// either way: the knots are strictly increasing, so only one holds `t`.
    fn segment_from(&self, cursor: &mut Cursor, t: f64) -> Option<usize> {
        let n = self.time_s.len();
        if n < 2 || t.is_nan() || t < self.time_s[0] || t >= self.time_s[n - 1] {
            return None;
        }
        let mut i = cursor.segment.min(n - 2);
        if self.time_s[i] <= t {
            // i ≤ n − 2 throughout: t < the last knot ends the walk at i = n − 2 at the latest.
            for _ in 0..Cursor::WALK {
                if t < self.time_s[i + 1] {
                    cursor.segment = i;
                    return Some(i);
                }
                i += 1;
            }
        }
        let i = self.segment(t)?;
        cursor.segment = i;
        Some(i)
    }

    /// Target speed at `t_s`, m/s: linear between knots, the end values held outside.
    pub fn speed_at(&self, t_s: f64) -> f64 {
        self.speed_in(self.segment(t_s), t_s)
    }

    /// [`Schedule::speed_at`], the segment found from `cursor`.
    pub fn speed_at_from(&self, cursor: &mut Cursor, t_s: f64) -> f64 {
        self.speed_in(self.segment_from(cursor, t_s), t_s)
    }

    fn speed_in(&self, segment: Option<usize>, t_s: f64) -> f64 {
        match segment {
            Some(i) => lerp(
                t_s,
                (self.time_s[i], self.speed_mps[i]),
                (self.time_s[i + 1], self.speed_mps[i + 1]),
            ),
            None if self.time_s.is_empty() => 0.0,
            None if t_s >= self.end_s() => *self.speed_mps.last().unwrap_or(&0.0),
            None => self.speed_mps[0], // before the start, or NaN
        }
    }

    /// Target acceleration at `t_s`, m/s²: the slope of the segment that starts at or before
    /// `t_s` (at a knot, the slope that follows it, which is what a driver acts on next);
    /// 0 outside the trace, where it holds its end speeds.
    pub fn accel_at(&self, t_s: f64) -> f64 {
        match self.segment(t_s) {
            Some(i) => {
                (self.speed_mps[i + 1] - self.speed_mps[i]) / (self.time_s[i + 1] - self.time_s[i])
            }
            None => 0.0,
        }
    }

    /// Mean target acceleration over [t0_s, t1_s], m/s²: the speed change over the span divided
    /// by its length, the average of [`Schedule::accel_at`] over it. For an empty or reversed
    /// span it is the slope at `t0_s`.
    pub fn mean_accel(&self, t0_s: f64, t1_s: f64) -> f64 {
        self.mean_accel_from(&mut Cursor::default(), &mut Cursor::default(), t0_s, t1_s)
    }

    /// [`Schedule::mean_accel`], each end's segment found from its own cursor.
    pub fn mean_accel_from(&self, from: &mut Cursor, to: &mut Cursor, t0_s: f64, t1_s: f64) -> f64 {
        if t1_s > t0_s {
            (self.speed_at_from(to, t1_s) - self.speed_at_from(from, t0_s)) / (t1_s - t0_s)
        } else {
            self.accel_at(t0_s)
        }
    }
}

/// Where in a [`Schedule`] the last lookup landed, for lookups at rising times
/// ([`Schedule::speed_at_from`]); any cursor gives the same answers, a near one sooner.
#[derive(Debug, Clone, Copy, Default)]
pub struct Cursor {
    segment: usize,
}

impl Cursor {
    /// Segments walked forward before falling back to the binary search.
    const WALK: usize = 4;
}

/// How the rows of a file are split into cells.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Separator {
    Tab,
    Semicolon,
    Comma,
    Whitespace,
}

impl Separator {
    fn split(self, line: &str) -> Vec<&str> {
        match self {
            Separator::Whitespace => line.split_whitespace().collect(),
            Separator::Tab => line.split('\t').map(str::trim).collect(),
            Separator::Semicolon => line.split(';').map(str::trim).collect(),
            Separator::Comma => line.split(',').map(str::trim).collect(),
        }
    }
}

/// What the header says about the rows that follow it.
#[derive(Debug, Clone)]
struct Layout {
    sep: Separator,
    time_col: usize,
    speed_col: usize,
    /// Column names for messages.
    time_name: String,
    speed_name: String,
    /// Unit of the speed column as written, for messages, and its factor to m/s.
    speed_unit: &'static str,
    to_mps: f64,
}

/// A cell as a finite number. Semicolon-separated files are what spreadsheets write where the
/// decimal separator is a comma, so there a comma is read as the decimal point.
fn number(cell: &str, sep: Separator) -> Option<f64> {
    let cell = cell.trim();
    let x = match cell.parse::<f64>() {
        Ok(x) => x,
        Err(_) if sep == Separator::Semicolon && cell.contains(',') => {
            cell.replace(',', ".").parse().ok()?
        }
        Err(_) => return None,
    };
    // Rust reads "NaN" and "inf" as numbers; a speed trace has no use for either.
    x.is_finite().then_some(x)
}

/// Whether a line starts with two numbers, split on any separator: the first data row.
fn starts_numeric(line: &str) -> bool {
    let cells: Vec<&str> = line
        .split(|c: char| c == ',' || c == ';' || c.is_whitespace())
        .filter(|c| !c.is_empty())
        .collect();
    cells.len() >= 2
        && cells[..2]
            .iter()
            .all(|c| number(c, Separator::Whitespace).is_some())
}

/// The speed unit a suffix names, as (canonical name, factor to m/s).
fn speed_unit(suffix: &str) -> Option<(&'static str, f64)> {
    match suffix {
        "kmh" | "km/h" | "kph" => Some(("km/h", MPS_PER_KMH)),
        "mph" => Some(("mph", MPS_PER_MPH)),
        "mps" | "m/s" => Some(("m/s", 1.0)),
        _ => None,
    }
}

/// Reads the header line (number `n`): named columns `time_s` and `speed_<unit>` (format b), or
/// EPA's two columns with the speed unit somewhere in the heading (format a).
fn layout(header: &str, n: usize) -> Result<Layout, String> {
    let sep = if header.contains('\t') {
        Separator::Tab
    } else if header.contains(';') {
        Separator::Semicolon
    } else if header.contains(',') {
        Separator::Comma
    } else {
        Separator::Whitespace
    };
    let cells: Vec<String> = sep
        .split(header)
        .iter()
        .map(|c| c.to_ascii_lowercase())
        .collect();
    // `time`, `time_<unit>`, `speed`, `speed_<unit>`; free text such as `Time (s)` is EPA's style.
    let is =
        |c: &str, base: &str| c == base || c.strip_prefix(base).is_some_and(|r| r.starts_with('_'));
    let named = cells.iter().any(|c| is(c, "time") || is(c, "speed"));
    if named {
        let mut time = None;
        let mut speed = None;
        for (i, c) in cells.iter().enumerate() {
            if time.is_none() && is(c, "time") {
                match c.as_str() {
                    "time_s" => time = Some(i),
                    "time" => {
                        return Err(format!(
                            "line {n}: column `time` carries no unit (expected `time_s`)"
                        ))
                    }
                    _ => {
                        return Err(format!(
                            "line {n}: unknown time unit in column `{c}` (expected `time_s`)"
                        ))
                    }
                }
            } else if speed.is_none() && is(c, "speed") {
                let suffix = c["speed".len()..].trim_start_matches('_');
                if suffix.is_empty() {
                    return Err(format!(
                        "line {n}: column `{c}` carries no unit (expected speed_kmh, speed_mph or speed_mps)"
                    ));
                }
                match speed_unit(suffix) {
                    Some(u) => speed = Some((i, u)),
                    None => {
                        return Err(format!(
                            "line {n}: unknown speed unit `{suffix}` in column `{c}` (expected speed_kmh, speed_mph or speed_mps)"
                        ))
                    }
                }
            }
        }
        let time_col = time.ok_or_else(|| format!("line {n}: header has no `time_s` column"))?;
        let (speed_col, (unit, to_mps)) = speed.ok_or_else(|| {
            format!("line {n}: header has no speed column (speed_kmh, speed_mph or speed_mps)")
        })?;
        return Ok(Layout {
            sep,
            time_col,
            speed_col,
            time_name: cells[time_col].clone(),
            speed_name: cells[speed_col].clone(),
            speed_unit: unit,
            to_mps,
        });
    }
    // EPA: "seconds<TAB>mph", "Test Time, secs<TAB>Target Speed, mph" (the tab is sometimes
    // spaces); the rows are time then speed, split on any run of blanks.
    let lower = header.to_ascii_lowercase();
    let unit = if lower.contains("mph") {
        ("mph", MPS_PER_MPH)
    } else if lower.contains("km/h") || lower.contains("kmh") || lower.contains("kph") {
        ("km/h", MPS_PER_KMH)
    } else {
        return Err(format!(
            "line {n}: header `{header}` names no speed unit (expected columns such as `time_s,speed_kmh`, or EPA's `seconds<TAB>mph`)"
        ));
    };
    Ok(Layout {
        sep: Separator::Whitespace,
        time_col: 0,
        speed_col: 1,
        time_name: "time".into(),
        speed_name: "speed".into(),
        speed_unit: unit.0,
        to_mps: unit.1,
    })
}

/// Read a speed schedule file; its path names it and prefixes every error.
///
/// Accepted, after an optional byte-order mark, with `#` comment lines and blank lines anywhere:
///
/// * (a) EPA's text format as published (e.g. `uddscol.txt`): one or more title lines, a heading
///   that names the speed unit (`seconds<TAB>mph`, `Test Time, secs<TAB>Target Speed, mph`),
///   then rows `time speed` separated by tabs or spaces, speed in mph (km/h if the heading says
///   km/h instead).
/// * (b) CSV/TSV with named columns: a header with `time_s` and `speed_kmh`, `speed_mph` or
///   `speed_mps` (also `speed_km/h`, `speed_kph`, `speed_m/s`), separated by commas, tabs or
///   semicolons (with semicolons a decimal comma is accepted); other columns are ignored; any
///   title lines before the header are skipped.
///
/// The header is the line just before the first row that starts with two numbers. Rows must have
/// finite numbers, strictly increasing times and speeds ≥ 0; at least two rows are needed.
pub fn load(path: &std::path::Path) -> crate::error::Result<Schedule> {
    use crate::error::Error;
    let label = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::input(&label, format!("cannot read the schedule: {e}")).caused_by(e))?;
    parse(&text, &label).map_err(|m| Error::input(&label, m))
}

/// A speed schedule's text (the formats of [`load`]); `label` (a file name) names it and
/// prefixes every error.
pub fn parse(text: &str, label: &str) -> Result<Schedule, String> {
    let text = crate::text::without_bom(text);
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
        .collect();
    let err = |what: String| format!("{label}: {what}");

    let header_at = match lines.iter().position(|(_, l)| starts_numeric(l)) {
        Some(0) => {
            return Err(err(format!(
                "line {}: data before any header; the header must name the speed unit (e.g. `time_s,speed_kmh` or `seconds<TAB>mph`)",
                lines[0].0
            )))
        }
        Some(i) => i - 1,
        None => {
            // No row starts with two numbers. Either the rows are broken (report the first one
            // that starts with a number) or there are none.
            if let Some(&(n, l)) = lines.iter().find(|(_, l)| {
                l.split(|c: char| c == ',' || c == ';' || c.is_whitespace())
                    .next()
                    .is_some_and(|c| number(c, Separator::Whitespace).is_some())
            }) {
                return Err(err(format!("line {n}: row `{l}` does not hold a numeric time and speed")));
            }
            return Err(err(match lines.last() {
                Some(&(n, _)) => format!("no data rows (the last line, {n}, is not followed by any)"),
                None => "no data rows: the text is empty".to_string(),
            }));
        }
    };
    let (header_n, header) = lines[header_at];
    // A "header" that starts with a number is a first row with a broken cell.
    if header
        .split(|c: char| c == ',' || c == ';' || c.is_whitespace())
        .next()
        .is_some_and(|c| number(c, Separator::Whitespace).is_some())
    {
        return Err(err(format!(
            "line {header_n}: row `{header}` does not hold a numeric time and speed"
        )));
    }
    let lay = layout(header, header_n).map_err(err)?;
    let need = lay.time_col.max(lay.speed_col) + 1;

    let mut time_s = Vec::new();
    let mut speed_mps = Vec::new();
    for &(n, line) in &lines[header_at + 1..] {
        let cells = lay.sep.split(line);
        if cells.len() < need {
            return Err(err(format!(
                "line {n}: {} cell(s), expected at least {need}",
                cells.len()
            )));
        }
        let cell = |col: usize, name: &str| {
            number(cells[col], lay.sep).ok_or_else(|| {
                err(format!(
                    "line {n}: non-numeric cell `{}` in column `{name}`",
                    cells[col]
                ))
            })
        };
        let t = cell(lay.time_col, &lay.time_name)?;
        let v = cell(lay.speed_col, &lay.speed_name)?;
        if let Some(&prev) = time_s.last() {
            if t <= prev {
                return Err(err(format!(
                    "line {n}: time {t} s is not after the previous row's {prev} s"
                )));
            }
        }
        if v < 0.0 {
            return Err(err(format!(
                "line {n}: negative speed {v} {}",
                lay.speed_unit
            )));
        }
        time_s.push(t);
        // + 0.0 turns a written "-0" into 0.
        speed_mps.push(v * lay.to_mps + 0.0);
    }
    match time_s.len() {
        0 => Err(err(format!(
            "no data rows after the header on line {header_n}"
        ))),
        1 => Err(err(format!(
            "only one data row after the header on line {header_n}; a schedule needs at least two"
        ))),
        _ => Ok(Schedule {
            time_s,
            speed_mps,
            name: label.to_string(),
        }),
    }
}

/// The schedule a simulation follows, if any: FTP-75 (with `build_ftp75`) built from the UDDS
/// brakeval carries or from `file`; or `file` itself; or none.
pub fn schedule(
    build_ftp75: bool,
    file: Option<&std::path::Path>,
) -> crate::error::Result<Option<Schedule>> {
    use crate::error::Error;
    let Some(path) = file else {
        return if build_ftp75 {
            // The UDDS brakeval carries (src/sim/udds.tsv).
            Ok(Some(
                ftp75(&udds()).map_err(|m| Error::input("src/sim/udds.tsv", m))?,
            ))
        } else {
            Ok(None)
        };
    };
    let loaded = load(path)?;
    if build_ftp75 {
        let label = path.display().to_string();
        Ok(Some(ftp75(&loaded).map_err(|m| Error::input(&label, m))?))
    } else {
        Ok(Some(loaded))
    }
}

/// FTP-75, the Federal Test Procedure's driving schedule, built from the EPA UDDS
/// (40 CFR 86, Appendix I(a); 40 CFR 1066.801(c)(1)):
///
/// * phase 1, cold-start transient: UDDS 0–505 s;
/// * phase 2, stabilized: UDDS 505–1369 s;
/// * a 10-min hot soak with the engine off, which is not driven and so left out;
/// * phase 3, hot-start transient: the first 505 s of the UDDS again.
///
/// The time axis runs on through the soak: UDDS knot k of phase 3 (k = 1…505) is at 1369 + k s.
/// Its knot 0 is dropped, as the UDDS ends at rest at 1369 s and starts at rest at 0 s, so the
/// two coincide. The result has 1875 knots over 1874 s and covers 11.04 mi (17.77 km).
/// [`FTP75_PHASES_S`] gives the phase boundaries on this axis.
///
/// The input is checked to be that UDDS: 1370 knots at 0, 1, …, 1369 s, 7.45 mi within 1 %, and
/// at rest at 0, 505 and 1369 s (where the phases join). Anything else is an error that says what
/// differs.
pub fn ftp75(udds: &Schedule) -> Result<Schedule, String> {
    let bad = |what: String| {
        Err(format!(
            "{}: not the EPA UDDS that FTP-75 is built from: {what} (expected {UDDS_SAMPLES} rows at 1 Hz from 0 to {UDDS_DURATION_S} s, 7.45 mi)",
            udds.name
        ))
    };
    let n = udds.time_s.len();
    if n != UDDS_SAMPLES || udds.speed_mps.len() != n {
        return bad(format!("{n} rows"));
    }
    if let Some(i) = (0..n).find(|&i| (udds.time_s[i] - i as f64).abs() > 1e-6) {
        return bad(format!(
            "row {} is at {} s, not {i} s",
            i + 1,
            udds.time_s[i]
        ));
    }
    let miles = udds.distance_m() / M_PER_MILE;
    if (udds.distance_m() / UDDS_DISTANCE_M - 1.0).abs() > 0.01 {
        return bad(format!("it covers {miles:.3} mi"));
    }
    let transient = FTP75_TRANSIENT_S as usize;
    for t in [0, transient, n - 1] {
        if udds.speed_mps[t] > 1e-9 {
            return bad(format!(
                "it is not at rest at {t} s ({:.2} m/s)",
                udds.speed_mps[t]
            ));
        }
    }
    let mut time_s = udds.time_s.clone();
    let mut speed_mps = udds.speed_mps.clone();
    for k in 1..=transient {
        time_s.push(UDDS_DURATION_S + udds.time_s[k]);
        speed_mps.push(udds.speed_mps[k]);
    }
    Ok(Schedule {
        time_s,
        speed_mps,
        name: "FTP-75".to_string(),
    })
}

/// The EPA Urban Dynamometer Driving Schedule (the first 1370 s of FTP-75), carried in the
/// repository as `src/sim/udds.tsv`: the EPA's uddscol.txt, a US Government work in the public
/// domain.
pub const UDDS_TSV: &str = include_str!("udds.tsv");

/// The UDDS schedule brakeval carries ([`UDDS_TSV`]).
pub fn udds() -> Schedule {
    parse(UDDS_TSV, "src/sim/udds.tsv")
        .unwrap_or_else(|e| unreachable!("the shipped UDDS parses: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_epa_text_with_tabs_and_spaces() {
        let text = "UDDSCOL.TXT\tEPA Urban Dynamometer Driving Schedule\n\
                    Test Time, secs  Target Speed, mph\n\
                    0\t0.0\n1  3.0\n2 \t 22.5\r\n\n3\t0\n";
        let s = parse(text, "udds.txt").unwrap();
        assert_eq!(s.time_s, vec![0.0, 1.0, 2.0, 3.0]);
        assert!((s.speed_mps[1] - 3.0 * 0.44704).abs() < 1e-12);
        assert!((s.speed_mps[2] - 22.5 * 0.44704).abs() < 1e-12);
        assert_eq!(s.name, "udds.txt");

        let short = parse("EPA Highway\nseconds\tmph\n0\t0\n1\t1\n", "hwy").unwrap();
        assert_eq!(short.speed_mps, vec![0.0, MPS_PER_MPH]);
    }

    #[test]
    fn parses_named_columns_in_all_units_and_separators() {
        let kmh = parse(
            "# a comment\ntime_s,speed_kmh\n0,0\n1,36\n# between rows\n3,72\n",
            "a.csv",
        )
        .unwrap();
        assert_eq!(kmh.time_s, vec![0.0, 1.0, 3.0]);
        assert!((kmh.speed_mps[1] - 10.0).abs() < 1e-12 && (kmh.speed_mps[2] - 20.0).abs() < 1e-12);

        let mph = parse("time_s\tspeed_mph\n0\t0\n1\t10\n", "b.tsv").unwrap();
        assert!((mph.speed_mps[1] - 4.4704).abs() < 1e-12);

        // Extra columns in any order, a semicolon file with decimal commas.
        let mps = parse(
            "Title line\nSPEED_MPS; grade_pct; time_s\n0,5;0;0\n1,25;0;0,5\n",
            "c.csv",
        )
        .unwrap();
        assert_eq!(mps.time_s, vec![0.0, 0.5]);
        assert_eq!(mps.speed_mps, vec![0.5, 1.25]);
    }

    #[test]
    fn errors_name_the_line_and_the_fault() {
        let e = |text: &str| parse(text, "f.csv").unwrap_err();
        assert_eq!(
            e("time_s,speed_kmh\n0,0\n1,abc\n"),
            "f.csv: line 3: non-numeric cell `abc` in column `speed_kmh`"
        );
        assert_eq!(
            e("time_s,speed_kmh\n0,0\n1,nan\n"),
            "f.csv: line 3: non-numeric cell `nan` in column `speed_kmh`"
        );
        assert_eq!(
            e("# c\ntime_s,speed_kmh\n0,0\n2,1\n2,3\n"),
            "f.csv: line 5: time 2 s is not after the previous row's 2 s"
        );
        assert_eq!(
            e("time_s,speed_kmh\n0,0\n1,-4\n"),
            "f.csv: line 3: negative speed -4 km/h"
        );
        assert_eq!(
            e("# only\ntime_s,speed_kmh\n"),
            "f.csv: no data rows (the last line, 2, is not followed by any)"
        );
        assert_eq!(e(""), "f.csv: no data rows: the text is empty");
        assert_eq!(
            e("time_s,speed_kmh\n0,0\n"),
            "f.csv: only one data row after the header on line 1; a schedule needs at least two"
        );
        assert!(e("time_s,speed_knots\n0,0\n1,2\n")
            .starts_with("f.csv: line 1: unknown speed unit `knots` in column `speed_knots`"));
        assert!(e("time_s,speed\n0,0\n1,2\n")
            .starts_with("f.csv: line 1: column `speed` carries no unit"));
        assert!(e("time_min,speed_kmh\n0,0\n1,2\n")
            .starts_with("f.csv: line 1: unknown time unit in column `time_min`"));
        assert!(e("Title\nseconds\tknots\n0\t0\n1\t2\n")
            .starts_with("f.csv: line 2: header `seconds\tknots` names no speed unit"));
        assert!(e("0,0\n1,2\n").starts_with("f.csv: line 1: data before any header"));
        assert_eq!(
            e("time_s,speed_kmh\n0,x\n1,2\n"),
            "f.csv: line 2: row `0,x` does not hold a numeric time and speed"
        );
        assert_eq!(
            e("time_s,speed_kmh\n0,0\n1\n"),
            "f.csv: line 3: 1 cell(s), expected at least 2"
        );
    }

    #[test]
    fn a_cursor_finds_the_segment_the_binary_search_finds() {
        // Uneven knots; times rising in small and large steps, then falling, then jumping about,
        // outside the trace and at the knots themselves.
        let time_s: Vec<f64> = (0..60).map(|i| i as f64 + 0.3 * (i % 3) as f64).collect();
        let speed_mps: Vec<f64> = (0..60).map(|i| ((i * 7) % 11) as f64).collect();
        let s = Schedule::from_samples("t", time_s.clone(), speed_mps).unwrap();
        let mut times: Vec<f64> = (-20..700).map(|k| k as f64 * 0.087).collect();
        times.extend((0..300).rev().map(|k| k as f64 * 0.21));
        times.extend((0..500).map(|k| ((k * 7919) % 6500) as f64 * 0.01 - 2.0));
        times.extend(time_s.iter().copied());
        times.extend([f64::NAN, 59.6, 1e9, -1e9]);
        let mut cursor = Cursor::default();
        let (mut from, mut to) = (Cursor::default(), Cursor::default());
        for &t in &times {
            assert_eq!(s.segment_from(&mut cursor, t), s.segment(t), "t = {t}");
            assert_eq!(
                s.speed_at_from(&mut cursor, t).to_bits(),
                s.speed_at(t).to_bits(),
                "t = {t}"
            );
            assert_eq!(
                s.mean_accel_from(&mut from, &mut to, t - 0.4, t + 0.4)
                    .to_bits(),
                s.mean_accel(t - 0.4, t + 0.4).to_bits(),
                "t = {t}"
            );
        }
    }

    #[test]
    fn interpolation_slope_and_distance() {
        let s = Schedule::from_samples("t", vec![0.0, 2.0, 4.0], vec![0.0, 4.0, 4.0]).unwrap();
        assert_eq!(s.speed_at(1.0), 2.0);
        assert_eq!(s.speed_at(-1.0), 0.0);
        assert_eq!(s.speed_at(9.0), 4.0);
        assert_eq!(s.accel_at(0.0), 2.0);
        assert_eq!(s.accel_at(2.0), 0.0); // at a knot: the slope that follows
        assert_eq!(s.accel_at(4.0), 0.0);
        assert_eq!(s.mean_accel(1.0, 3.0), 1.0);
        assert_eq!(s.duration_s(), 4.0);
        assert_eq!(s.distance_m(), 4.0 + 8.0);
        assert!(Schedule::from_samples("t", vec![0.0, 0.0], vec![0.0, 1.0]).is_err());
        assert!(Schedule::from_samples("t", vec![0.0, 1.0], vec![0.0, -1.0]).is_err());
    }

    #[test]
    fn real_udds() {
        let u = udds();
        let miles = u.distance_m() / M_PER_MILE;
        let max_mph = u.max_speed_mps() / MPS_PER_MPH;
        println!(
            "UDDS: {} samples, {} s, {miles:.3} mi, max {max_mph:.1} mph",
            u.time_s.len(),
            u.duration_s()
        );
        assert_eq!(u.time_s.len(), 1370);
        assert_eq!(u.duration_s(), 1369.0);
        assert!((miles / 7.45 - 1.0).abs() < 0.01, "{miles} mi");
        assert!((max_mph - 56.7).abs() < 1e-9, "{max_mph} mph");
    }

    #[test]
    fn ftp75_from_the_udds() {
        let u = udds();
        let f = ftp75(&u).unwrap();
        let miles = f.distance_m() / M_PER_MILE;
        println!(
            "FTP-75: {} samples, {} s, {miles:.3} mi = {:.2} km",
            f.time_s.len(),
            f.duration_s(),
            f.distance_m() / 1000.0
        );
        assert_eq!(f.duration_s(), 1874.0);
        assert_eq!(f.time_s.len(), 1875);
        assert!((miles / 11.04 - 1.0).abs() < 0.01, "{miles} mi");
        // Phases 1 + 2 are the UDDS; phase 3 is the first 505 s of it, knot for knot.
        assert_eq!(&f.speed_mps[..1370], &u.speed_mps[..]);
        assert_eq!(&f.speed_mps[1369..], &u.speed_mps[..506]);
        for k in 0..=5050 {
            let t = k as f64 * 0.1;
            assert!(
                (f.speed_at(1369.0 + t) - u.speed_at(t)).abs() < 1e-9,
                "t = {t}"
            );
        }
        assert!(f.time_s.windows(2).all(|w| w[1] - w[0] == 1.0));
        let (p3_start, p3_end) = FTP75_PHASES_S[2];
        assert_eq!((p3_start, p3_end), (1369.0, 1874.0));

        // Anything but the UDDS is refused, saying why.
        let short = Schedule {
            time_s: u.time_s[..1000].to_vec(),
            speed_mps: u.speed_mps[..1000].to_vec(),
            name: "x".into(),
        };
        assert!(ftp75(&short).unwrap_err().contains("1000 rows"));
        let mut fast = u.clone();
        fast.speed_mps.iter_mut().for_each(|v| *v *= 1.1);
        assert!(ftp75(&fast).unwrap_err().contains("mi"));
    }
}
