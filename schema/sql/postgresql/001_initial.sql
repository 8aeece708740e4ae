-- 001_initial.sql: the PostgreSQL schema of the run store (storage/postgres_run_store.h), the same
-- tables and constraints as SQLite's schema 4 (schema/sql/sqlite/), in PostgreSQL's types.
-- Applied in one transaction under an advisory lock, so servers starting together migrate once;
-- cdkf_schema holds the version.

CREATE TABLE runs (
  id                BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,  -- run id (1, 2, ...)
  name              TEXT NOT NULL,              -- human-chosen run name
  preset            TEXT NOT NULL,              -- tracker preset the config started from, "" if none
  config_json       TEXT NOT NULL,              -- the complete tracker configuration as JSON
  dataset           TEXT NOT NULL,              -- data set / split the run reads (free text)
  protocol          TEXT NOT NULL,              -- evaluation protocol ("ab3dmot" or "3d")
  iou               DOUBLE PRECISION NOT NULL,  -- [1] IoU threshold of the evaluation, in (0, 1]
  software_version  TEXT NOT NULL,              -- version string of the software that ran it
  status            TEXT NOT NULL               -- running | complete | failed | interrupted
                    CHECK (status IN ('running', 'complete', 'failed', 'interrupted')),
  created           TEXT NOT NULL,              -- [UTC ISO-8601] when BeginRun stored the run
  finished          TEXT,                       -- [UTC ISO-8601] when FinishRun ended it
  frames            BIGINT NOT NULL DEFAULT 0 CHECK (frames >= 0),  -- [count] frames committed
  evaluation_json   TEXT,                       -- evaluation result as JSON, set by FinishRun
  owner             TEXT NOT NULL DEFAULT '',   -- the client that began it ("" in process)
  credential_sha256 TEXT NOT NULL DEFAULT '',   -- SHA-256 (hex) of the run's credential
  -- Several servers on one database (cdkf-server --shared): a run in progress is held by one
  -- server (its id; '' with one server) until lease_until, which the holder renews. A commit from
  -- another server is refused (002), and a run whose lease has run out may be claimed by any
  -- server (a resume).
  server            TEXT NOT NULL DEFAULT '',
  lease_until       TIMESTAMPTZ
);
CREATE INDEX runs_by_status ON runs (status);

CREATE TABLE batches (
  run_id    BIGINT NOT NULL REFERENCES runs (id) ON DELETE CASCADE,  -- owning run
  batch     BIGINT NOT NULL,                  -- batch number chosen by the writer
  frames    BIGINT NOT NULL CHECK (frames >= 0),  -- [count] frames the batch committed
  committed TEXT NOT NULL,                    -- [UTC ISO-8601] when the batch was committed
  PRIMARY KEY (run_id, batch)
);

CREATE TABLE batch_inputs (
  run_id BIGINT NOT NULL,  -- owning run
  batch  BIGINT NOT NULL,  -- the batch the input belongs to
  input  BYTEA NOT NULL,   -- the batch's input frames in the encoding of server/frame_codec.h
  PRIMARY KEY (run_id, batch),
  FOREIGN KEY (run_id, batch) REFERENCES batches (run_id, batch) ON DELETE CASCADE
);

CREATE TABLE frames (
  run_id        BIGINT NOT NULL,               -- owning run
  batch         BIGINT NOT NULL,               -- batch that committed this frame
  sequence      TEXT NOT NULL,                 -- sequence name ("0000", ...)
  frame         INTEGER NOT NULL CHECK (frame >= 0),          -- frame index within the sequence
  detections    INTEGER NOT NULL CHECK (detections >= 0),     -- [count] detections, all agents
  fused         INTEGER NOT NULL CHECK (fused >= 0),          -- [count] boxes after fusion
  tracks        INTEGER NOT NULL CHECK (tracks >= 0),         -- [count] tracks reported
  tp            INTEGER CHECK (tp >= 0),       -- [count] true positives; NULL: no ground truth
  fp            INTEGER CHECK (fp >= 0),       -- [count] false positives; NULL: no ground truth
  fn            INTEGER CHECK (fn >= 0),       -- [count] misses; NULL: no ground truth
  ids           INTEGER CHECK (ids >= 0),      -- [count] identity switches; NULL: no ground truth
  processing_ms DOUBLE PRECISION NOT NULL CHECK (processing_ms >= 0),  -- [ms] tracker time
  PRIMARY KEY (run_id, sequence, frame),       -- one row per frame of a run
  FOREIGN KEY (run_id, batch) REFERENCES batches (run_id, batch) ON DELETE CASCADE
);

CREATE TABLE tracks (
  run_id   BIGINT NOT NULL,            -- owning run
  sequence TEXT NOT NULL,              -- sequence name, as in frames
  frame    INTEGER NOT NULL,           -- frame index, as in frames
  track_id INTEGER NOT NULL,           -- tracker-assigned identity, unique within the frame
  x        DOUBLE PRECISION NOT NULL,  -- [m] Box3D::x
  y        DOUBLE PRECISION NOT NULL,  -- [m] Box3D::y
  z        DOUBLE PRECISION NOT NULL,  -- [m] Box3D::z
  l        DOUBLE PRECISION NOT NULL,  -- [m] Box3D::l
  w        DOUBLE PRECISION NOT NULL,  -- [m] Box3D::w
  h        DOUBLE PRECISION NOT NULL,  -- [m] Box3D::h
  yaw      DOUBLE PRECISION NOT NULL,  -- [rad] Box3D::yaw
  score    DOUBLE PRECISION NOT NULL,  -- [1] track confidence
  PRIMARY KEY (run_id, sequence, frame, track_id),
  FOREIGN KEY (run_id, sequence, frame) REFERENCES frames (run_id, sequence, frame)
    ON DELETE CASCADE
);
