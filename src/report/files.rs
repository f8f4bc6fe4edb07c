//! A report directory: `report.md`, a self-contained `index.html`, each plot as
//! `plots/NAME.svg` and `plots/NAME.png`, and the report's tables as CSV — every file written
//! atomically.

use std::collections::BTreeMap;
use std::path::Path;

use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::plot::{self, Figure};
use crate::report::{self as md, html, Report};
use crate::write::{atomic_write, atomic_write_text};

/// Remove the plot files in `plots` that are not in `current`.
fn remove_stale(plots: &Path, current: &BTreeMap<String, String>) -> Result<()> {
    let entries = std::fs::read_dir(plots).map_err(|e| {
        Error::output(plots.display().to_string(), format!("cannot list: {e}")).caused_by(e)
    })?;
    let stale: Vec<std::path::PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let is_plot = matches!(p.extension().and_then(|e| e.to_str()), Some("svg" | "png"));
            let stem = p.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
            is_plot && !current.contains_key(stem)
        })
        .collect();
    for path in stale {
        std::fs::remove_file(&path).map_err(|e| {
            Error::output(
                path.display().to_string(),
                format!("cannot remove the stale file: {e}"),
            )
            .caused_by(e)
        })?;
    }
    Ok(())
}

fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| {
        Error::output(
            dir.display().to_string(),
            format!("cannot create the directory: {e}"),
        )
        .caused_by(e)
    })
}

/// Write `report` into `dir`, its plots drawn into `plots/`, with `tables` (file name, CSV text).
/// `plots/` is the report's own: plot files of an earlier report that this one neither draws nor
/// keeps are removed, so the directory never shows plots its report does not.
pub fn write_report_dir(dir: &Path, report: &Report, tables: &[(String, String)]) -> Result<()> {
    let figures: Vec<(&str, &Figure)> = report.figures();
    if let Some(name) = figures
        .iter()
        .enumerate()
        .find_map(|(i, (n, _))| figures[..i].iter().any(|(m, _)| m == n).then_some(n))
    {
        return Err(Error::output(
            dir.display().to_string(),
            format!("two plots are named `{name}`"),
        ));
    }
    let plots = dir.join("plots");
    create_dir(&plots)?;
    // Everything is drawn before anything is written: a plot that fails leaves the old report whole.
    let rendered: Vec<(String, plot::Rendered)> = figures
        .par_iter()
        .map(|(name, figure)| {
            let file = plots.join(format!("{name}.svg"));
            plot::render(figure)
                .map(|r| (name.to_string(), r))
                .map_err(|e| Error::output(file.display().to_string(), e.message))
        })
        .collect::<Result<_>>()?;
    let mut svgs = BTreeMap::new();
    for name in report.kept_figures() {
        let file = plots.join(format!("{name}.svg"));
        let svg = std::fs::read_to_string(&file).map_err(|e| {
            Error::output(
                file.display().to_string(),
                format!("cannot read the plot the report keeps: {e}"),
            )
            .caused_by(e)
        })?;
        svgs.insert(name.to_string(), svg);
    }
    for (name, r) in rendered {
        atomic_write_text(&plots.join(format!("{name}.svg")), &r.svg)?;
        atomic_write(&plots.join(format!("{name}.png")), |w| w.write_all(&r.png))?;
        svgs.insert(name, r.svg);
    }
    for (name, text) in tables {
        atomic_write_text(&dir.join(name), text)?;
    }
    remove_stale(&plots, &svgs)?;
    atomic_write_text(&dir.join("report.md"), &md::markdown(report))?;
    atomic_write_text(&dir.join("index.html"), &html::render(report, &svgs))?;
    Ok(())
}
