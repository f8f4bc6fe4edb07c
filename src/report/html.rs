//! A report as one self-contained HTML page: the style sheet inline, every plot as inline SVG,
//! no script, nothing fetched from anywhere — it opens the same from a disk, a CI artefact or an
//! e-mail attachment.

use std::collections::BTreeMap;

use super::{Block, Report, Table};
use crate::export::escape_markup as escape;

const STYLE: &str = "\
body { font-family: 'DejaVu Sans', 'Segoe UI', Helvetica, Arial, sans-serif; color: #1d1d1d; margin: 2rem auto; max-width: 1180px; padding: 0 1.2rem; line-height: 1.45; }
h1 { font-size: 1.6rem; border-bottom: 2px solid #1f77b4; padding-bottom: .3rem; }
h2 { font-size: 1.25rem; margin-top: 2.2rem; border-bottom: 1px solid #ddd; padding-bottom: .2rem; }
h3 { font-size: 1.05rem; margin-top: 1.6rem; }
table { border-collapse: collapse; margin: .6rem 0 1rem; font-size: .9rem; }
th, td { border: 1px solid #d4d4d4; padding: .25rem .6rem; }
th { background: #f2f5f8; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
table.meta th { background: none; border: none; padding-left: 0; color: #555; }
table.meta td { border: none; }
code { background: #f3f3f3; padding: 0 .25rem; border-radius: 3px; font-size: .9em; }
figure { margin: 1rem 0 2rem; }
figure svg { max-width: 100%; height: auto; border: 1px solid #e4e4e4; }
figcaption { color: #444; font-size: .9rem; margin-top: .3rem; }
footer { margin-top: 3rem; color: #777; font-size: .8rem; }
nav ol { margin: 1rem 0; padding-left: 1.4rem; columns: 2; font-size: .92rem; }
nav a { color: #1f5f99; text-decoration: none; }
";

/// Escaped text with its back-tick spans as `<code>`.
fn inline(text: &str) -> String {
    escape(text)
        .split('`')
        .enumerate()
        .map(|(i, part)| {
            if i % 2 == 1 {
                format!("<code>{part}</code>")
            } else {
                part.to_string()
            }
        })
        .collect()
}

fn table(out: &mut String, t: &Table) {
    out.push_str("<table>\n<tr>");
    for h in &t.header {
        out.push_str(&format!("<th>{}</th>", inline(h)));
    }
    out.push_str("</tr>\n");
    for row in &t.rows {
        out.push_str("<tr>");
        for (i, c) in row.iter().enumerate() {
            let class = if t.numeric.get(i).copied().unwrap_or(false) {
                " class=\"num\""
            } else {
                ""
            };
            out.push_str(&format!("<td{class}>{}</td>", inline(c)));
        }
        out.push_str("</tr>\n");
    }
    out.push_str("</table>\n");
}

/// The id of the `k`-th section heading (figure ids are their plot names, which never start
/// with `section-`).
fn section_id(k: usize) -> String {
    format!("section-{}", k + 1)
}

/// The page. `svgs` holds each figure's SVG by name; a figure without one is named as missing.
/// A list of the sections, linked within the page, comes first when there are more than two.
pub fn render(report: &Report, svgs: &BTreeMap<String, String>) -> String {
    let mut out = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>{}</title>\n<style>\n{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        escape(&report.title),
        inline(&report.title)
    );
    if !report.metadata.is_empty() {
        out.push_str("<table class=\"meta\">\n");
        for (k, v) in &report.metadata {
            out.push_str(&format!(
                "<tr><th>{}</th><td>{}</td></tr>\n",
                inline(k),
                inline(v)
            ));
        }
        out.push_str("</table>\n");
    }
    let headings: Vec<&String> = report
        .blocks
        .iter()
        .filter_map(|b| {
            if let Block::Heading(h) = b {
                Some(h)
            } else {
                None
            }
        })
        .collect();
    if headings.len() > 2 {
        out.push_str("<nav>\n<ol>\n");
        for (k, h) in headings.iter().enumerate() {
            out.push_str(&format!(
                "<li><a href=\"#{}\">{}</a></li>\n",
                section_id(k),
                inline(h)
            ));
        }
        out.push_str("</ol>\n</nav>\n");
    }
    let mut section = 0;
    for block in &report.blocks {
        match block {
            Block::Heading(h) => {
                out.push_str(&format!(
                    "<h2 id=\"{}\">{}</h2>\n",
                    section_id(section),
                    inline(h)
                ));
                section += 1;
            }
            Block::Subheading(h) => out.push_str(&format!("<h3>{}</h3>\n", inline(h))),
            Block::Text(p) => out.push_str(&format!("<p>{}</p>\n", inline(p))),
            Block::List(items) => {
                out.push_str("<ul>\n");
                for i in items {
                    out.push_str(&format!("<li>{}</li>\n", inline(i)));
                }
                out.push_str("</ul>\n");
            }
            Block::Table(t) => table(&mut out, t),
            Block::Figure { name, caption, .. } | Block::KeptFigure { name, caption } => {
                let body = svgs
                    .get(name)
                    .cloned()
                    .unwrap_or_else(|| format!("<p>(plot {} missing)</p>", escape(name)));
                out.push_str(&format!(
                    "<figure id=\"{}\">\n{body}\n<figcaption>{}</figcaption>\n</figure>\n",
                    escape(name),
                    inline(caption)
                ));
            }
        }
    }
    out.push_str(&format!(
        "<footer>brakeval {}</footer>\n</body>\n</html>\n",
        env!("CARGO_PKG_VERSION")
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_escaped_and_code_spans_kept() {
        assert_eq!(
            inline("a < b & `c>d`"),
            "a &lt; b &amp; <code>c&gt;d</code>"
        );
    }

    #[test]
    fn figures_are_inlined() {
        let report = Report {
            title: "R".into(),
            metadata: vec![("bench".into(), "b.mcap".into())],
            blocks: vec![Block::figure(
                "f",
                "cap",
                crate::plot::Figure {
                    title: "t".into(),
                    columns: 1,
                    panel_size: (10, 10),
                    panels: vec![],
                },
            )],
        };
        let svgs = BTreeMap::from([("f".to_string(), "<svg></svg>".to_string())]);
        let html = render(&report, &svgs);
        assert!(
            html.contains("<figure id=\"f\">\n<svg></svg>\n<figcaption>cap</figcaption>"),
            "{html}"
        );
        assert!(html.contains("<th>bench</th><td>b.mcap</td>"));
    }
}
