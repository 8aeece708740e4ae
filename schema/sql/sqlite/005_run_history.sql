-- 005_run_history.sql: what a lab searches its history by (cdkf show, cdkf tag, cdkf runs --tag).
-- A run records where it came from: the version of the client that submitted it and the git
-- commit of the client's working directory ('' for runs stored before this version, or when the
-- client was not in a git checkout). Its metadata can change after it ended: a free-text note,
-- and tags KEY=VALUE in their own table (one value per key and run), deleted with the run.
-- A track's `ordinal` is its position in its frame's output (the tracker's order, which
-- `cdkf track` writes and `cdkf export` reproduces); NULL for tracks stored before this version,
-- which then come by track id. A track's `type` is its object class (AB3DMOT's ids: 1
-- pedestrian, 2 car, 3 cyclist; each class is tracked apart); NULL, read as car, for tracks
-- stored before this version, which were all tracked as one class.
ALTER TABLE runs ADD COLUMN client_version TEXT NOT NULL DEFAULT '';
ALTER TABLE runs ADD COLUMN source_commit TEXT NOT NULL DEFAULT '';
ALTER TABLE runs ADD COLUMN note TEXT NOT NULL DEFAULT '';

CREATE TABLE run_tags (
  run_id INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,  -- the run tagged
  key    TEXT NOT NULL,           -- [A-Za-z0-9_.-]{1,64}, starting with a letter or digit
  value  TEXT NOT NULL,           -- at most 256 bytes; may be ''
  PRIMARY KEY (run_id, key)
) WITHOUT ROWID;
CREATE INDEX run_tags_by_key ON run_tags (key, value);

ALTER TABLE tracks ADD COLUMN ordinal INTEGER;  -- position in its frame's output, from 0
ALTER TABLE tracks ADD COLUMN type INTEGER;     -- object class: 1 pedestrian, 2 car, 3 cyclist

PRAGMA user_version = 5;
