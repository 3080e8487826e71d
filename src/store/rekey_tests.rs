//! Tests of giving schema-1 runs their current ids: in place, on a collision, and through `merge`.

use super::*;
use crate::plan::{expand, Plan, CONFIG_SCHEMA};
use crate::spec::Spec;
use sqlx::Row as _;

/// Two Gridworld runs of a tiny spec.
fn plan() -> Plan {
    let text =
        "name: x\nseeds: [1, 2]\nenvironments:\n  - gridworld: {setting: 1}\nmethods: [b2cl]\n";
    let spec = Spec::parse(Path::new("x.yaml"), text.into()).unwrap();
    expand(&spec).unwrap()
}

fn exec(s: &Store, sql: &str) {
    s.rt.block_on(sqlx::raw_sql(sql).execute(&s.pool)).unwrap();
}

fn strings(s: &Store, sql: &str) -> Vec<String> {
    s.rt.block_on(sqlx::query(sql).fetch_all(&s.pool))
        .unwrap()
        .iter()
        .map(|r| r.get(0))
        .collect()
}

/// The plan's runs as a schema-1 binary stored them (ids and JSON by schema
/// 1's rules), each with one metric, in experiment `x`, the first one done;
/// its experts' dataset under the schema-1 key.
fn schema1_store(path: &Path, plan: &Plan) -> Store {
    let s = Store::open(path).unwrap();
    exec(
        &s,
        "INSERT INTO experiments VALUES ('x', 'x.yaml', 'text', 'h', 't', 't')",
    );
    for (i, r) in plan.runs.iter().enumerate() {
        let json = crate::ids::schema1::serialising(|| r.config.canonical_json());
        assert!(!json.contains("schema"), "{json}");
        let id = r.config.schema1_id();
        let status = if i == 0 { "done" } else { "queued" };
        exec(&s, &format!(
            "INSERT INTO runs (run_id, config_json, env, method, seed, status) VALUES ('{id}', '{json}', 'g', 'b2cl', {i}, '{status}');
             INSERT INTO experiment_runs VALUES ('x', '{id}', {i});
             INSERT INTO metrics VALUES ('{id}', 1, 'eval/r', {i}.5);"
        ));
    }
    let old_key = format!(
        "experts/{}",
        crate::ids::hash_json_schema1(&plan.runs[0].config.experts)
    );
    exec(
        &s,
        &format!(
            "INSERT INTO artifacts VALUES ('hx', 'demo_set', 'json', 1, x'00', 't');
         INSERT INTO artifact_keys VALUES ('{old_key}', 'hx', '{{}}', 't');"
        ),
    );
    s
}

#[test]
fn schema_one_runs_get_their_current_ids_with_everything_they_hold() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("s.db");
    let plan = plan();
    drop(schema1_store(&p, &plan));
    let s = Store::open(&p).unwrap();
    let ids: Vec<String> = plan.runs.iter().map(|r| r.id.clone()).collect();
    let mut stored = strings(&s, "SELECT run_id FROM runs ORDER BY run_id");
    stored.sort();
    let mut want = ids.clone();
    want.sort();
    assert_eq!(stored, want, "every run under its planned id");
    for r in &plan.runs {
        let json = strings(
            &s,
            &format!("SELECT config_json FROM runs WHERE run_id = '{}'", r.id),
        );
        assert_eq!(json, vec![r.config.canonical_json()]);
        assert!(json[0].starts_with(&format!("{{\"schema\":{CONFIG_SCHEMA},")));
        let old = strings(
            &s,
            &format!("SELECT old_id FROM run_rekeys WHERE run_id = '{}'", r.id),
        );
        assert_eq!(old, vec![r.config.schema1_id()], "the mapping is kept");
    }
    // The metrics and the experiment's membership moved with the runs.
    let m = strings(&s, "SELECT run_id FROM metrics WHERE value = 0.5");
    assert_eq!(m, vec![ids[0].clone()]);
    assert_eq!(
        strings(&s, "SELECT run_id FROM experiment_runs WHERE position = 1"),
        vec![ids[1].clone()]
    );
    assert_eq!(s.run_states().unwrap()[&ids[0]].status, "done");
    // The experts' dataset is found under its current key too.
    let key = plan.runs[0].config.experts.key();
    assert_eq!(
        strings(
            &s,
            &format!("SELECT hash FROM artifact_keys WHERE key = '{key}'")
        ),
        vec!["hx".to_string()]
    );
    drop(s);
    // Opening again changes nothing.
    let s = Store::open(&p).unwrap();
    assert_eq!(
        strings(&s, "SELECT COUNT(*) || '' FROM run_rekeys"),
        vec!["2".to_string()]
    );
    assert_eq!(
        strings(&s, "SELECT COUNT(*) || '' FROM runs"),
        vec!["2".to_string()]
    );
}

#[test]
fn a_schema_one_run_beside_its_current_self_gives_way_unless_only_it_is_done() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("s.db");
    let plan = plan();
    let s = schema1_store(&p, &plan);
    // The current ids are registered too, both queued: run 0 is done only
    // under its old id, run 1 under neither.
    s.register(&plan, Path::new("x.yaml"), "text").unwrap();
    drop(s);
    let s = Store::open(&p).unwrap();
    assert_eq!(
        strings(&s, "SELECT COUNT(*) || '' FROM runs"),
        vec!["2".to_string()]
    );
    let st = s.run_states().unwrap();
    assert_eq!(
        st[&plan.runs[0].id].status, "done",
        "the done schema-1 run wins"
    );
    assert_eq!(
        strings(
            &s,
            &format!(
                "SELECT value || '' FROM metrics WHERE run_id = '{}'",
                plan.runs[0].id
            )
        ),
        vec!["0.5".to_string()]
    );
    assert_eq!(st[&plan.runs[1].id].status, "queued");
    let members = strings(&s, "SELECT run_id FROM experiment_runs ORDER BY position");
    assert_eq!(
        members,
        vec![plan.runs[0].id.clone(), plan.runs[1].id.clone()]
    );
}

#[test]
fn merge_brings_a_schema_one_source_in_under_current_ids_and_compares_it_the_second_time() {
    let d = tempfile::tempdir().unwrap();
    let plan = plan();
    let src = d.path().join("src.db");
    // Written as a schema-1 binary left it, then closed; read only as a source.
    let s = schema1_store(&src, &plan);
    exec(&s, "DELETE FROM run_rekeys");
    s.close().unwrap();
    let dst = Store::open(&d.path().join("dst.db")).unwrap();
    let source = Store::open_source(&src).unwrap();
    let m = dst.merge_from(&source, &|_| true).unwrap();
    assert_eq!((m.copied, m.not_done), (1, 1), "{m:?}");
    let st = dst.run_states().unwrap();
    assert_eq!(st[&plan.runs[0].id].status, "done");
    assert!(st.contains_key(&plan.runs[1].id));
    assert_eq!(
        strings(
            &dst,
            &format!(
                "SELECT config_json FROM runs WHERE run_id = '{}'",
                plan.runs[0].id
            )
        ),
        vec![plan.runs[0].config.canonical_json()]
    );
    let again = dst.merge_from(&source, &|_| true).unwrap();
    assert_eq!((again.copied, again.identical), (0, 1), "{again:?}");
    // The source was only read: its runs keep their schema-1 ids.
    let old = strings(&source, "SELECT run_id FROM runs ORDER BY run_id");
    assert!(old.contains(&plan.runs[0].config.schema1_id()));
}
