-- mmicrl-bench store, version 5: expert training in progress. Per expert
-- dataset (its key) and agent type, the training state after its latest
-- selection round, written by `binary` (the SHA-256 of the executable: a
-- state continues only under the binary that wrote it). A stopped `experts`
-- or `run` continues the training from here; the rows go when the dataset
-- is stored.
CREATE TABLE expert_checkpoints (
    key        TEXT NOT NULL,
    agent_type INTEGER NOT NULL,
    round      INTEGER NOT NULL,
    binary     TEXT NOT NULL,
    state      BLOB NOT NULL,
    written_at TEXT NOT NULL,
    PRIMARY KEY (key, agent_type)
);
