-- mmicrl-bench store, version 2: resumable runs.
-- The latest checkpoint of an unfinished run: the state after outer iteration
-- `iteration`, written by the binary whose SHA-256 is `binary`. A run resumes
-- from it only when the same binary runs it again (a run is a pure function
-- of its config, its seed and the code); it is deleted when the run finishes.
CREATE TABLE checkpoints (
    run_id      TEXT PRIMARY KEY REFERENCES runs(run_id) ON DELETE CASCADE,
    iteration   INTEGER NOT NULL,
    binary      TEXT NOT NULL,
    state       BLOB NOT NULL,
    written_at  TEXT NOT NULL
);
