//! The library's modules are layered as the data flows (`src/lib.rs`, whose documentation lists
//! the layers; docs/layout.md): a module may use the modules of its own layer and of the layers
//! below it, never one above. This test reads the library's source and fails, naming the file
//! and line, on
//! - a module that lib.rs declares and its layer list leaves out (or names twice);
//! - a path (`crate::`, `super::`) that points up the layers;
//! - a `super::` path that leaves its top-level module for another layer (write `crate::`);
//! - a circle: top-level modules of one layer that use each other, or files of one module that
//!   do (a module using its own submodules is structure, not a circle).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// The layers, lowest first, as lib.rs's documentation lists them: lines `//! N. [`a`], [`b`] — …`.
fn layers() -> Vec<Vec<String>> {
    let lib = std::fs::read_to_string(src().join("lib.rs")).unwrap();
    layers_of(&lib)
}

fn layers_of(lib: &str) -> Vec<Vec<String>> {
    // Each numbered item with its continuation lines (indented), as one text.
    let mut items: Vec<String> = Vec::new();
    let mut open = false;
    for line in lib.lines() {
        let Some(doc) = line.strip_prefix("//! ") else {
            open = false;
            continue;
        };
        match doc.split_once(". ") {
            Some((number, rest)) if number.parse::<usize>() == Ok(items.len() + 1) => {
                items.push(rest.to_string());
                open = true;
            }
            _ if open && doc.starts_with("   ") => {
                let last = items.last_mut().expect("an item is open");
                last.push(' ');
                last.push_str(doc.trim());
            }
            _ => open = false,
        }
    }
    items
        .iter()
        .map(|item| {
            let names_part = item
                .split_once(" — ")
                .map_or(item.as_str(), |(names, _)| names);
            names_part
                .split("[`")
                .skip(1)
                .filter_map(|piece| piece.split_once('`').map(|(name, _)| name.to_string()))
                .collect()
        })
        .collect()
}

/// The modules lib.rs declares (`mod name;`, whatever its visibility or `cfg`).
fn declared_modules() -> BTreeSet<String> {
    let lib = std::fs::read_to_string(src().join("lib.rs")).unwrap();
    lib.lines()
        .filter_map(|l| {
            let l = l.trim();
            let l = l
                .strip_prefix("pub(crate) ")
                .or_else(|| l.strip_prefix("pub "))
                .unwrap_or(l);
            l.strip_prefix("mod ")?
                .strip_suffix(';')
                .map(str::to_string)
        })
        .collect()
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

/// The module a library file is: `src/a.rs` and `src/a/mod.rs` are `["a"]`, `src/a/b.rs` is
/// `["a", "b"]`; `None` for the binary's files and the crate root.
fn module_path(file: &Path) -> Option<Vec<String>> {
    let relative = file.strip_prefix(src()).unwrap();
    let mut parts: Vec<String> = relative
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    let last = parts.pop()?;
    let stem = last.strip_suffix(".rs")?.to_string();
    if stem != "mod" {
        parts.push(stem);
    }
    let top = parts.first()?;
    (!matches!(top.as_str(), "main" | "cli" | "cmd" | "lib")).then_some(parts)
}

/// Where a path starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Base {
    /// `crate::`
    Crate,
    /// `super::`, this many times.
    Super(usize),
}

/// The module paths in `code` that start at `crate::` or `super::`, each with the byte offset
/// where it starts: `use crate::{a, b::{c, d}}` on one line or several gives `a`, `b::c`, `b::d`.
fn paths(code: &str) -> Vec<(usize, Base, Vec<String>)> {
    let mut out = Vec::new();
    let bytes = code.as_bytes();
    let mut i = 0;
    while i < code.len() {
        let rest = &code[i..];
        let boundary = i == 0
            || !matches!(bytes[i - 1], b'a'..=b'z' | b'A'..=b'Z' | b'0'..=b'9' | b'_' | b':');
        let base = if !boundary {
            None
        } else if rest.starts_with("crate::") {
            Some((Base::Crate, "crate::".len()))
        } else if rest.starts_with("super::") {
            let mut n = 0;
            let mut at = 0;
            while rest[at..].starts_with("super::") {
                n += 1;
                at += "super::".len();
            }
            Some((Base::Super(n), at))
        } else {
            None
        };
        let Some((base, skip)) = base else {
            i += rest.chars().next().map_or(1, char::len_utf8);
            continue;
        };
        for chain in chains(&rest[skip..]) {
            out.push((i, base, chain));
        }
        i += skip;
    }
    out
}

/// The segment chains of a path's tail: `a::b::C` → [[a, b, C]]; `{a, b::{self, c}}` →
/// [[a], [b], [b, c]].
fn chains(text: &str) -> Vec<Vec<String>> {
    let mut prefix = Vec::new();
    let mut rest = text;
    loop {
        rest = rest.trim_start();
        if let Some(group) = rest.strip_prefix('{') {
            let mut out = Vec::new();
            let mut depth = 0;
            let mut start = 0;
            for (j, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' if depth > 0 => depth -= 1,
                    ',' | '}' if depth == 0 => {
                        for tail in chains(&group[start..j]) {
                            let mut chain = prefix.clone();
                            if tail.first().map(String::as_str) != Some("self") {
                                chain.extend(tail);
                            }
                            out.push(chain);
                        }
                        start = j + 1;
                        if c == '}' {
                            break;
                        }
                    }
                    _ => {}
                }
            }
            return out;
        }
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            return if prefix.is_empty() {
                Vec::new()
            } else {
                vec![prefix]
            };
        }
        rest = &rest[name.len()..];
        prefix.push(name);
        match rest.strip_prefix("::") {
            Some(after) => rest = after,
            None => return vec![prefix],
        }
    }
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

/// One use of a module by another: where, and the line.
#[derive(Debug, Clone)]
struct Use {
    from: Vec<String>,
    to: Vec<String>,
    relative: bool,
    at: String,
}

/// Every library file's module and its uses of other modules (resolved to the deepest module
/// a path names).
fn uses() -> (BTreeSet<Vec<String>>, Vec<Use>) {
    let mut files = Vec::new();
    rust_files(&src(), &mut files);
    files.sort();
    let modules: BTreeSet<Vec<String>> = files.iter().filter_map(|f| module_path(f)).collect();
    let mut out = Vec::new();
    for file in &files {
        let Some(module) = module_path(file) else {
            continue;
        };
        // A module's tests in a file of their own are not the library.
        if file.file_name().is_some_and(|n| n == "tests.rs") {
            continue;
        }
        let code = library_code(&std::fs::read_to_string(file).unwrap());
        for (offset, base, chain) in paths(&code) {
            let start: Vec<String> = match base {
                Base::Crate => Vec::new(),
                Base::Super(n) => {
                    assert!(
                        n <= module.len(),
                        "{}: `super::` {n} times leaves the crate",
                        file.display()
                    );
                    module[..module.len() - n].to_vec()
                }
            };
            let mut full = start.clone();
            full.extend(chain);
            let deepest = (1..=full.len())
                .rev()
                .map(|n| full[..n].to_vec())
                .find(|m| modules.contains(m));
            let Some(to) = deepest else { continue };
            let number = code[..offset].matches('\n').count() + 1;
            let line = code.lines().nth(number - 1).unwrap_or_default().trim();
            out.push(Use {
                from: module.clone(),
                to,
                relative: base != Base::Crate,
                at: format!(
                    "{}:{number}: {line}",
                    file.strip_prefix(src().parent().unwrap())
                        .unwrap()
                        .display()
                ),
            });
        }
    }
    (modules, out)
}

fn layer_of(layers: &[Vec<String>], module: &str) -> Option<usize> {
    layers
        .iter()
        .position(|layer| layer.iter().any(|m| m == module))
}

#[test]
fn every_library_module_has_one_layer() {
    let layers = layers();
    assert!(
        layers.len() >= 8,
        "lib.rs lists its layers as `//! N. [`module`], … — what they do`: found {layers:?}"
    );
    let declared = declared_modules();
    assert!(
        declared.len() > 10,
        "lib.rs declares its modules as `mod name;`"
    );
    let listed: Vec<&String> = layers.iter().flatten().collect();
    let missing: Vec<&String> = declared.iter().filter(|m| !listed.contains(m)).collect();
    assert!(
        missing.is_empty(),
        "modules lib.rs declares but its layer list leaves out: {missing:?}"
    );
    let unknown: Vec<&&String> = listed.iter().filter(|m| !declared.contains(**m)).collect();
    assert!(
        unknown.is_empty(),
        "names in lib.rs's layer list that it does not declare as modules: {unknown:?}"
    );
    let once: BTreeSet<&String> = listed.iter().copied().collect();
    assert_eq!(
        once.len(),
        listed.len(),
        "a module is in two layers: {listed:?}"
    );
}

#[test]
fn paths_point_down_the_layers() {
    let layers = layers();
    let (_, uses) = uses();
    assert!(
        uses.len() > 300,
        "the scan found only {} module paths: is it reading the source?",
        uses.len()
    );
    let mut wrong = Vec::new();
    for u in &uses {
        let (own, theirs) = (&u.from[0], &u.to[0]);
        let own_layer = layer_of(&layers, own).unwrap_or_else(|| panic!("{own} is in no layer"));
        let Some(their_layer) = layer_of(&layers, theirs) else {
            continue;
        };
        if their_layer > own_layer {
            wrong.push(format!("{}: {own} uses {theirs}, a layer above", u.at));
        } else if u.relative && own != theirs {
            wrong.push(format!(
                "{}: `super::` leaves {own} for {theirs}: write `crate::{theirs}`",
                u.at
            ));
        }
    }
    assert!(
        wrong.is_empty(),
        "paths that point up the layers or cross them relatively:\n{}",
        wrong.join("\n")
    );
}

/// Circles in a graph: each strongly connected component of more than one node, with one use
/// per edge inside it.
fn circles(edges: &BTreeMap<(String, String), String>) -> Vec<String> {
    let nodes: BTreeSet<&String> = edges.keys().flat_map(|(a, b)| [a, b]).collect();
    let reach = |from: &String| {
        let mut seen = BTreeSet::new();
        let mut stack = vec![from.clone()];
        while let Some(n) = stack.pop() {
            for ((a, b), _) in edges.range((n.clone(), String::new())..) {
                if *a != n {
                    break;
                }
                if seen.insert(b.clone()) {
                    stack.push(b.clone());
                }
            }
        }
        seen
    };
    let reached: BTreeMap<&String, BTreeSet<String>> =
        nodes.iter().map(|n| (*n, reach(n))).collect();
    let mut done = BTreeSet::new();
    let mut out = Vec::new();
    for n in &nodes {
        if done.contains(*n) || !reached[n].contains(*n) {
            continue;
        }
        let component: BTreeSet<&String> = nodes
            .iter()
            .copied()
            .filter(|m| reached[n].contains(*m) && reached[m].contains(*n))
            .collect();
        let inside: Vec<String> = edges
            .iter()
            .filter(|((a, b), _)| component.contains(a) && component.contains(b))
            .map(|((a, b), at)| format!("  {a} → {b}: {at}"))
            .collect();
        out.push(format!("{component:?}:\n{}", inside.join("\n")));
        done.extend(component.into_iter().cloned());
    }
    out
}

#[test]
fn no_circles_in_a_layer_or_a_module() {
    let layers = layers();
    let (_, uses) = uses();
    // Top-level modules of one layer.
    let mut top: BTreeMap<(String, String), String> = BTreeMap::new();
    // Files of one top-level module; a module's use of its own submodules (declaring them,
    // re-exporting them, calling them) is left out: a child using its parent is no circle.
    let mut within: BTreeMap<(String, String), String> = BTreeMap::new();
    for u in &uses {
        let (own, theirs) = (&u.from[0], &u.to[0]);
        if own != theirs {
            if layer_of(&layers, own) == layer_of(&layers, theirs) {
                top.entry((own.clone(), theirs.clone()))
                    .or_insert_with(|| u.at.clone());
            }
        } else if u.from != u.to && !u.to.starts_with(&u.from) {
            within
                .entry((u.from.join("::"), u.to.join("::")))
                .or_insert_with(|| u.at.clone());
        }
    }
    let mut found = circles(&top);
    found.extend(circles(&within));
    assert!(
        found.is_empty(),
        "modules that use each other in a circle:\n{}",
        found.join("\n")
    );
}

#[test]
fn the_scanner_reads_paths_and_layers() {
    let chains_of = |code: &str| {
        paths(code)
            .into_iter()
            .map(|(_, base, chain)| (base, chain.join("::")))
            .collect::<Vec<_>>()
    };
    let c = |s: &str| (Base::Crate, s.to_string());
    assert_eq!(
        chains_of("use crate::run::{Run, Signal};"),
        [c("run::Run"), c("run::Signal")]
    );
    assert_eq!(
        chains_of("use crate::{error::Result, report::{self, Table}, plot};"),
        [
            c("error::Result"),
            c("report"),
            c("report::Table"),
            c("plot")
        ]
    );
    assert_eq!(
        chains_of("use crate::{\n    error::Result,\n    sim::{self, Rig},\n};"),
        [c("error::Result"), c("sim"), c("sim::Rig")]
    );
    assert_eq!(
        chains_of("    let x = crate::export::fmt(crate::units::mps_to_kmh(v));"),
        [c("export::fmt"), c("units::mps_to_kmh")]
    );
    assert_eq!(
        chains_of("use super::super::brake::{self, BrakeParams}; use super::scenario::Scenario;"),
        [
            (Base::Super(2), "brake".to_string()),
            (Base::Super(2), "brake::BrakeParams".to_string()),
            (Base::Super(1), "scenario::Scenario".to_string())
        ]
    );
    // Not a path of this crate: `my_crate::x`, `a::super::b` cannot start one.
    assert!(chains_of("use my_crate::x; let y = not_super::z;").is_empty());
    let code = library_code(
        "use crate::run::Run;\n// crate::report in a comment\nfn f() {}\n#[cfg(test)]\nuse crate::report;\n",
    );
    assert_eq!(chains_of(&code), [c("run::Run")]);

    let lib = "//! 1. [`error`], [`units`],\n//!    [`run`] — errors, [`units::KMH_PER_MPS`]\n//! 2. [`ingest`](mod@ingest) — logs\n//! 4. [`x`] — out of order, not a layer\n";
    assert_eq!(
        layers_of(lib),
        [vec!["error", "units", "run"], vec!["ingest"]]
    );

    let mut edges = BTreeMap::new();
    edges.insert(("a".to_string(), "b".to_string()), "a.rs:1".to_string());
    edges.insert(("b".to_string(), "c".to_string()), "b.rs:1".to_string());
    assert!(circles(&edges).is_empty());
    edges.insert(("c".to_string(), "a".to_string()), "c.rs:1".to_string());
    let found = circles(&edges);
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(found[0].contains("c → a: c.rs:1"), "{found:?}");
}
