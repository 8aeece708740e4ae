-- 004_run_agents.sql: SQLite's 007_run_agents.sql (the agents a run ran on, as the client named
-- them: a JSON array of {"name", "folder", "absolute"}; '[]' for earlier runs).
ALTER TABLE runs ADD COLUMN agents TEXT NOT NULL DEFAULT '[]';
