//! The docs a user reads against the code they describe: docs/spec.md's
//! parameter reference is the table the key declarations render.

mod common;

use common::repo_file;
use mmicrl_bench::methods::keys::{markdown, KEYS};
use mmicrl_bench::methods::registry;

/// The marker lines around the generated table in docs/spec.md.
const BEGIN: &str = "<!-- method parameters: begin";
const END: &str = "<!-- method parameters: end -->";

/// The byte range of the generated table: from the line after `BEGIN` to `END`.
fn table_range(doc: &str) -> std::ops::Range<usize> {
    let begin = doc
        .find(BEGIN)
        .expect("docs/spec.md has the method parameters' begin marker");
    let start = begin + doc[begin..].find('\n').expect("a line after the marker") + 1;
    let end = start
        + doc[start..]
            .find(END)
            .expect("docs/spec.md has the method parameters' end marker");
    start..end
}

#[test]
fn the_parameter_reference_is_the_one_the_key_declarations_render() {
    let path = repo_file("docs/spec.md");
    let doc = std::fs::read_to_string(&path).unwrap();
    let range = table_range(&doc);
    let rendered = markdown();
    if std::env::var_os("MMICRL_BENCH_WRITE_DOCS").is_some() {
        let new = format!("{}{rendered}{}", &doc[..range.start], &doc[range.end..]);
        std::fs::write(&path, new).unwrap();
        return;
    }
    assert!(
        doc[range.clone()] == rendered,
        "docs/spec.md's method parameter table differs from the key declarations \
         (src/methods/keys.rs); regenerate it with \
         `MMICRL_BENCH_WRITE_DOCS=1 cargo test --test docs`.\n--- docs/spec.md\n{}\n--- rendered\n{rendered}",
        &doc[range]
    );
}

#[test]
fn the_table_has_a_row_for_every_key_a_method_takes() {
    let table = markdown();
    for m in registry() {
        for k in m.accepts() {
            assert!(table.contains(&format!("| `{k}` |")), "{k}");
        }
    }
    assert_eq!(table.lines().count(), KEYS.len() + 2);
}
