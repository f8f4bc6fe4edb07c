//! The results of `check`: a readable diff of what moved, JSON, and JUnit XML for CI systems.

use super::escape_markup as escape;
use serde::Serialize;

use crate::analysis::check::Verdict;

fn number(v: Option<f64>) -> String {
    v.map(|v| format!("{v}")).unwrap_or_else(|| "null".into())
}

/// Failures first, each with the move and the tolerance; then a count.
pub fn text(verdicts: &[Verdict]) -> String {
    let mut out = String::new();
    for v in verdicts.iter().filter(|v| !v.pass) {
        let delta = match (v.golden, v.actual) {
            (Some(g), Some(a)) => {
                let rel = if g != 0.0 {
                    format!(", {:+.3} %", (a - g) / g.abs() * 100.0)
                } else {
                    String::new()
                };
                format!(" ({:+.6}{rel})", a - g)
            }
            _ => String::new(),
        };
        let why = v
            .note
            .as_ref()
            .map(|n| format!(": {n}"))
            .unwrap_or_default();
        out.push_str(&format!(
            "FAIL {} {}: golden {}, actual {}{delta}; tolerance abs {} rel {}{why}\n",
            v.condition,
            v.figure,
            number(v.golden),
            number(v.actual),
            v.tolerance.abs,
            v.tolerance.rel
        ));
    }
    let failed = verdicts.iter().filter(|v| !v.pass).count();
    out.push_str(&format!(
        "{} passed, {} failed\n",
        verdicts.len() - failed,
        failed
    ));
    out
}

#[derive(Serialize)]
struct Document<'a> {
    brakeval: &'static str,
    passed: usize,
    failed: usize,
    verdicts: &'a [Verdict],
}

/// One JSON document: the brakeval version, how many verdicts passed and failed, then every verdict.
pub fn json(verdicts: &[Verdict]) -> String {
    let failed = verdicts.iter().filter(|v| !v.pass).count();
    let doc = Document {
        brakeval: env!("CARGO_PKG_VERSION"),
        passed: verdicts.len() - failed,
        failed,
        verdicts,
    };
    let mut out = serde_json::to_string_pretty(&doc).expect("verdicts serialise");
    out.push('\n');
    out
}

/// JUnit XML: one test suite per condition, one test case per figure.
pub fn junit(verdicts: &[Verdict], suite: &str) -> String {
    let failed = verdicts.iter().filter(|v| !v.pass).count();
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    out.push_str(&format!(
        "<testsuites name=\"{}\" tests=\"{}\" failures=\"{failed}\">\n",
        escape(suite),
        verdicts.len()
    ));
    let mut conditions: Vec<&str> = Vec::new();
    for v in verdicts {
        if !conditions.contains(&v.condition.as_str()) {
            conditions.push(&v.condition);
        }
    }
    for c in conditions {
        let cases: Vec<&Verdict> = verdicts.iter().filter(|v| v.condition == c).collect();
        let f = cases.iter().filter(|v| !v.pass).count();
        out.push_str(&format!(
            "  <testsuite name=\"{}\" tests=\"{}\" failures=\"{f}\">\n",
            escape(c),
            cases.len()
        ));
        for v in cases {
            out.push_str(&format!(
                "    <testcase classname=\"{}\" name=\"{}\"",
                escape(c),
                escape(&v.figure)
            ));
            if v.pass {
                out.push_str("/>\n");
            } else {
                let message = format!(
                    "golden {}, actual {}, tolerance abs {} rel {}{}",
                    number(v.golden),
                    number(v.actual),
                    v.tolerance.abs,
                    v.tolerance.rel,
                    v.note
                        .as_ref()
                        .map(|n| format!(": {n}"))
                        .unwrap_or_default()
                );
                out.push_str(&format!(
                    ">\n      <failure message=\"{}\"/>\n    </testcase>\n",
                    escape(&message)
                ));
            }
        }
        out.push_str("  </testsuite>\n");
    }
    out.push_str("</testsuites>\n");
    out
}
