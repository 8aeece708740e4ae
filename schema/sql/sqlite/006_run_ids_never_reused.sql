-- 006_run_ids_never_reused.sql: a run id is never given again. `runs.id` was an INTEGER PRIMARY
-- KEY without AUTOINCREMENT, so SQLite gave the next run max(id) + 1: after the newest run was
-- deleted, its id went to the next run, and a note, a CI log or a paper that cited it pointed at
-- another run. With AUTOINCREMENT SQLite keeps the largest id ever given in sqlite_sequence.
--
-- SQLite cannot add AUTOINCREMENT to a table, so `runs` is rebuilt by the 12-step procedure of
-- https://www.sqlite.org/lang_altertable.html#otheralter: ApplyMigrations runs every migration
-- with PRAGMA foreign_keys off (a pragma that cannot change inside the transaction), so dropping
-- the old table deletes nothing from the tables that refer to it (batches, run_tags and, through
-- them, frames, tracks and batch_inputs), and checks PRAGMA foreign_key_check before it commits.
-- Every row keeps its id and its columns; the index is made again. The column order and the
-- constraints are those of schema 5.
--
-- sqlite_sequence starts at the largest id the file holds: an id deleted before this migration
-- from the top of the table cannot be known any more and may be given once again.

CREATE TABLE runs_autoincrement (
  id                INTEGER PRIMARY KEY AUTOINCREMENT,  -- run id (1, 2, ...), never reused
  name              TEXT NOT NULL,        -- human-chosen run name
  preset            TEXT NOT NULL,        -- tracker preset the config started from ("cdkf", ...), "" if none
  config_json       TEXT NOT NULL,        -- the complete tracker configuration as JSON
  dataset           TEXT NOT NULL,        -- data set / split the run reads (free text, e.g. "v2v4real/test")
  protocol          TEXT NOT NULL,        -- evaluation protocol ("ab3dmot" or "3d", as cdkf eval --protocol)
  iou               REAL NOT NULL,        -- [1] IoU threshold of the evaluation, in (0, 1]
  software_version  TEXT NOT NULL,        -- the server's build: "VERSION (COMMIT)" since 006, VERSION before
  status            TEXT NOT NULL         -- running | complete | failed | interrupted
                    CHECK (status IN ('running', 'complete', 'failed', 'interrupted')),
  created           TEXT NOT NULL,        -- [UTC ISO-8601] when BeginRun stored the run
  finished          TEXT,                 -- [UTC ISO-8601] when FinishRun ended it; NULL until then
  frames            INTEGER NOT NULL DEFAULT 0 CHECK (frames >= 0),
                                          -- [count] frames committed so far (sum over batches)
  evaluation_json   TEXT,                 -- evaluation result as JSON, set by FinishRun; NULL until then
  owner             TEXT NOT NULL DEFAULT '',  -- the client that began the run (004)
  credential_sha256 TEXT NOT NULL DEFAULT '',  -- SHA-256 (hex) of the run's credential (004)
  client_version    TEXT NOT NULL DEFAULT '',  -- the client's build (005)
  source_commit     TEXT NOT NULL DEFAULT '',  -- the source under test: git commit of the
                                               -- client's working directory (005)
  note              TEXT NOT NULL DEFAULT ''   -- free-text note (005)
);

INSERT INTO runs_autoincrement (id, name, preset, config_json, dataset, protocol, iou,
                                software_version, status, created, finished, frames,
                                evaluation_json, owner, credential_sha256, client_version,
                                source_commit, note)
  SELECT id, name, preset, config_json, dataset, protocol, iou, software_version, status,
         created, finished, frames, evaluation_json, owner, credential_sha256, client_version,
         source_commit, note
    FROM runs;

DROP TABLE runs;
ALTER TABLE runs_autoincrement RENAME TO runs;
CREATE INDEX runs_by_status ON runs (status);

DELETE FROM sqlite_sequence WHERE name = 'runs';
INSERT INTO sqlite_sequence (name, seq) SELECT 'runs', coalesce(max(id), 0) FROM runs;

PRAGMA user_version = 6;
