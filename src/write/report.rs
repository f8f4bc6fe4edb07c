//! A report directory: `report.md`, a self-contained `index.html`, each plot as
//! `plots/NAME.svg` and `plots/NAME.png`, and the report's tables as CSV — every file written
//! atomically.

use std::collections::BTreeMap;
use std::path::Path;

use rayon::prelude::*;

use super::{atomic_write, atomic_write_text};
use crate::error::{Error, Result};
use crate::export::{html, report as md, report::Report};
use crate::plot::{self, Figure};

fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::output(dir.display().to_string(), format!("cannot create the directory: {e}")))
}

/// Write `report` into `dir`, its plots drawn into `plots/`, with `tables` (file name, CSV text).
pub fn write_report_dir(dir: &Path, report: &Report, tables: &[(String, String)]) -> Result<()> {
    let figures: Vec<(&str, &Figure)> = report.figures();
    if let Some(name) = figures.iter().enumerate().find_map(|(i, (n, _))| figures[..i].iter().any(|(m, _)| m == n).then_some(n)) {
        return Err(Error::output(dir.display().to_string(), format!("two plots are named `{name}`")));
    }
    let plots = dir.join("plots");
    create_dir(&plots)?;
    let rendered: Vec<(String, plot::Rendered)> =
        figures.par_iter().map(|(name, figure)| plot::render(figure).map(|r| (name.to_string(), r))).collect::<Result<_>>()?;
    let mut svgs = BTreeMap::new();
    for (name, r) in rendered {
        atomic_write_text(&plots.join(format!("{name}.svg")), &r.svg)?;
        atomic_write(&plots.join(format!("{name}.png")), |w| w.write_all(&r.png))?;
        svgs.insert(name, r.svg);
    }
    for (name, text) in tables {
        atomic_write_text(&dir.join(name), text)?;
    }
    atomic_write_text(&dir.join("report.md"), &md::markdown(report))?;
    atomic_write_text(&dir.join("index.html"), &html::render(report, &svgs))?;
    Ok(())
}
