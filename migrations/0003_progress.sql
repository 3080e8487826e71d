-- mmicrl-bench store, version 3: the progress of unfinished runs.
-- A checkpoint also carries the metrics of its iteration (JSON, an array of
-- [name, value] pairs), so `status` shows how a running run is doing before
-- it ends and its metrics reach the `metrics` table.
ALTER TABLE checkpoints ADD COLUMN metrics TEXT;
-- Checkpoints written for this run, summed over every attempt. A run that
-- was stopped and resumed without losing or redoing an iteration ends with
-- it equal to its outer iterations minus one (the last one writes none).
ALTER TABLE runs ADD COLUMN checkpoints_written INTEGER NOT NULL DEFAULT 0;
