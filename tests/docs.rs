//! The docs a user reads against the code they describe: the spec format's
//! parameter table (docs/spec.md) against the keys the methods take.

mod common;

use common::repo_file;
use mmicrl_bench::methods::registry;
use std::collections::BTreeSet;

/// The text of docs/spec.md from heading `from` up to the next `## `.
fn section(doc: &str, from: &str) -> String {
    let start = doc
        .find(from)
        .unwrap_or_else(|| panic!("docs/spec.md has no `{from}` section"));
    let rest = &doc[start + from.len()..];
    let end = rest.find("\n## ").unwrap_or(rest.len());
    rest[..end].to_string()
}

/// The `backticked` words of `text` that look like keys (of `key: value`,
/// the key).
fn keys_in(text: &str) -> BTreeSet<String> {
    text.split('`')
        .skip(1)
        .step_by(2)
        .map(|w| w.split(':').next().unwrap_or("").trim())
        .filter(|w| {
            !w.is_empty()
                && w.chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        })
        .map(str::to_string)
        .collect()
}

#[test]
fn every_method_key_is_documented_and_the_parameter_table_names_only_keys_a_method_takes() {
    let doc = std::fs::read_to_string(repo_file("docs/spec.md")).unwrap();
    let table = section(&doc, "## Method parameters");
    let mujoco = section(&doc, "## Method keys on MuJoCo");
    let taken: BTreeSet<String> = registry()
        .iter()
        .flat_map(|m| m.accepts().iter().map(|k| k.to_string()))
        .collect();
    assert!(taken.len() > 30, "{taken:?}");
    let documented: BTreeSet<String> = keys_in(&table).union(&keys_in(&mujoco)).cloned().collect();
    let undocumented: Vec<&String> = taken.difference(&documented).collect();
    assert!(
        undocumented.is_empty(),
        "keys a method takes that docs/spec.md's parameter sections never name: {undocumented:?}"
    );
    // The table's first column names keys; each must be one a method takes.
    let first_column: BTreeSet<String> = table
        .lines()
        .filter(|l| l.starts_with("| `"))
        .flat_map(|l| keys_in(l.split(" | ").next().unwrap_or("")))
        .collect();
    assert!(first_column.len() > 30, "{first_column:?}");
    let stale: Vec<&String> = first_column.difference(&taken).collect();
    assert!(
        stale.is_empty(),
        "docs/spec.md's parameter table names keys no method takes: {stale:?}"
    );
}
