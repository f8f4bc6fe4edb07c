//! Bench against road from files, all that `brakeval compare` works out before it formats: each
//! side's files (one a side, lists paired by position, or a manifest) read in parallel, the
//! conditions named, a condition's repeats pooled (each side's mean, and Welch's interval of each
//! difference: [`repeats`]), and the difference table
//! ([`compare::differences`]). A library caller given the command's inputs gets the command's
//! answer: [`compare_files`], or [`compare()`] for one file a side.

use std::path::{Path, PathBuf};

use crate::analysis::compare::{self, ConditionFigures, Difference, Side};
use crate::analysis::inputs::{read_side_manifest, SideFile};
use crate::analysis::repeats::{self, RepeatDifference};
use crate::analysis::traces::StopTrace;
use crate::batch;
use crate::error::{Error, Result};
use crate::evaluate::Options;
use crate::run::Source;

/// The files of a comparison, as `brakeval compare` takes them.
#[derive(Debug, Clone, PartialEq)]
pub enum Files {
    /// One file a side (`compare BENCH ROAD`): both are needed, and one that cannot be read is
    /// the comparison's error.
    Pair {
        /// The bench side: a log or a metrics table.
        bench: PathBuf,
        /// The road side (the reference): a log or a metrics table.
        road: PathBuf,
    },
    /// Any number of files a side, repeats of a condition included (`--bench … --road …`, or a
    /// manifest): a file that cannot be read is reported beside the comparison of the others.
    Campaign(Vec<SideFile>),
}

impl Files {
    /// The files of `--bench` and `--road`, each side in its order. With `conditions`, the two
    /// lists pair up one to one, by position, and the i-th pair is filed under the i-th name.
    pub fn lists(bench: &[PathBuf], road: &[PathBuf], conditions: &[String]) -> Result<Files> {
        if !conditions.is_empty() {
            if bench.len() != road.len() {
                return Err(Error::usage(
                    "--bench/--road",
                    format!(
                        "{} bench and {} road files: with --conditions they pair up one to one",
                        bench.len(),
                        road.len()
                    ),
                ));
            }
            if conditions.len() != bench.len() {
                return Err(Error::usage(
                    "--conditions",
                    format!("{} names for {} pairs", conditions.len(), bench.len()),
                ));
            }
        }
        let side = |side: Source, files: &[PathBuf]| -> Vec<SideFile> {
            files
                .iter()
                .enumerate()
                .map(|(i, path)| SideFile {
                    side,
                    path: path.clone(),
                    condition: conditions.get(i).cloned(),
                })
                .collect()
        };
        Ok(Files::Campaign(
            side(Source::Bench, bench)
                .into_iter()
                .chain(side(Source::Road, road))
                .collect(),
        ))
    }

    /// The files a manifest names ([`read_side_manifest`]: side, file and condition columns).
    pub fn manifest(path: &Path) -> Result<Files> {
        Ok(Files::Campaign(read_side_manifest(path)?))
    }

    /// Every file with its side, in the order given (a pair's bench first).
    fn side_files(&self) -> Vec<SideFile> {
        match self {
            Files::Pair { bench, road } => [(Source::Bench, bench), (Source::Road, road)]
                .into_iter()
                .map(|(side, path)| SideFile {
                    side,
                    path: path.clone(),
                    condition: None,
                })
                .collect(),
            Files::Campaign(files) => files.clone(),
        }
    }
}

/// How each side's logs are read and measured; metrics tables are taken as they are.
#[derive(Debug, Clone, Default)]
pub struct SideOptions {
    /// The bench side's.
    pub bench: Options,
    /// The road side's.
    pub road: Options,
    /// Keep each stop's time series (a report plots them).
    pub traces: bool,
}

impl SideOptions {
    /// Both sides read and measured alike, without time series.
    pub fn same(options: &Options) -> SideOptions {
        SideOptions {
            bench: options.clone(),
            road: options.clone(),
            traces: false,
        }
    }

    fn of(&self, side: Source) -> &Options {
        if side == Source::Bench {
            &self.bench
        } else {
            &self.road
        }
    }
}

/// Both sides as read, every file of each after the other in the order given.
#[derive(Debug, Clone, Default)]
pub struct Sides {
    /// The bench side.
    pub bench: Side,
    /// The road side.
    pub road: Side,
    /// What a reader should be warned of (a log given as the other rig's), file by file in the
    /// order given.
    pub warnings: Vec<String>,
    /// The files of a campaign that could not be read, in the order given.
    pub errors: Vec<Error>,
    /// What stops the comparison before it is computed ([`Sides::ready`]).
    fatal: Option<Error>,
}

/// Read every file of `files`, in parallel (`progress` is called as each is done), each with its
/// side's options; a condition named for a file is given to its stop. A file that cannot be read
/// is an error in [`Sides::errors`], and [`Sides::ready`] says whether the rest can be compared.
pub fn read_sides(files: &Files, options: &SideOptions, progress: &(dyn Fn() + Sync)) -> Sides {
    let list = files.side_files();
    let results = batch::map(&list, progress, |file| {
        compare::read_side(&file.path, file.side, options.of(file.side), options.traces)
    });
    let mut sides = Sides::default();
    for (file, result) in list.iter().zip(results) {
        let mut side = match result {
            Ok(side) => side,
            Err(e) => {
                sides.errors.push(e);
                continue;
            }
        };
        sides.warnings.extend(side.warnings.iter().cloned());
        if let Some(name) = &file.condition {
            if side.figures.len() != 1 {
                sides.fatal.get_or_insert_with(|| {
                    Error::usage(
                        "--conditions",
                        "names conditions of logs (one stop each), not of tables",
                    )
                });
                continue;
            }
            side.figures[0].condition = name.clone();
            side.traces
                .iter_mut()
                .for_each(|t| t.condition = name.clone());
            side.logs
                .iter_mut()
                .for_each(|l| l.conditions = vec![name.clone()]);
        }
        if file.side == Source::Bench {
            sides.bench.extend(side);
        } else {
            sides.road.extend(side);
        }
    }
    if let Files::Pair { .. } = files {
        if sides.fatal.is_none() {
            sides.fatal = sides.errors.first().cloned();
        }
    }
    sides
}

/// What a comparison computes: each side's figures per condition, the difference table and,
/// when a condition is measured more than once on a side, the differences over its repeats.
#[derive(Debug, Clone, PartialEq)]
pub struct Compared {
    /// The bench side, one row per condition: the mean of its repeats when the sides are
    /// compared over repeats, the figures as read otherwise.
    pub bench: Vec<ConditionFigures>,
    /// The road side, likewise.
    pub road: Vec<ConditionFigures>,
    /// The difference table of those rows, road as the reference.
    pub differences: Vec<Difference>,
    /// With repeats, each difference over them with Welch's interval.
    pub repeats: Option<Vec<RepeatDifference>>,
}

impl Sides {
    /// Whether the sides can be compared: not when a file of a pair could not be read (the
    /// bench's error first), nor when a condition was named for a metrics table of several rows.
    /// A campaign's unreadable files stay in [`Sides::errors`] and the others are compared.
    pub fn ready(&self) -> Result<()> {
        match &self.fatal {
            Some(e) => Err(e.clone()),
            None => Ok(()),
        }
    }

    /// The comparison of the two sides: over repeats when some condition is measured more than
    /// once on a side (each side's mean per condition), of the figures as read otherwise. A
    /// condition on one side only is an error, as is anything [`Sides::ready`] refuses.
    pub fn compare(&self) -> Result<Compared> {
        self.ready()?;
        let (bench, road) = (&self.bench.figures, &self.road.figures);
        let over_repeats =
            repeats::has_repeats(bench, road).then(|| repeats::differences(bench, road));
        let (bench, road) = if over_repeats.is_some() {
            (repeats::means(bench), repeats::means(road))
        } else {
            (bench.clone(), road.clone())
        };
        let differences = compare::differences(&bench, &road)?;
        Ok(Compared {
            bench,
            road,
            differences,
            repeats: over_repeats,
        })
    }

    /// Each bench trace beside the road trace of its condition, for the conditions both sides
    /// have as logs read with [`SideOptions::traces`].
    pub fn paired_traces(&self) -> Vec<(StopTrace, StopTrace)> {
        self.bench
            .traces
            .iter()
            .filter_map(|b| {
                self.road
                    .traces
                    .iter()
                    .find(|r| r.condition == b.condition)
                    .map(|r| (b.clone(), r.clone()))
            })
            .collect()
    }
}

/// Bench against road as `brakeval compare` computes it from the same files and options: the
/// sides as read (with a campaign's unreadable files in [`Sides::errors`]) and their comparison.
pub fn compare_files(files: &Files, options: &SideOptions) -> Result<(Sides, Compared)> {
    let sides = read_sides(files, options, &batch::no_progress);
    let compared = sides.compare()?;
    Ok((sides, compared))
}

/// Bench against road, one file each (a log of one stop, or a metrics table), both read and
/// measured with `options`: the difference table, road as the reference, as
/// `brakeval compare BENCH ROAD` prints it (over repeats, of each side's means, when a table
/// gives a condition more than once).
pub fn compare(bench: &Path, road: &Path, options: &Options) -> Result<Vec<Difference>> {
    let files = Files::Pair {
        bench: bench.to_path_buf(),
        road: road.to_path_buf(),
    };
    compare_files(&files, &SideOptions::same(options)).map(|(_, compared)| compared.differences)
}
