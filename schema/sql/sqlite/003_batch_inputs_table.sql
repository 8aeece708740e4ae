-- 003_batch_inputs_table.sql: a batch's input frames move out of `batches` into a table of
-- their own. `batches` is a WITHOUT ROWID table, so its rows are the cells of its key b-tree: a
-- 30 KB input spilled onto overflow pages, and SQLite reads a whole overflowing cell whenever
-- a key lookup compares against it, which the foreign key check of every inserted frame does
-- (frames -> batches). The server spent a tenth of its commit time copying inputs that way.
-- `batch_inputs` is an ordinary rowid table: its key lookups go through the small cells of its
-- primary-key index and the blob is read only when asked for.

CREATE TABLE batch_inputs (
  run_id INTEGER NOT NULL,  -- owning run
  batch  INTEGER NOT NULL,  -- the batch the input belongs to
  input  BLOB NOT NULL,     -- the batch's input frames in the encoding of server/frame_codec.h
  PRIMARY KEY (run_id, batch),
  FOREIGN KEY (run_id, batch) REFERENCES batches (run_id, batch) ON DELETE CASCADE
);

INSERT INTO batch_inputs (run_id, batch, input)
  SELECT run_id, batch, input FROM batches WHERE input IS NOT NULL;

ALTER TABLE batches DROP COLUMN input;

PRAGMA user_version = 3;
