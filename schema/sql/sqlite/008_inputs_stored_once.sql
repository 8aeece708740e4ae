-- 008_inputs_stored_once.sql: a run's input is stored once, whatever the number of runs on it,
-- and its tracks compactly (issue 30: a V2V4Real train run added 48 MB, of which 31 MB were its
-- input again and 19 MB tracks rows).
--
-- Inputs: a batch's frames are cut into parts (each agent's pose and detections of a frame, and
-- the frame's ground truth: storage/input_codec.h), and a part is stored once in input_objects,
-- addressed by the SHA-256 of its canonical encoding. batch_parts lists the parts of a batch;
-- its triggers count the batches that use a part (refs) and remove the part with the last one
-- (a run's delete cascades runs -> batches -> batch_parts). batch_inputs keeps a batch's
-- manifest: per frame its sequence, number, timestamp and the indices of its parts.
--
-- Tracks: one row of track_blocks per sequence of a committed batch, its tracks encoded and
-- deflated (storage/track_codec.h: values at the result files' 6 decimals).
--
-- The old tables are renamed here and moved by the store right after this script, in the same
-- transaction (SqliteRunStore: every legacy input decoded and stored as parts, every track row
-- into its block; an input that does not decode is kept, byte for byte, as a part of its own,
-- and a replay of its run says so), then dropped.

CREATE TABLE input_objects (
  id     INTEGER PRIMARY KEY,    -- the part's number, referred to by batch_parts
  sha256 BLOB NOT NULL UNIQUE,   -- 32 bytes: SHA-256 of the part's canonical encoding
  refs   INTEGER NOT NULL DEFAULT 0 CHECK (refs >= 0),  -- [count] batch_parts rows naming it
  data   BLOB NOT NULL           -- the canonical encoding, deflated (input_codec.h)
);

ALTER TABLE batch_inputs RENAME TO legacy_batch_inputs;

CREATE TABLE batch_inputs (
  run_id   INTEGER NOT NULL,  -- owning run
  batch    INTEGER NOT NULL,  -- the batch the input belongs to
  manifest BLOB NOT NULL,     -- its frames and their parts, deflated (input_codec.h); empty for
                              -- an input of schema 2-7 that did not decode (its one part holds
                              -- the old bytes)
  PRIMARY KEY (run_id, batch),
  FOREIGN KEY (run_id, batch) REFERENCES batches (run_id, batch) ON DELETE CASCADE
);

CREATE TABLE batch_parts (
  run_id    INTEGER NOT NULL,   -- owning run
  batch     INTEGER NOT NULL,   -- the batch
  position  INTEGER NOT NULL,   -- the part's index in the batch's manifest, from 0
  object_id INTEGER NOT NULL REFERENCES input_objects (id),  -- the part
  PRIMARY KEY (run_id, batch, position),
  FOREIGN KEY (run_id, batch) REFERENCES batches (run_id, batch) ON DELETE CASCADE
) WITHOUT ROWID;

CREATE TRIGGER batch_parts_count AFTER INSERT ON batch_parts
BEGIN
  UPDATE input_objects SET refs = refs + 1 WHERE id = NEW.object_id;
END;

CREATE TRIGGER batch_parts_release AFTER DELETE ON batch_parts
BEGIN
  UPDATE input_objects SET refs = refs - 1 WHERE id = OLD.object_id;
  DELETE FROM input_objects WHERE id = OLD.object_id AND refs = 0;
END;

ALTER TABLE tracks RENAME TO legacy_tracks;

CREATE TABLE track_blocks (
  run_id      INTEGER NOT NULL,  -- owning run
  batch       INTEGER NOT NULL,  -- the batch that committed the tracks
  sequence    TEXT NOT NULL,     -- their sequence
  first_frame INTEGER NOT NULL,  -- the block's first frame with a track
  last_frame  INTEGER NOT NULL,  -- its last frame with a track
  tracks      INTEGER NOT NULL CHECK (tracks >= 0),  -- [count] track rows in the block
  data        BLOB NOT NULL,     -- the rows, encoded and deflated (track_codec.h)
  PRIMARY KEY (run_id, batch, sequence),
  FOREIGN KEY (run_id, batch) REFERENCES batches (run_id, batch) ON DELETE CASCADE
);  -- a rowid table, as batch_inputs (003): its key lookups do not read the blobs
CREATE INDEX track_blocks_by_frame ON track_blocks (run_id, sequence, first_frame);

PRAGMA user_version = 8;
