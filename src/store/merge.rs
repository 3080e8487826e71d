//! Merging another store's finished runs into this one (`mmicrl-bench
//! merge`), so that a sweep split over machines or runs (`run
//! --partition`, `--only`) ends in one store that `report` reads.
//!
//! A run's id is the hash of its resolved config, so the same id in two
//! stores is the same run; a run done in both is compared, not copied. A
//! source's run of an older config schema comes in under its current id. Only
//! results travel: the run rows, metrics, evaluations, the run's artifacts,
//! and the experts' quality rows (a few hundred bytes each, which the
//! report's experts table reads). Checkpoints stay behind (they resume only
//! under the binary that wrote them) and so do the expert datasets
//! themselves (`experts --from` copies those).

use super::{Store, StoreError};
use crate::plan::rekey;
use sqlx::{Connection as _, Row as _};

/// A run as the source store holds it, for the caller's selection.
#[derive(Debug, Clone, PartialEq)]
pub struct SourceRun {
    /// Content hash of the run's resolved config.
    pub run_id: String,
    /// The environment's label.
    pub env: String,
    /// The method's name.
    pub method: String,
    /// The run's seed.
    pub seed: u64,
    /// `queued`, `running`, `done`, `failed` or `interrupted`.
    pub status: String,
    /// The run's config as the source stores it.
    pub config_json: String,
}

/// What a merge did, run by run.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MergeSummary {
    /// Selected runs of the source.
    pub selected: usize,
    /// Done runs copied in (new here, or here but not done).
    pub copied: usize,
    /// Done in both stores with the same metrics and evaluations.
    pub identical: usize,
    /// Done in both stores with different numbers: this store's are kept.
    pub differing: Vec<String>,
    /// Selected runs not done in the source (only their plan entry is copied).
    pub not_done: usize,
    /// Expert quality rows copied (those of every dataset the source made).
    pub expert_quality: usize,
}

const RUN_COLUMNS: &str = "config_json, env, method, seed, status, error, git_commit, git_dirty, crate_version, host, started_at, finished_at, wall_seconds, attempts";

impl Store {
    /// Every run of the store, for choosing what to merge.
    pub fn source_runs(&self) -> Result<Vec<SourceRun>, StoreError> {
        self.rt
            .block_on(
                sqlx::query(
                    "SELECT run_id, env, method, seed, status, config_json FROM runs ORDER BY run_id",
                )
                    .fetch_all(&self.pool),
            )
            .map(|rows| {
                rows.into_iter()
                    .map(|r| SourceRun {
                        run_id: r.get(0),
                        env: r.get(1),
                        method: r.get(2),
                        seed: r.get::<i64, _>(3) as u64,
                        status: r.get(4),
                        config_json: r.get(5),
                    })
                    .collect()
            })
            .map_err(|e| self.sql(e))
    }

    /// Merges the runs of `source` that `select` picks into this store, in
    /// one transaction: all of them or, on an error, none. `source` must be a
    /// store at the current schema (open it with [`Store::open`] first).
    pub fn merge_from(
        &self,
        source: &Store,
        select: &dyn Fn(&SourceRun) -> bool,
    ) -> Result<MergeSummary, StoreError> {
        let same = match (self.path.canonicalize(), source.path.canonicalize()) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        };
        if same {
            return Err(StoreError::Corrupt {
                path: self.path.clone(),
                message: "cannot merge a store into itself".into(),
            });
        }
        let runs: Vec<SourceRun> = source
            .source_runs()?
            .into_iter()
            .filter(|r| select(r))
            .collect();
        // The source is attached read-only: SQLite reads its write-ahead log
        // (so nothing need be checkpointed first) and never writes to it.
        let src_path = source.attach_uri();
        self.rt
            .block_on(async {
                let mut conn = self.pool.acquire().await?;
                sqlx::query("ATTACH DATABASE ? AS src")
                    .bind(&src_path)
                    .execute(&mut *conn)
                    .await?;
                let result = async {
                    let mut tx = conn.begin().await?;
                    let summary = merge_in(&mut tx, &runs).await?;
                    tx.commit().await?;
                    Ok::<_, sqlx::Error>(summary)
                }
                .await;
                // The transaction is over either way (committed, or rolled back on drop).
                let detach = sqlx::query("DETACH DATABASE src").execute(&mut *conn).await;
                let summary = result?;
                detach?;
                Ok(summary)
            })
            .map_err(|e| self.sql(e))
    }

    /// The source's `file:` URI for `ATTACH`, read-only (and immutable when
    /// the store was opened so).
    fn attach_uri(&self) -> String {
        let abs = std::path::absolute(&self.path).unwrap_or_else(|_| self.path.clone());
        let mut uri = String::from("file:");
        for c in abs.display().to_string().chars() {
            match c {
                '%' | '?' | '#' => uri.push_str(&format!("%{:02X}", c as u32)),
                c => uri.push(c),
            }
        }
        uri.push_str("?mode=ro");
        if self.read_only == super::ReadOnly::Immutable {
            uri.push_str("&immutable=1");
        }
        uri
    }

    /// Closes the store, its write-ahead log folded into the main file, so
    /// that the file alone holds everything (to copy it, or to commit it).
    /// A store opened read-only is closed as it is.
    pub fn close(self) -> Result<(), StoreError> {
        let Store {
            rt,
            pool,
            path,
            read_only,
        } = self;
        rt.block_on(async {
            if read_only == super::ReadOnly::No {
                sqlx::query("PRAGMA wal_checkpoint(TRUNCATE)")
                    .execute(&pool)
                    .await?;
            }
            pool.close().await;
            Ok::<_, sqlx::Error>(())
        })
        .map_err(|e| super::classify(&path, e))
    }
}

async fn merge_in(
    tx: &mut sqlx::SqliteConnection,
    runs: &[SourceRun],
) -> Result<MergeSummary, sqlx::Error> {
    let mut s = MergeSummary {
        selected: runs.len(),
        ..Default::default()
    };
    sqlx::query(
        "INSERT OR IGNORE INTO experiments (name, spec_path, spec_text, spec_hash, created_at, updated_at) \
         SELECT name, spec_path, spec_text, spec_hash, created_at, updated_at FROM src.experiments",
    )
    .execute(&mut *tx)
    .await?;
    // Quality rows are keyed by their dataset's config, so a row this store
    // lacks cannot contradict one it has.
    sqlx::query(
        "INSERT OR IGNORE INTO artifacts (hash, kind, format, size, data, created_at) \
         SELECT a.hash, a.kind, a.format, a.size, a.data, a.created_at FROM src.artifacts a \
         JOIN src.artifact_keys k ON k.hash = a.hash WHERE k.key LIKE 'experts/%/quality'",
    )
    .execute(&mut *tx)
    .await?;
    s.expert_quality = sqlx::query(
        "INSERT OR IGNORE INTO artifact_keys (key, hash, config_json, created_at) \
         SELECT key, hash, config_json, created_at FROM src.artifact_keys WHERE key LIKE 'experts/%/quality'",
    )
    .execute(&mut *tx)
    .await?
    .rows_affected() as usize;
    for r in runs {
        let (dst, json) = match rekey(&r.run_id, &r.config_json) {
            Ok(Some(k)) => {
                super::rekey::copy_expert_keys(tx, &k).await?;
                (k.id, k.config_json)
            }
            Ok(None) => (r.run_id.clone(), r.config_json.clone()),
            Err(e) => {
                tracing::warn!("run {} keeps its id: {e}", r.run_id);
                (r.run_id.clone(), r.config_json.clone())
            }
        };
        let ids = Ids {
            src: &r.run_id,
            dst: &dst,
            json: &json,
        };
        let here: Option<String> = sqlx::query("SELECT status FROM runs WHERE run_id = ?")
            .bind(&dst)
            .fetch_optional(&mut *tx)
            .await?
            .map(|row| row.get(0));
        if r.status != "done" {
            s.not_done += 1;
            if here.is_none() {
                sqlx::query(
                    "INSERT INTO runs (run_id, config_json, env, method, seed, status) \
                     SELECT ?2, ?3, env, method, seed, 'queued' FROM src.runs WHERE run_id = ?1",
                )
                .bind(ids.src)
                .bind(ids.dst)
                .bind(ids.json)
                .execute(&mut *tx)
                .await?;
            }
        } else if here.as_deref() == Some("done") {
            if same_numbers(tx, &ids).await? {
                s.identical += 1;
            } else {
                s.differing.push(dst.clone());
            }
        } else {
            copy_run(tx, &ids, here.is_some()).await?;
            s.copied += 1;
        }
        sqlx::query(
            "INSERT OR IGNORE INTO experiment_runs (experiment, run_id, position) \
             SELECT experiment, ?2, position FROM src.experiment_runs WHERE run_id = ?1",
        )
        .bind(ids.src)
        .bind(ids.dst)
        .execute(&mut *tx)
        .await?;
    }
    Ok(s)
}

/// A run's id in the source, its id here, and its config here.
struct Ids<'a> {
    src: &'a str,
    dst: &'a str,
    json: &'a str,
}

/// Whether this store's and the source's metrics and evaluations of a run
/// are the same rows (values compared exactly).
async fn same_numbers(tx: &mut sqlx::SqliteConnection, ids: &Ids<'_>) -> Result<bool, sqlx::Error> {
    for (table, cols) in [
        ("metrics", "iteration, name, value"),
        (
            "evaluations",
            "iteration, agent_type, episode, agent, reward, feasible_reward, violated, reached, length",
        ),
    ] {
        let q = format!(
            "SELECT (SELECT COUNT(*) FROM (SELECT {cols} FROM main.{table} WHERE run_id = ?2 EXCEPT SELECT {cols} FROM src.{table} WHERE run_id = ?1)) \
                  + (SELECT COUNT(*) FROM (SELECT {cols} FROM src.{table} WHERE run_id = ?1 EXCEPT SELECT {cols} FROM main.{table} WHERE run_id = ?2))"
        );
        let n: i64 = sqlx::query(&q)
            .bind(ids.src)
            .bind(ids.dst)
            .fetch_one(&mut *tx)
            .await?
            .get(0);
        if n != 0 {
            return Ok(false);
        }
    }
    Ok(true)
}

async fn copy_run(
    tx: &mut sqlx::SqliteConnection,
    ids: &Ids<'_>,
    exists: bool,
) -> Result<(), sqlx::Error> {
    if exists {
        // This store's partial state of the run (a failure, a checkpoint) gives way to the finished run.
        for t in ["metrics", "evaluations", "run_artifacts", "checkpoints"] {
            sqlx::query(&format!("DELETE FROM main.{t} WHERE run_id = ?"))
                .bind(ids.dst)
                .execute(&mut *tx)
                .await?;
        }
        sqlx::query(&format!(
            "UPDATE main.runs SET ({RUN_COLUMNS}) = (SELECT {RUN_COLUMNS} FROM src.runs WHERE run_id = ?1) WHERE run_id = ?2"
        ))
        .bind(ids.src)
        .bind(ids.dst)
        .execute(&mut *tx)
        .await?;
    } else {
        sqlx::query(&format!(
            "INSERT INTO main.runs (run_id, {RUN_COLUMNS}) SELECT ?2, {RUN_COLUMNS} FROM src.runs WHERE run_id = ?1"
        ))
        .bind(ids.src)
        .bind(ids.dst)
        .execute(&mut *tx)
        .await?;
    }
    sqlx::query("UPDATE main.runs SET config_json = ?2 WHERE run_id = ?1")
        .bind(ids.dst)
        .bind(ids.json)
        .execute(&mut *tx)
        .await?;
    for q in [
        "INSERT INTO main.metrics (run_id, iteration, name, value) SELECT ?2, iteration, name, value FROM src.metrics WHERE run_id = ?1",
        "INSERT INTO main.evaluations (run_id, iteration, agent_type, episode, agent, reward, feasible_reward, violated, reached, length) \
         SELECT ?2, iteration, agent_type, episode, agent, reward, feasible_reward, violated, reached, length FROM src.evaluations WHERE run_id = ?1",
        "INSERT OR IGNORE INTO main.artifacts (hash, kind, format, size, data, created_at) \
         SELECT a.hash, a.kind, a.format, a.size, a.data, a.created_at FROM src.artifacts a JOIN src.run_artifacts ra ON ra.hash = a.hash WHERE ra.run_id = ?1",
        "INSERT INTO main.run_artifacts (run_id, name, hash) SELECT ?2, name, hash FROM src.run_artifacts WHERE run_id = ?1",
    ] {
        sqlx::query(q).bind(ids.src).bind(ids.dst).execute(&mut *tx).await?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn exec(s: &Store, sql: &str) {
        s.rt.block_on(sqlx::raw_sql(sql).execute(&s.pool)).unwrap();
    }

    fn scalar(s: &Store, sql: &str) -> i64 {
        s.rt.block_on(sqlx::query(sql).fetch_one(&s.pool))
            .unwrap()
            .get(0)
    }

    /// A store with experiment `x` and runs `a` (done, one metric, one
    /// episode, one artifact), `b` (done) and `c` (queued).
    fn store_with_runs(path: &Path, metric_a: f64) -> Store {
        let s = Store::open(path).unwrap();
        exec(
            &s,
            &format!(
                "INSERT INTO experiments VALUES ('x', 'x.yaml', 'text', 'h', 't', 't');
                 INSERT INTO runs (run_id, config_json, env, method, seed, status, git_commit) VALUES
                   ('a', '{{}}', 'e1', 'm1', 1, 'done', 'c1'), ('b', '{{}}', 'e2', 'm1', 1, 'done', 'c1'), ('c', '{{}}', 'e1', 'm2', 2, 'queued', NULL);
                 INSERT INTO experiment_runs VALUES ('x', 'a', 0), ('x', 'b', 1), ('x', 'c', 2);
                 INSERT INTO metrics VALUES ('a', 0, 'eval/r', {metric_a}), ('b', 0, 'eval/r', 2.0);
                 INSERT INTO evaluations VALUES ('a', 0, 0, 0, 0, 1.0, 1.0, 0, 0, 10), ('b', 0, 0, 0, 0, 2.0, 2.0, 1, 0, 10);
                 INSERT INTO artifacts VALUES ('ha', 'positions', 'json', 3, x'010203', 't'), ('hx', 'demo_set_npz', 'npz', 1, x'00', 't'), ('hq', 'expert_quality', 'json', 2, x'5b5d', 't');
                 INSERT INTO artifact_keys VALUES ('experts/k1', 'hx', '{{}}', 't'), ('experts/k1/quality', 'hq', '{{}}', 't');
                 INSERT INTO run_artifacts VALUES ('a', 'positions', 'ha');"
            ),
        );
        s
    }

    use std::path::Path;

    #[test]
    fn runs_travel_with_their_numbers_and_artifacts_and_nothing_else() {
        let d = tempfile::tempdir().unwrap();
        let src = store_with_runs(&d.path().join("src.db"), 1.0);
        let dst = Store::open(&d.path().join("dst.db")).unwrap();
        let sum = dst.merge_from(&src, &|r| r.run_id != "b").unwrap();
        assert_eq!(
            sum,
            MergeSummary {
                selected: 2,
                copied: 1,
                identical: 0,
                differing: vec![],
                not_done: 1,
                expert_quality: 1,
            }
        );
        assert_eq!(scalar(&dst, "SELECT COUNT(*) FROM runs WHERE run_id = 'a' AND status = 'done' AND git_commit = 'c1'"), 1);
        assert_eq!(
            scalar(
                &dst,
                "SELECT COUNT(*) FROM runs WHERE run_id = 'c' AND status = 'queued'"
            ),
            1
        );
        assert_eq!(
            scalar(&dst, "SELECT COUNT(*) FROM runs WHERE run_id = 'b'"),
            0
        );
        assert_eq!(scalar(&dst, "SELECT COUNT(*) FROM experiment_runs"), 2);
        assert_eq!(scalar(&dst, "SELECT COUNT(*) FROM metrics"), 1);
        assert_eq!(scalar(&dst, "SELECT COUNT(*) FROM evaluations"), 1);
        // The run's artifact and the experts' quality rows come along; the dataset does not.
        assert_eq!(scalar(&dst, "SELECT COUNT(*) FROM artifacts"), 2);
        assert_eq!(
            dst.keyed_artifact("experts/k1/quality").unwrap().as_deref(),
            Some(&b"[]"[..])
        );
        assert_eq!(dst.keyed_artifact("experts/k1").unwrap(), None);
        // A second merge finds the quality rows there.
        assert_eq!(dst.merge_from(&src, &|_| false).unwrap().expert_quality, 0);
        assert_eq!(
            dst.run_artifact("a", "positions").unwrap().as_deref(),
            Some(&[1u8, 2, 3][..])
        );
    }

    #[test]
    fn a_run_done_in_both_is_compared_and_a_run_not_done_here_is_replaced() {
        let d = tempfile::tempdir().unwrap();
        let src = store_with_runs(&d.path().join("src.db"), 1.0);
        let dst = store_with_runs(&d.path().join("dst.db"), 1.5);
        // Here, b failed after a checkpoint.
        exec(
            &dst,
            "UPDATE runs SET status = 'failed', error = 'boom' WHERE run_id = 'b';
             DELETE FROM metrics WHERE run_id = 'b';
             INSERT INTO checkpoints (run_id, iteration, binary, state, written_at) VALUES ('b', 3, 'bin', x'00', 't');",
        );
        let sum = dst.merge_from(&src, &|_| true).unwrap();
        assert_eq!(sum.copied, 1, "{sum:?}");
        assert_eq!(sum.differing, vec!["a".to_string()]);
        assert_eq!(sum.identical, 0);
        assert_eq!(sum.not_done, 1);
        // a keeps this store's numbers; b is the source's finished run, its checkpoint gone.
        assert_eq!(
            scalar(
                &dst,
                "SELECT CAST(value * 10 AS INTEGER) FROM metrics WHERE run_id = 'a'"
            ),
            15
        );
        assert_eq!(scalar(&dst, "SELECT COUNT(*) FROM runs WHERE run_id = 'b' AND status = 'done' AND error IS NULL"), 1);
        assert_eq!(
            scalar(&dst, "SELECT COUNT(*) FROM metrics WHERE run_id = 'b'"),
            1
        );
        assert_eq!(
            scalar(&dst, "SELECT COUNT(*) FROM evaluations WHERE run_id = 'b'"),
            1
        );
        assert_eq!(scalar(&dst, "SELECT COUNT(*) FROM checkpoints"), 0);
        // The same numbers compare equal, evaluations included.
        let same = store_with_runs(&d.path().join("same.db"), 1.5);
        let sum = dst.merge_from(&same, &|r| r.run_id == "a").unwrap();
        assert_eq!((sum.identical, sum.differing.len()), (1, 0));
        exec(
            &same,
            "UPDATE evaluations SET violated = 1 WHERE run_id = 'a'",
        );
        let sum = dst.merge_from(&same, &|r| r.run_id == "a").unwrap();
        assert_eq!(sum.differing, vec!["a".to_string()]);
    }

    #[test]
    fn a_merge_that_fails_leaves_the_store_as_it_was_and_usable() {
        let d = tempfile::tempdir().unwrap();
        let src = store_with_runs(&d.path().join("src.db"), 1.0);
        // An artifact row missing from the source makes the copy of b fail
        // on the foreign key after a has been copied.
        exec(
            &src,
            "PRAGMA foreign_keys = OFF; INSERT INTO run_artifacts VALUES ('b', 'positions', 'gone'); PRAGMA foreign_keys = ON;",
        );
        let dst = Store::open(&d.path().join("dst.db")).unwrap();
        assert!(dst.merge_from(&src, &|_| true).is_err());
        assert_eq!(scalar(&dst, "SELECT COUNT(*) FROM runs"), 0);
        assert_eq!(scalar(&dst, "SELECT COUNT(*) FROM metrics"), 0);
        // The source is detached again: a second merge of the good runs works.
        let sum = dst.merge_from(&src, &|r| r.run_id == "a").unwrap();
        assert_eq!(sum.copied, 1);
        assert!(dst
            .merge_from(&dst_path_store(&d.path().join("dst.db")), &|_| true)
            .is_err());
    }

    fn dst_path_store(p: &Path) -> Store {
        Store::open(p).unwrap()
    }
}
