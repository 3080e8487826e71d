-- mmicrl-bench store, version 4: run ids across run-config schema versions.
-- A run stored under an older config schema is given the id of its config at
-- the current schema when the store is opened for writing; this table keeps
-- the id it had (a report, a script or a paper that cites the old id finds
-- the run through it).
CREATE TABLE run_rekeys (
    old_id     TEXT PRIMARY KEY,
    run_id     TEXT NOT NULL,
    schema     INTEGER NOT NULL,
    rekeyed_at TEXT NOT NULL
);
