//! The library's modules form layers: a module may use only modules of lower
//! layers, so there is no import cycle and no upward import. The test reads
//! every source file of `src/` (test modules left out) and fails on any
//! `crate::` path that reaches sideways or up, and on a top-level module that
//! has no layer yet.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Each top-level module of the library and its layer, lowest first.
const LAYERS: &[(&str, u8)] = &[
    ("seed", 0),
    ("ids", 0),
    ("profile", 0),
    ("nn", 1),
    ("envs", 1),
    ("rl", 2),
    ("eval", 3),
    ("experts", 3),
    ("methods", 4),
    ("spec", 5),
    ("plan", 6),
    ("store", 7),
    ("exec", 8),
    ("report", 8),
    ("slurm", 8),
    ("bench", 9),
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The library's top-level module of `rel` (a path under `src/`); `None`
/// for the binary's own files (`main.rs`, `cli_*.rs`) and `lib.rs`.
fn top_module(rel: &Path) -> Option<String> {
    let first = rel.components().next()?.as_os_str().to_str()?;
    let name = first.trim_end_matches(".rs");
    (name != "main" && name != "lib" && !name.starts_with("cli_")).then(|| name.to_string())
}

/// The text of `src` before its first test module, with comments dropped.
fn code(src: &str) -> String {
    let body = src.split("#[cfg(test)]").next().unwrap_or("");
    body.lines()
        .map(|l| l.split("//").next().unwrap_or(""))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Every `crate::name` that `text` uses.
fn uses(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("crate::") {
        rest = &rest[i + "crate::".len()..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_lowercase() || *c == '_' || c.is_ascii_digit())
            .collect();
        if !name.is_empty() {
            out.push(name);
        }
    }
    out
}

#[test]
fn every_module_uses_only_modules_of_lower_layers() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let layer: BTreeMap<&str, u8> = LAYERS.iter().copied().collect();
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    files.sort();
    let mut wrong = Vec::new();
    for f in &files {
        let rel = f.strip_prefix(&root).unwrap();
        let name = rel.file_name().unwrap().to_str().unwrap();
        if name.contains("tests") {
            continue;
        }
        let Some(module) = top_module(rel) else {
            continue;
        };
        let Some(&mine) = layer.get(module.as_str()) else {
            wrong.push(format!(
                "{}: module `{module}` has no layer in LAYERS",
                rel.display()
            ));
            continue;
        };
        for used in uses(&code(&std::fs::read_to_string(f).unwrap())) {
            if used == module {
                continue;
            }
            match layer.get(used.as_str()) {
                Some(&theirs) if theirs < mine => {}
                Some(&theirs) => wrong.push(format!(
                    "{}: `{module}` (layer {mine}) uses `crate::{used}` (layer {theirs})",
                    rel.display()
                )),
                None => wrong.push(format!("{}: `crate::{used}` has no layer", rel.display())),
            }
        }
    }
    assert!(wrong.is_empty(), "{}", wrong.join("\n"));
}

#[test]
fn the_check_sees_an_upward_import() {
    // The scanner itself: a use of a higher layer is found, a comment is not,
    // and a test module is left out.
    let text =
        "use crate::plan::Plan;\n// crate::store\n#[cfg(test)]\nmod tests { use crate::exec; }";
    assert_eq!(uses(&code(text)), vec!["plan".to_string()]);
}
