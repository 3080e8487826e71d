-- mmicrl-bench store, version 1. Documented in README.md ("The store").

-- One row per experiment name; the latest spec text that used it.
CREATE TABLE experiments (
    name        TEXT PRIMARY KEY,
    spec_path   TEXT NOT NULL,
    spec_text   TEXT NOT NULL,
    spec_hash   TEXT NOT NULL,
    created_at  TEXT NOT NULL,
    updated_at  TEXT NOT NULL
);

-- One row per resolved run config (run_id = hash of config_json). Runs are
-- shared between experiments whose specs resolve to the same config.
CREATE TABLE runs (
    run_id         TEXT PRIMARY KEY,
    config_json    TEXT NOT NULL,
    env            TEXT NOT NULL,
    method         TEXT NOT NULL,
    seed           INTEGER NOT NULL,
    status         TEXT NOT NULL CHECK (status IN ('queued', 'running', 'done', 'failed', 'interrupted')),
    error          TEXT,
    git_commit     TEXT,
    git_dirty      INTEGER,
    crate_version  TEXT,
    host           TEXT,
    started_at     TEXT,
    finished_at    TEXT,
    wall_seconds   REAL,
    attempts       INTEGER NOT NULL DEFAULT 0
);

CREATE TABLE experiment_runs (
    experiment  TEXT NOT NULL REFERENCES experiments(name) ON DELETE CASCADE,
    run_id      TEXT NOT NULL REFERENCES runs(run_id),
    position    INTEGER NOT NULL,
    PRIMARY KEY (experiment, run_id)
);

-- Per-iteration scalars, e.g. eval/violation_rate/type0, train/loss, solver/nu.
CREATE TABLE metrics (
    run_id     TEXT NOT NULL REFERENCES runs(run_id) ON DELETE CASCADE,
    iteration  INTEGER NOT NULL,
    name       TEXT NOT NULL,
    value      REAL,
    PRIMARY KEY (run_id, iteration, name)
);

-- Per-episode evaluation results of the final policy, per true agent type.
CREATE TABLE evaluations (
    run_id           TEXT NOT NULL REFERENCES runs(run_id) ON DELETE CASCADE,
    iteration        INTEGER NOT NULL,
    agent_type       INTEGER NOT NULL,
    episode          INTEGER NOT NULL,
    agent            INTEGER NOT NULL,
    reward           REAL NOT NULL,
    feasible_reward  REAL NOT NULL,
    violated         INTEGER NOT NULL,
    reached          INTEGER NOT NULL,
    length           INTEGER NOT NULL,
    PRIMARY KEY (run_id, iteration, agent_type, episode)
);

-- Content-addressed blobs (hash = SHA-256 of data, hex).
CREATE TABLE artifacts (
    hash        TEXT PRIMARY KEY,
    kind        TEXT NOT NULL,
    format      TEXT NOT NULL,
    size        INTEGER NOT NULL,
    data        BLOB NOT NULL,
    created_at  TEXT NOT NULL
);

-- Named keys onto artifacts, e.g. an expert dataset keyed by its config's hash.
CREATE TABLE artifact_keys (
    key          TEXT PRIMARY KEY,
    hash         TEXT NOT NULL REFERENCES artifacts(hash),
    config_json  TEXT NOT NULL,
    created_at   TEXT NOT NULL
);

-- A run's outputs: learned constraint maps, trajectories, model weights.
CREATE TABLE run_artifacts (
    run_id  TEXT NOT NULL REFERENCES runs(run_id) ON DELETE CASCADE,
    name    TEXT NOT NULL,
    hash    TEXT NOT NULL REFERENCES artifacts(hash),
    PRIMARY KEY (run_id, name)
);

CREATE INDEX metrics_by_name ON metrics(name);

-- Per run and agent type, the final evaluation's means.
CREATE VIEW run_eval AS
SELECT e.run_id, r.env, r.method, r.seed, e.iteration, e.agent_type,
       COUNT(*)                 AS episodes,
       AVG(e.feasible_reward)   AS feasible_reward,
       AVG(e.violated)          AS violation_rate,
       AVG(e.reached)           AS reach_rate,
       AVG(e.reward)            AS reward
FROM evaluations e JOIN runs r USING (run_id)
WHERE r.status = 'done'
GROUP BY e.run_id, e.iteration, e.agent_type;

-- The Gridworld table: per experiment, env, method and agent type, over seeds.
-- (Standard deviations are computed in Rust: SQLite has no STDEV.)
CREATE VIEW experiment_eval AS
SELECT x.experiment, v.env, v.method, v.agent_type,
       COUNT(*)                AS seeds,
       AVG(v.feasible_reward)  AS feasible_reward,
       AVG(v.violation_rate)   AS violation_rate,
       AVG(v.reach_rate)       AS reach_rate
FROM run_eval v JOIN experiment_runs x USING (run_id)
GROUP BY x.experiment, v.env, v.method, v.agent_type;
