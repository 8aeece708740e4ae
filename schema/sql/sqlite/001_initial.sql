-- 001_initial.sql: the first schema of the CDKF-Track run store (storage/, run_store.h).
--
-- Applied by RunStore::Open inside one transaction when PRAGMA user_version < 1. A migration
-- file ends by setting user_version to its own number; Open checks that it did.
-- Timestamps are UTC ISO-8601 text with milliseconds ("2024-05-01T12:34:56.789Z").
-- Frames are identified by (run_id, sequence, frame); tracks hang off their frame.

CREATE TABLE runs (
  id               INTEGER PRIMARY KEY,  -- run id, assigned by SQLite (1, 2, ...)
  name             TEXT NOT NULL,        -- human-chosen run name
  preset           TEXT NOT NULL,        -- tracker preset the config started from ("cdkf", ...), "" if none
  config_json      TEXT NOT NULL,        -- the complete tracker configuration as JSON
  dataset          TEXT NOT NULL,        -- data set / split the run reads (free text, e.g. "v2v4real/test")
  protocol         TEXT NOT NULL,        -- evaluation protocol ("ab3dmot" or "3d", as cdkf eval --protocol)
  iou              REAL NOT NULL,        -- [1] IoU threshold of the evaluation, in (0, 1]
  software_version TEXT NOT NULL,        -- version string of the software that ran it
  status           TEXT NOT NULL         -- running | complete | failed | interrupted
                   CHECK (status IN ('running', 'complete', 'failed', 'interrupted')),
  created          TEXT NOT NULL,        -- [UTC ISO-8601] when BeginRun stored the run
  finished         TEXT,                 -- [UTC ISO-8601] when FinishRun ended it; NULL until then
  frames           INTEGER NOT NULL DEFAULT 0 CHECK (frames >= 0),
                                         -- [count] frames committed so far (sum over batches)
  evaluation_json  TEXT                  -- evaluation result as JSON, set by FinishRun; NULL until then
);
CREATE INDEX runs_by_status ON runs (status);

CREATE TABLE batches (
  run_id    INTEGER NOT NULL REFERENCES runs (id) ON DELETE CASCADE,  -- owning run
  batch     INTEGER NOT NULL,            -- batch number chosen by the writer; unique per run
  frames    INTEGER NOT NULL CHECK (frames >= 0),  -- [count] frames the batch committed
  committed TEXT NOT NULL,               -- [UTC ISO-8601] when the batch was committed
  PRIMARY KEY (run_id, batch)
) WITHOUT ROWID;

CREATE TABLE frames (
  run_id        INTEGER NOT NULL,        -- owning run
  batch         INTEGER NOT NULL,        -- batch that committed this frame
  sequence      TEXT NOT NULL,           -- sequence name ("0000", ...)
  frame         INTEGER NOT NULL CHECK (frame >= 0),  -- frame index within the sequence
  detections    INTEGER NOT NULL CHECK (detections >= 0),  -- [count] detections over all agents
  fused         INTEGER NOT NULL CHECK (fused >= 0),       -- [count] boxes after cross-agent fusion
  tracks        INTEGER NOT NULL CHECK (tracks >= 0),      -- [count] tracks reported for the frame
  tp            INTEGER CHECK (tp >= 0),    -- [count] true positives; NULL: no ground truth
  fp            INTEGER CHECK (fp >= 0),    -- [count] false positives; NULL: no ground truth
  fn            INTEGER CHECK (fn >= 0),    -- [count] false negatives (misses); NULL: no ground truth
  ids           INTEGER CHECK (ids >= 0),   -- [count] identity switches; NULL: no ground truth
  processing_ms REAL NOT NULL CHECK (processing_ms >= 0),  -- [ms] tracker time for the frame
  PRIMARY KEY (run_id, sequence, frame),   -- the UNIQUE constraint: one row per frame of a run
  FOREIGN KEY (run_id, batch) REFERENCES batches (run_id, batch) ON DELETE CASCADE
) WITHOUT ROWID;

CREATE TABLE tracks (
  run_id   INTEGER NOT NULL,             -- owning run
  sequence TEXT NOT NULL,                -- sequence name, as in frames
  frame    INTEGER NOT NULL,             -- frame index, as in frames
  track_id INTEGER NOT NULL,             -- tracker-assigned identity, unique within the frame
  x        REAL NOT NULL,                -- [m] Box3D::x, footprint centre along x
  y        REAL NOT NULL,                -- [m] Box3D::y, top of the vertical span [y - h, y]
  z        REAL NOT NULL,                -- [m] Box3D::z, footprint centre along z
  l        REAL NOT NULL,                -- [m] Box3D::l, length along the local x axis
  w        REAL NOT NULL,                -- [m] Box3D::w, width along the local z axis
  h        REAL NOT NULL,                -- [m] Box3D::h, height along y
  yaw      REAL NOT NULL,                -- [rad] Box3D::yaw, rotation about y
  score    REAL NOT NULL,                -- [1] track confidence
  PRIMARY KEY (run_id, sequence, frame, track_id),
  FOREIGN KEY (run_id, sequence, frame) REFERENCES frames (run_id, sequence, frame)
    ON DELETE CASCADE
) WITHOUT ROWID;

PRAGMA user_version = 1;
