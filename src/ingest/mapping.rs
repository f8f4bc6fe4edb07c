//! The mapping file (TOML): how a log that does not use the canonical names is read.
//!
//! ```toml
//! [run]                      # metadata the log does not carry itself (all optional)
//! source = "road"            # road | bench
//! mu = 0.78                  # or: mu = { fl = 0.78, fr = 0.27, rl = 0.78, rr = 0.27 }
//! condition = "high"
//! dynamic_radius_m = 0.37    # for wheel speeds given as angular speeds (rpm, rad/s)
//! tags = { driver = "A. N. Other" }
//!
//! [time]
//! column = "Time"            # CSV column holding time (default: time_s, time_ms, ...)
//! field = "stamp.sec"        # MCAP field holding time in every mapped message (default: time_s)
//! unit = "ms"                # s | ms | us | ns (default s)
//!
//! [signals.vehicle_speed_mps]   # key: the canonical signal name
//! column = "Speed_Correvit"     # CSV column (or MDF4 channel name) ...
//! group = "GPS"                 # MDF4 only: of several channels of that name, the one whose
//!                               # channel group has this acquisition or source name
//! topic = "/gps/speed"          # ... or MCAP topic and field path (dots descend into objects)
//! field = "twist.linear_x"
//! unit = "km/h"                 # the column's unit; converted to SI at ingest
//! scale = 1.0                   # an extra factor (calibration, sign), applied before the unit
//!
//! [csv]                      # how a CSV export is laid out (all optional)
//! delimiter = ";"            # one character: "," (default), ";", "\t" (or "tab"), "|"
//! decimal_comma = true       # 12,5 means 12.5 (needs a delimiter other than ",")
//! header_line = 14           # 1-based line of the header row (default: automatic, see below)
//! units_row = true           # the row after the header gives each column's unit (default: automatic)
//! ```
//!
//! CSV layout. Without `header_line`, the header is the first non-blank line, unless the file
//! opens with a block of metadata lines ended by a blank line, as AiM and similar loggers write
//! (`"Format","AiM CSV File"`, `"Session","..."`, ...): when the first line has at most two cells,
//! no line of the block starts with a number, and the first line after the blank has at least
//! three cells that are all names (none blank, none a number), the block is metadata (kept as the
//! run's tags) and that line is the header. Without `units_row`, the row after the header is a
//! units row when its cell in the time column is a time unit (`s`, `ms`, `[s]`, ...);
//! `units_row = false` turns that off. A unit from the units row serves a column whose unit is
//! given nowhere else; where the column's name (`vehicle_speed_kmh`) or the mapping file (`unit`)
//! gives one too, the two must agree, else it is an error (one of them is wrong, and a guess would
//! give wrong figures). Blank lines between the header, the units row and the data are skipped.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::run::{is_friction_coefficient, Quantity, Signal, Source, SurfaceMu, MAX_FRICTION};
use crate::units::{time_unit_to_s, Unit};

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct MappingFile {
    #[serde(default)]
    run: RunSection,
    #[serde(default)]
    time: TimeSection,
    #[serde(default)]
    signals: BTreeMap<String, SignalSection>,
    #[serde(default)]
    csv: CsvSection,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct CsvSection {
    delimiter: Option<String>,
    decimal_comma: Option<bool>,
    header_line: Option<i64>,
    units_row: Option<bool>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct RunSection {
    source: Option<String>,
    mu: Option<MuSpec>,
    condition: Option<String>,
    dynamic_radius_m: Option<f64>,
    #[serde(default)]
    tags: BTreeMap<String, String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
enum MuSpec {
    Uniform(f64),
    PerWheel { fl: f64, fr: f64, rl: f64, rr: f64 },
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct TimeSection {
    column: Option<String>,
    field: Option<String>,
    unit: Option<String>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SignalSection {
    column: Option<String>,
    group: Option<String>,
    topic: Option<String>,
    field: Option<String>,
    unit: Option<String>,
    scale: Option<f64>,
    dynamic_radius_m: Option<f64>,
}

/// Where one canonical signal comes from and how to convert it.
#[derive(Debug, Clone, PartialEq)]
pub struct SignalSource {
    /// The canonical signal (the `[signals.NAME]` key).
    pub signal: Signal,
    /// CSV column name (an MDF4 log: the channel name).
    pub column: Option<String>,
    /// MDF4: the channel group (its acquisition name or source name) of the channel `column`
    /// names, when several channels have that name.
    pub group: Option<String>,
    /// MCAP topic and field path.
    pub topic: Option<String>,
    /// The field path in the topic's messages (`twist.linear_x`; dots descend into objects).
    pub field: Option<String>,
    /// Factor from the raw number to SI (unit × scale × radius for angular wheel speeds).
    pub to_si: f64,
    /// The unit the mapping file gives (`None`: not given, SI assumed unless a CSV units row says).
    pub unit: Option<Unit>,
    /// The extra factor (`scale`), and the dynamic radius for angular wheel speeds, to convert a
    /// unit found elsewhere (a CSV units row).
    pub scale: f64,
    /// The dynamic tyre radius, m: the signal's own, else the `[run]` one (`None`: neither given).
    pub dynamic_radius_m: Option<f64>,
}

/// How a CSV file is laid out (the mapping file's `[csv]` section).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CsvFormat {
    /// The byte between cells.
    pub delimiter: u8,
    /// `12,5` is 12.5.
    pub decimal_comma: bool,
    /// 1-based line of the header row; `None`: found automatically.
    pub header_line: Option<usize>,
    /// A units row follows the header: `Some(true)` yes, `Some(false)` no, `None` when its
    /// time cell is a time unit.
    pub units_row: Option<bool>,
}

impl Default for CsvFormat {
    fn default() -> Self {
        CsvFormat {
            delimiter: b',',
            decimal_comma: false,
            header_line: None,
            units_row: None,
        }
    }
}

impl CsvFormat {
    /// The delimiter as a mapping file spells it, for messages.
    pub fn delimiter_name(delimiter: u8) -> &'static str {
        match delimiter {
            b',' => "\",\"",
            b';' => "\";\"",
            b'\t' => "\"\\t\"",
            b'|' => "\"|\"",
            _ => "?",
        }
    }
}

/// A validated mapping file.
#[derive(Debug, Clone, Default)]
pub struct Mapping {
    /// The mapping file's path (or the label it was parsed under), naming it in messages.
    pub path: String,
    /// `[run] source`, road or bench, which overrides the log's own metadata (`None`: not given).
    pub source: Option<Source>,
    /// `[run] mu`, the surface's friction coefficient, uniform or per wheel (`None`: not given).
    pub mu: Option<SurfaceMu>,
    /// `[run] condition`, the test condition's name (`None`: not given).
    pub condition: Option<String>,
    /// `[run] dynamic_radius_m`, the dynamic tyre radius in m, for angular wheel speeds without one of their own.
    pub dynamic_radius_m: Option<f64>,
    /// `[run] tags`, added to the run's tags.
    pub tags: BTreeMap<String, String>,
    /// `[time] column`, the CSV column holding time (`None`: found by its canonical name, `time_s`, `time_ms`, ...).
    pub time_column: Option<String>,
    /// `[time] field`, the MCAP field holding time in every mapped message (`None`: [`super::mcap::DEFAULT_TIME_FIELDS`]).
    pub time_field: Option<String>,
    /// The factor from the `[time]` unit to seconds; 1 when no unit is given.
    pub time_to_s: f64,
    /// The factor of the `[time]` unit when the file gives one.
    pub time_unit_to_s: Option<f64>,
    /// The `[signals.*]` sections, one per mapped signal.
    pub signals: Vec<SignalSource>,
    /// The `[csv]` section: how a CSV export is laid out.
    pub csv: CsvFormat,
}

impl Mapping {
    /// Read and validate the mapping file at `path`.
    pub fn load(path: &Path) -> Result<Mapping> {
        let label = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| {
            Error::usage(&label, format!("cannot read the mapping file: {e}")).caused_by(e)
        })?;
        Mapping::parse(&text, &label)
    }

    /// Parse and validate a mapping file's text; `label` names it in messages.
    pub fn parse(text: &str, label: &str) -> Result<Mapping> {
        let file: MappingFile = toml::from_str(text)
            .map_err(|e| Error::usage(label, format!("not a valid mapping file: {e}")))?;
        let bad = |msg: String| Error::usage(label, msg);

        let source = match &file.run.source {
            None => None,
            Some(s) => Some(Source::parse(s).ok_or_else(|| {
                bad(format!(
                    "[run] source = \"{s}\" is neither \"road\" nor \"bench\""
                ))
            })?),
        };
        let mu = file.run.mu.as_ref().map(|m| match *m {
            MuSpec::Uniform(k) => SurfaceMu::uniform(k),
            MuSpec::PerWheel { fl, fr, rl, rr } => SurfaceMu([fl, fr, rl, rr]),
        });
        if let Some(SurfaceMu(values)) = mu {
            if !values.iter().all(|&k| is_friction_coefficient(k)) {
                return Err(bad(format!(
                    "[run] mu {values:?} must lie in (0, {MAX_FRICTION}]"
                )));
            }
        }
        if let Some(r) = file.run.dynamic_radius_m {
            check_radius(r).map_err(|m| bad(format!("[run] dynamic_radius_m: {m}")))?;
        }
        let time_unit = match &file.time.unit {
            None => None,
            Some(u) => Some(
                time_unit_to_s(u)
                    .ok_or_else(|| bad(format!("[time] unit = \"{u}\": use s, ms, us or ns")))?,
            ),
        };
        let csv = csv_format(&file.csv).map_err(bad)?;

        let mut signals = Vec::new();
        for (name, section) in &file.signals {
            let signal = Signal::from_canonical(name).ok_or_else(|| {
                let names: Vec<String> = Signal::all().iter().map(|s| s.canonical()).collect();
                bad(format!(
                    "[signals.{name}] is not a canonical signal; use one of {}",
                    names.join(", ")
                ))
            })?;
            signals.push(resolve_signal(signal, section, file.run.dynamic_radius_m).map_err(bad)?);
        }
        Ok(Mapping {
            path: label.to_string(),
            source,
            mu,
            condition: file.run.condition.clone(),
            dynamic_radius_m: file.run.dynamic_radius_m,
            tags: file.run.tags.clone(),
            time_column: file.time.column.clone(),
            time_field: file.time.field.clone(),
            time_to_s: time_unit.unwrap_or(1.0),
            time_unit_to_s: time_unit,
            signals,
            csv,
        })
    }

    /// Where `signal` comes from, if the file maps it.
    pub fn signal(&self, signal: Signal) -> Option<&SignalSource> {
        self.signals.iter().find(|s| s.signal == signal)
    }
}

fn csv_format(section: &CsvSection) -> std::result::Result<CsvFormat, String> {
    let mut format = CsvFormat::default();
    if let Some(d) = &section.delimiter {
        format.delimiter = match d.as_str() {
            "," => b',',
            ";" => b';',
            "\t" | "tab" => b'\t',
            "|" => b'|',
            _ => {
                return Err(format!(
                    "[csv] delimiter = {d:?} is not one of \",\", \";\", \"\\t\" (tab), \"|\""
                ))
            }
        };
    }
    format.decimal_comma = section.decimal_comma.unwrap_or(false);
    if format.decimal_comma && format.delimiter == b',' {
        return Err("[csv] decimal_comma = true needs a delimiter other than \",\" (cells such as 12,5 would be split); set delimiter = \";\"".into());
    }
    if let Some(n) = section.header_line {
        if n < 1 {
            return Err(format!("[csv] header_line = {n}: lines are counted from 1"));
        }
        format.header_line = Some(n as usize);
    }
    format.units_row = section.units_row;
    Ok(format)
}

fn check_radius(r: f64) -> std::result::Result<(), String> {
    if r > 0.05 && r < 2.0 {
        Ok(())
    } else {
        Err(format!(
            "{r} m is not a plausible tyre radius (0.05 to 2 m)"
        ))
    }
}

fn resolve_signal(
    signal: Signal,
    section: &SignalSection,
    run_radius_m: Option<f64>,
) -> std::result::Result<SignalSource, String> {
    let name = signal.canonical();
    let unit = match &section.unit {
        None => Unit::si(signal.quantity()),
        Some(u) => Unit::parse(u).ok_or_else(|| {
            format!(
                "[signals.{name}] unit = \"{u}\" is not understood; use one of {}",
                Unit::spellings_for(signal.quantity()).join(", ")
            )
        })?,
    };
    let radius = section.dynamic_radius_m.or(run_radius_m);
    let to_si = unit_factor(signal, unit, radius).map_err(|m| format!("[signals.{name}] {m}"))?;
    let scale = section.scale.unwrap_or(1.0);
    if !(scale.is_finite() && scale != 0.0) {
        return Err(format!(
            "[signals.{name}] scale = {scale} must be a finite, non-zero number"
        ));
    }
    if section.column.is_none() && section.topic.is_none() {
        return Err(format!(
            "[signals.{name}] names neither a column (CSV, or an MDF4 channel) nor a topic (MCAP)"
        ));
    }
    Ok(SignalSource {
        signal,
        column: section.column.clone(),
        group: section.group.clone(),
        topic: section.topic.clone(),
        field: section.field.clone(),
        to_si: to_si * scale,
        unit: section.unit.is_some().then_some(unit),
        scale,
        dynamic_radius_m: radius,
    })
}

/// The factor from a number in `unit` to the SI value of `signal`; angular wheel speeds need the
/// dynamic radius (v = ω·R_dyn).
pub fn unit_factor(
    signal: Signal,
    unit: Unit,
    radius_m: Option<f64>,
) -> std::result::Result<f64, String> {
    let quantity = signal.quantity();
    if !unit.fits(quantity)
        || (unit.quantity == Quantity::AngularRate
            && quantity == Quantity::Speed
            && !signal.is_wheel_speed())
    {
        return Err(format!(
            "unit {} does not measure what {} is; use one of {}",
            unit.suffix,
            signal.canonical(),
            Unit::spellings_for(quantity)
                .into_iter()
                .filter(|s| signal.is_wheel_speed()
                    || Unit::parse(s)
                        .map(|u| u.quantity == quantity)
                        .unwrap_or(false))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if unit.quantity == Quantity::AngularRate && quantity == Quantity::Speed {
        let r = radius_m.ok_or_else(|| {
            format!(
                "{} is an angular speed ({}); give the dynamic tyre radius as dynamic_radius_m in the mapping file's [run] section",
                signal.base(),
                unit.suffix
            )
        })?;
        check_radius(r)?;
        return Ok(unit.to_si * r);
    }
    Ok(unit.to_si)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_a_full_mapping() {
        let m = Mapping::parse(
            r#"
            [run]
            source = "bench"
            mu = { fl = 0.78, fr = 0.27, rl = 0.78, rr = 0.27 }
            dynamic_radius_m = 0.37
            [time]
            column = "t"
            unit = "ms"
            [signals.vehicle_speed_mps]
            column = "v"
            unit = "km/h"
            [signals.wheel_speed_fl_mps]
            column = "n_fl"
            unit = "rpm"
            "#,
            "m.toml",
        )
        .unwrap();
        assert_eq!(m.source, Some(Source::Bench));
        assert_eq!(m.mu.unwrap().uniform_value(), None);
        assert_eq!(m.time_to_s, 1e-3);
        let v = m.signal(Signal::VehicleSpeed).unwrap();
        assert!((v.to_si - 1.0 / 3.6).abs() < 1e-15);
        let w = m.signal(Signal::WheelSpeed(crate::run::Wheel::Fl)).unwrap();
        assert!((w.to_si - std::f64::consts::PI / 30.0 * 0.37).abs() < 1e-15);
    }

    #[test]
    fn reads_the_csv_section() {
        let m = Mapping::parse(
            "[csv]\ndelimiter = \";\"\ndecimal_comma = true\nheader_line = 14\nunits_row = true\n[signals.pedal_force_n]\ncolumn = \"F\"\nscale = -1.0\n",
            "m.toml",
        )
        .unwrap();
        assert_eq!(
            m.csv,
            CsvFormat {
                delimiter: b';',
                decimal_comma: true,
                header_line: Some(14),
                units_row: Some(true)
            }
        );
        // No unit given: SI, and a units row may give one.
        let f = m.signal(Signal::PedalForce).unwrap();
        assert_eq!((f.unit, f.scale, f.to_si), (None, -1.0, -1.0));
        assert_eq!(m.time_unit_to_s, None);
        for spelling in ["\\t", "tab"] {
            let m =
                Mapping::parse(&format!("[csv]\ndelimiter = \"{spelling}\"\n"), "m.toml").unwrap();
            assert_eq!(m.csv.delimiter, b'\t', "{spelling}");
        }
        let m = Mapping::parse("", "m.toml").unwrap();
        assert_eq!(m.csv, CsvFormat::default());
        assert_eq!(m.csv.delimiter, b',');
    }

    #[test]
    fn rejects_what_it_cannot_use() {
        for (text, needle) in [
            ("[signals.speed]\ncolumn='v'", "not a canonical signal"),
            (
                "[signals.vehicle_speed_mps]\ncolumn='v'\nunit='bar'",
                "does not measure",
            ),
            (
                "[signals.wheel_speed_fl_mps]\ncolumn='v'\nunit='rpm'",
                "dynamic tyre radius",
            ),
            ("[run]\nsource='track'", "neither"),
            ("[run]\nmu=3.0", "(0, 1.5]"),
            ("[bogus]\nx=1", "not a valid mapping file"),
            ("[csv]\ndelimiter = \"::\"", "is not one of"),
            (
                "[csv]\ndecimal_comma = true",
                "needs a delimiter other than",
            ),
            ("[csv]\nheader_line = 0", "counted from 1"),
        ] {
            let err = Mapping::parse(text, "m.toml").unwrap_err();
            assert!(err.message.contains(needle), "{text}: {}", err.message);
        }
    }
}
