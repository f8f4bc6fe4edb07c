//! The library's modules are layered as the data flows (README, "Layout"): a module may use the
//! modules of its own layer and of the layers below it, never one above. This test reads the
//! library's source and fails on an upward `crate::` path, naming the file and line.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Lowest first. A log is read (`ingest`), cut into stops and measured (`stops`, `metrics`),
/// written back or simulated (`write`, `sim`), analysed over many stops (`analysis`), drawn
/// (`plot`), tabled (`export`) and put into documents (`report`); `output` is the terminal's.
const LAYERS: &[&[&str]] = &[
    &[
        "error", "units", "signal", "sensor", "names", "run", "config",
    ],
    &["ingest", "inspect"],
    &["stops", "metrics"],
    &["evaluate"],
    &["write", "tables"],
    &["sim"],
    &["analysis"],
    &["plot"],
    &["export"],
    &["report"],
    &["output"],
];

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|layer| layer.contains(&module))
}

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level module a library file belongs to; `None` for the binary's files.
fn owner(file: &Path) -> Option<String> {
    let relative = file.strip_prefix(src()).unwrap();
    let first = relative
        .components()
        .next()?
        .as_os_str()
        .to_string_lossy()
        .into_owned();
    let module = first.strip_suffix(".rs").unwrap_or(&first).to_string();
    (!matches!(module.as_str(), "main" | "cli" | "cmd" | "lib")).then_some(module)
}

/// The top-level modules named by `crate::` paths in `code`, `use crate::{a, b::c}` (on one line
/// or several) included, each with the byte offset of its path.
fn named_modules(code: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (i, _) in code.match_indices("crate::") {
        let after = &code[i + "crate::".len()..];
        let Some(group) = after.strip_prefix('{') else {
            out.push((i, leading_name(after)));
            continue;
        };
        // The group's items, split at its top-level commas; each begins with a module's name.
        let mut depth = 0;
        let mut item_start = 0;
        for (j, c) in group.char_indices() {
            match c {
                '{' => depth += 1,
                '}' if depth > 0 => depth -= 1,
                ',' | '}' if depth == 0 => {
                    out.push((i, leading_name(&group[item_start..j])));
                    item_start = j + 1;
                    if c == '}' {
                        break;
                    }
                }
                _ => {}
            }
        }
    }
    out.retain(|(_, m)| !m.is_empty());
    out
}

fn leading_name(text: &str) -> String {
    text.trim_start()
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect()
}

/// The part of a file compiled into the library, line for line: comments blanked, the test
/// module (from `#[cfg(test)]` on) left out.
fn library_code(text: &str) -> String {
    let mut code = String::new();
    for line in text
        .lines()
        .take_while(|line| line.trim() != "#[cfg(test)]")
    {
        if !line.trim_start().starts_with("//") {
            code.push_str(line);
        }
        code.push('\n');
    }
    code
}

#[test]
fn every_library_module_has_a_layer() {
    let lib = std::fs::read_to_string(src().join("lib.rs")).unwrap();
    let modules: BTreeSet<&str> = lib
        .lines()
        .filter_map(|l| l.strip_prefix("pub mod ").and_then(|m| m.strip_suffix(';')))
        .collect();
    assert!(
        modules.len() > 10,
        "lib.rs declares its modules as `pub mod name;`"
    );
    let missing: Vec<&&str> = modules.iter().filter(|m| layer_of(m).is_none()).collect();
    assert!(
        missing.is_empty(),
        "modules without a layer in tests/layers.rs: {missing:?}"
    );
}

#[test]
fn imports_point_down_the_layers() {
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    files.sort();
    let mut upward = Vec::new();
    let mut seen = 0;
    for file in &files {
        let Some(module) = owner(file) else { continue };
        // A module's tests in a file of their own are not the library.
        if file.file_name().is_some_and(|n| n == "tests.rs") {
            continue;
        }
        let own = layer_of(&module).unwrap_or_else(|| panic!("{} is in no layer", file.display()));
        let code = library_code(&std::fs::read_to_string(file).unwrap());
        for (offset, used) in named_modules(&code) {
            seen += 1;
            let Some(theirs) = layer_of(&used) else {
                continue;
            };
            if theirs > own {
                let number = code[..offset].matches('\n').count() + 1;
                let line = code.lines().nth(number - 1).unwrap_or_default().trim();
                upward.push(format!(
                    "{}:{number}: {module} uses {used}: {line}",
                    file.display()
                ));
            }
        }
    }
    assert!(
        seen > 150,
        "the scan found only {seen} crate paths: is it reading the source?"
    );
    assert!(
        upward.is_empty(),
        "imports that point up the layers:\n{}",
        upward.join("\n")
    );
}

#[test]
fn the_scanner_reads_grouped_imports() {
    let names = |code: &str| {
        named_modules(code)
            .into_iter()
            .map(|(_, m)| m)
            .collect::<Vec<_>>()
    };
    assert_eq!(names("use crate::run::{Run, Signal};"), ["run"]);
    assert_eq!(
        names("use crate::{error::Result, report::{self, Table}, plot};"),
        ["error", "report", "plot"]
    );
    assert_eq!(
        names("use crate::{\n    error::Result,\n    sim::{self, Rig},\n};"),
        ["error", "sim"]
    );
    assert_eq!(
        names("    let x = crate::export::fmt(crate::units::mps_to_kmh(v));"),
        ["export", "units"]
    );
    let code = library_code("use crate::run::Run;\n// crate::report in a comment\nfn f() {}\n#[cfg(test)]\nuse crate::report;\n");
    assert_eq!(
        named_modules(&code)
            .into_iter()
            .map(|(_, m)| m)
            .collect::<Vec<_>>(),
        ["run"]
    );
}
