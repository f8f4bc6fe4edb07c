//! The fit report of `brakeval calibrate`: the Markdown file (and `--format md`) and the
//! plain-text summary (`--format table`) of a [`Report`].

use crate::analysis::calibrate::{ParamRow, Report, SearchReport, NOT_REACHED, REPEATS};
use crate::export::markdown::table as markdown_table;

/// A parameter's standard error as the reports write it.
fn standard_error_text(p: &ParamRow) -> String {
    match (p.identified, p.standard_error) {
        (false, _) => "not identified".into(),
        (true, Some(e)) => num(e),
        (true, None) => "not determined".into(),
    }
}

/// A parameter or figure of the fit tables: four decimals, or the exponent form outside
/// [0.01, 10 000).
fn num(v: f64) -> String {
    crate::number::fixed_or_exponent(v, 4, 1e-2..1e4)
}

fn opt(v: Option<f64>, f: impl Fn(f64) -> String) -> String {
    v.map(f)
        .unwrap_or_else(|| crate::number::MISSING.to_string())
}

fn pct(v: f64) -> String {
    format!("{} %", crate::number::signed(Some(v * 100.0), 1))
}

/// One line on the global search.
fn search_text(search: &SearchReport) -> String {
    format!(
        "global search before the local fit: {} candidates in rounds of {} (seed {}), {} rounds improved, weighted SSR {:.6} -> {:.6}",
        search.evaluations,
        search.batch,
        search.seed,
        search.improvements,
        search.weighted_ssr_start,
        search.weighted_ssr
    )
}

/// The fit report as Markdown (the report file, and `--format md`).
pub fn markdown(r: &Report) -> String {
    let mut s = String::new();
    s.push_str("# Calibration fit report\n\n");
    s.push_str(&format!(
        "Fitted to the road figures of {}, from {}; each simulated stop at {} Hz, measured as `brakeval metrics` measures a log.\n\n",
        r.targets.join(", "),
        r.start,
        r.rate_hz
    ));
    s.push_str("## Figures\n\nResidual = (fitted − target)/|target|; the weight multiplies its square in the fitted sum.\n\n");
    let rows: Vec<Vec<String>> = r
        .figures
        .iter()
        .map(|f| {
            let (start, fitted, residual) =
                (opt(f.start, num), opt(f.fitted, num), opt(f.residual, pct));
            vec![
                f.condition.to_string(),
                f.figure.to_string(),
                num(f.target),
                start,
                fitted,
                residual,
                f.weight.to_string(),
            ]
        })
        .collect();
    let header = [
        "condition",
        "figure",
        "target",
        "start",
        "fitted",
        "residual",
        "weight",
    ];
    s.push_str(&markdown_table(
        &header,
        &[false, false, true, true, true, true, true],
        &rows,
    ));
    let missed = r.not_reached();
    s.push_str(&format!(
        "\n### Not reached (|residual| > {:.0} %)\n\n",
        NOT_REACHED * 100.0
    ));
    if missed.is_empty() {
        s.push_str("None: every figure is within 10 % of its target.\n");
    } else {
        for f in missed {
            s.push_str(&format!(
                "- {} {}: target {}, fitted {} ({})\n",
                f.condition,
                f.figure,
                num(f.target),
                opt(f.fitted, num),
                opt(f.residual, pct)
            ));
        }
    }
    s.push_str("\n## Parameters\n\nStandard error from (JᵀJ)⁻¹·s² over the k identified parameters (those some figure moves with), s² = weighted SSR/(m − k), J the finite-difference Jacobian at the fit. A parameter no figure moves with, within the Jacobian's step, is not identified: the targets say nothing about it, and it keeps its start.\n\n");
    let rows: Vec<Vec<String>> = r
        .parameters
        .iter()
        .map(|p| {
            let at_bound = p.at_bound.unwrap_or("no").to_string();
            vec![
                format!("`{}`", p.path),
                num(p.start),
                num(p.fitted),
                standard_error_text(p),
                num(p.min),
                num(p.max),
                at_bound,
            ]
        })
        .collect();
    let header = [
        "parameter",
        "start",
        "fitted",
        "standard error",
        "min",
        "max",
        "at a bound",
    ];
    s.push_str(&markdown_table(
        &header,
        &[false, true, true, true, true, true, false],
        &rows,
    ));
    s.push_str("\n## Fit\n\n");
    s.push_str(&format!(
        "- residuals m = {}, parameters n = {}, identified k = {}\n",
        r.residual_count,
        r.parameter_count,
        r.parameters.iter().filter(|p| p.identified).count()
    ));
    s.push_str(&format!(
        "- weighted SSR: {:.6} at the start, {:.6} fitted\n",
        r.weighted_ssr_start, r.weighted_ssr
    ));
    if let Some(search) = &r.search {
        s.push_str(&format!("- {}\n", search_text(search)));
    }
    s.push_str(&format!(
        "- s² = {}\n",
        r.residual_variance
            .map(|v| format!("{v:.6}"))
            .unwrap_or_else(|| "not determined (m ≤ k)".into())
    ));
    s.push_str(&format!(
        "- condition number of the identified parameters' JᵀJ (scaled to their bound ranges): {}\n",
        r.condition_number
            .map(|c| format!("{c:.3e}"))
            .unwrap_or_else(|| "infinite (JᵀJ singular: standard errors not determined)".into())
    ));
    let mut conditions: Vec<&str> = r.figures.iter().map(|f| f.condition).collect();
    conditions.dedup();
    s.push_str(&format!(
        "- iterations: {}, residual evaluations: {} ({} simulated stops each: {REPEATS} per condition, their pedal apply times spread)\n",
        r.iterations,
        r.evaluations,
        conditions.len() * REPEATS,
    ));
    s.push_str(&format!("- {}\n", r.stop));
    s.push_str(&format!("- wall time: {:.1} s\n", r.wall_time_s));
    s
}

/// The plain-text summary (`--format table`).
pub fn table(r: &Report) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "{:<8} {:<22} {:>10} {:>10} {:>10} {:>9}\n",
        "condition", "figure", "target", "start", "fitted", "residual"
    ));
    for f in &r.figures {
        s.push_str(&format!(
            "{:<8} {:<22} {:>10} {:>10} {:>10} {:>9}\n",
            f.condition,
            f.figure,
            num(f.target),
            opt(f.start, num),
            opt(f.fitted, num),
            opt(f.residual, pct)
        ));
    }
    s.push('\n');
    s.push_str(&format!(
        "{:<30} {:>11} {:>11} {:>15} {:>6}\n",
        "parameter", "start", "fitted", "std error", "bound"
    ));
    for p in &r.parameters {
        s.push_str(&format!(
            "{:<30} {:>11} {:>11} {:>15} {:>6}\n",
            p.path,
            num(p.start),
            num(p.fitted),
            standard_error_text(p),
            p.at_bound.unwrap_or("")
        ));
    }
    let missed = r.not_reached();
    s.push('\n');
    if !missed.is_empty() {
        let names: Vec<String> = missed
            .iter()
            .map(|f| format!("{} {} ({})", f.condition, f.figure, opt(f.residual, pct)))
            .collect();
        s.push_str(&format!(
            "not reached (|residual| > 10 %): {}\n",
            names.join(", ")
        ));
    }
    if let Some(search) = &r.search {
        s.push_str(&format!("{}\n", search_text(search)));
    }
    s.push_str(&format!(
        "weighted SSR {:.6} -> {:.6}; condition number of JᵀJ {}; {} iterations, {} evaluations, {:.1} s; {}\n",
        r.weighted_ssr_start,
        r.weighted_ssr,
        r.condition_number.map(|c| format!("{c:.3e}")).unwrap_or_else(|| "infinite".into()),
        r.iterations,
        r.evaluations,
        r.wall_time_s,
        r.stop
    ));
    s
}
