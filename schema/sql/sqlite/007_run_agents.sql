-- 007_run_agents.sql: which agents a run ran on, as the client named them: a JSON array of
-- {"name": ..., "folder": the detection folder as given, "absolute": the folder the client
-- resolved it to} ('[]' for runs stored before this version, or submitted in process). What the
-- agents sent is fingerprinted in the run's evaluation ("input"); this says where it came from.
ALTER TABLE runs ADD COLUMN agents TEXT NOT NULL DEFAULT '[]';

PRAGMA user_version = 7;
