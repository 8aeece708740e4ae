-- 005_inputs_stored_once.sql: a run's input is stored once, whatever the number of runs on it,
-- and its tracks compactly; the PostgreSQL form of SQLite's 008_inputs_stored_once.sql (the
-- same tables, encodings and counting: storage/input_codec.h, storage/track_codec.h).
--
-- input_objects holds each part once, addressed by the SHA-256 of its canonical encoding;
-- batch_parts lists a batch's parts; refs counts the batch_parts rows that name a part:
-- cdkf_store_input adds them (an INSERT ... ON CONFLICT that also locks the part, so a
-- concurrent delete of its last user cannot remove it under the commit), and the statement
-- trigger on batch_parts takes them away and removes the parts no batch names any more (a run's
-- delete cascades runs -> batches -> batch_parts).
--
-- The old tables are renamed here and moved by the store right after this script, in the same
-- transaction (PostgresRunStore: each legacy input decoded and stored as parts, each track row
-- into its block; an input that does not decode is kept as a part of its own), then dropped.

CREATE TABLE input_objects (
  id     BIGINT GENERATED ALWAYS AS IDENTITY PRIMARY KEY,  -- the part's number
  sha256 BYTEA NOT NULL UNIQUE,   -- 32 bytes: SHA-256 of the part's canonical encoding
  refs   BIGINT NOT NULL CHECK (refs >= 0),  -- [count] batch_parts rows naming it
  data   BYTEA NOT NULL           -- the canonical encoding, deflated (input_codec.h)
);

ALTER TABLE batch_inputs RENAME TO legacy_batch_inputs;
ALTER TABLE legacy_batch_inputs RENAME CONSTRAINT batch_inputs_pkey TO legacy_batch_inputs_pkey;

CREATE TABLE batch_inputs (
  run_id   BIGINT NOT NULL,  -- owning run
  batch    BIGINT NOT NULL,  -- the batch the input belongs to
  manifest BYTEA NOT NULL,   -- its frames and their parts, deflated (input_codec.h); empty for an
                             -- input of schema 1-4 that did not decode (its one part holds the
                             -- old bytes)
  PRIMARY KEY (run_id, batch),
  FOREIGN KEY (run_id, batch) REFERENCES batches (run_id, batch) ON DELETE CASCADE
);

CREATE TABLE batch_parts (
  run_id    BIGINT NOT NULL,   -- owning run
  batch     BIGINT NOT NULL,   -- the batch
  position  INTEGER NOT NULL,  -- the part's index in the batch's manifest, from 0
  object_id BIGINT NOT NULL REFERENCES input_objects (id),  -- the part
  PRIMARY KEY (run_id, batch, position),
  FOREIGN KEY (run_id, batch) REFERENCES batches (run_id, batch) ON DELETE CASCADE
);
CREATE INDEX batch_parts_by_object ON batch_parts (object_id);

CREATE FUNCTION cdkf_release_parts() RETURNS TRIGGER LANGUAGE plpgsql AS $$
BEGIN
  UPDATE input_objects o SET refs = o.refs - g.n
    FROM (SELECT object_id, count(*) AS n FROM released GROUP BY object_id) g
    WHERE o.id = g.object_id;
  DELETE FROM input_objects o WHERE o.refs = 0 AND o.id IN (SELECT object_id FROM released);
  RETURN NULL;
END
$$;
CREATE TRIGGER batch_parts_release AFTER DELETE ON batch_parts
  REFERENCING OLD TABLE AS released FOR EACH STATEMENT EXECUTE FUNCTION cdkf_release_parts();

-- A batch's input: its parts (each stored unless some batch stored it already, and counted),
-- their positions and the manifest. Called by cdkf_commit_batch and by the migration's move.
CREATE FUNCTION cdkf_store_input(p_run BIGINT, p_batch BIGINT, p_manifest BYTEA,
                                 p_part_sha BYTEA[], p_part_data BYTEA[])
RETURNS VOID LANGUAGE plpgsql AS $$
BEGIN
  WITH parts AS (
    SELECT u.sha, u.data, u.n FROM unnest(p_part_sha, p_part_data) WITH ORDINALITY AS u (sha, data, n)
  ), stored AS (
    INSERT INTO input_objects (sha256, refs, data) SELECT sha, 1, data FROM parts ORDER BY n
      ON CONFLICT (sha256) DO UPDATE SET refs = input_objects.refs + 1
      RETURNING id, sha256
  )
  INSERT INTO batch_parts (run_id, batch, position, object_id)
    SELECT p_run, p_batch, p.n - 1, s.id FROM parts p JOIN stored s ON s.sha256 = p.sha;
  INSERT INTO batch_inputs (run_id, batch, manifest) VALUES (p_run, p_batch, p_manifest);
END
$$;

ALTER TABLE tracks RENAME TO legacy_tracks;
ALTER TABLE legacy_tracks RENAME CONSTRAINT tracks_pkey TO legacy_tracks_pkey;

CREATE TABLE track_blocks (
  run_id      BIGINT NOT NULL,   -- owning run
  batch       BIGINT NOT NULL,   -- the batch that committed the tracks
  sequence    TEXT NOT NULL,     -- their sequence
  first_frame INTEGER NOT NULL,  -- the block's first frame with a track
  last_frame  INTEGER NOT NULL,  -- its last frame with a track
  tracks      BIGINT NOT NULL CHECK (tracks >= 0),  -- [count] track rows in the block
  data        BYTEA NOT NULL,    -- the rows, encoded and deflated (track_codec.h)
  PRIMARY KEY (run_id, batch, sequence),
  FOREIGN KEY (run_id, batch) REFERENCES batches (run_id, batch) ON DELETE CASCADE
);
CREATE INDEX track_blocks_by_frame ON track_blocks (run_id, sequence, first_frame);

CREATE FUNCTION cdkf_store_track_blocks(p_run BIGINT, p_batch BIGINT, b_sequence TEXT[],
                                        b_first INTEGER[], b_last INTEGER[], b_tracks BIGINT[],
                                        b_data BYTEA[])
RETURNS VOID LANGUAGE plpgsql AS $$
BEGIN
  INSERT INTO track_blocks (run_id, batch, sequence, first_frame, last_frame, tracks, data)
    SELECT p_run, p_batch, u.*
    FROM unnest(b_sequence, b_first, b_last, b_tracks, b_data) AS u;
END
$$;

DROP FUNCTION cdkf_commit_batch(TEXT, BIGINT, BIGINT, BYTEA, TEXT[], INTEGER[], INTEGER[],
    INTEGER[], INTEGER[], INTEGER[], INTEGER[], INTEGER[], INTEGER[], DOUBLE PRECISION[], TEXT[],
    INTEGER[], INTEGER[], DOUBLE PRECISION[], DOUBLE PRECISION[], DOUBLE PRECISION[],
    DOUBLE PRECISION[], DOUBLE PRECISION[], DOUBLE PRECISION[], DOUBLE PRECISION[],
    DOUBLE PRECISION[], INTEGER[]);

CREATE FUNCTION cdkf_commit_batch(
    p_server TEXT, p_run BIGINT, p_batch BIGINT,
    p_manifest BYTEA, p_part_sha BYTEA[], p_part_data BYTEA[],
    f_sequence TEXT[], f_frame INTEGER[], f_detections INTEGER[], f_fused INTEGER[],
    f_tracks INTEGER[], f_tp INTEGER[], f_fp INTEGER[], f_fn INTEGER[], f_ids INTEGER[],
    f_ms DOUBLE PRECISION[],
    b_sequence TEXT[], b_first INTEGER[], b_last INTEGER[], b_tracks BIGINT[], b_data BYTEA[])
RETURNS TEXT LANGUAGE plpgsql AS $$
DECLARE
  v_status TEXT;
  v_server TEXT;
  v_frames BIGINT := coalesce(array_length(f_frame, 1), 0);
BEGIN
  SELECT status, server INTO v_status, v_server FROM runs WHERE id = p_run FOR UPDATE;
  IF NOT FOUND THEN
    RETURN 'missing';
  END IF;
  IF EXISTS (SELECT 1 FROM batches WHERE run_id = p_run AND batch = p_batch) THEN
    RETURN 'duplicate';
  END IF;
  IF v_status <> 'running' THEN
    RETURN 'status:' || v_status;
  END IF;
  IF v_server <> '' AND v_server <> p_server THEN
    RETURN 'server:' || v_server;  -- another server claimed it (this one's lease ran out)
  END IF;
  INSERT INTO batches (run_id, batch, frames, committed)
    VALUES (p_run, p_batch, v_frames,
            to_char(clock_timestamp() AT TIME ZONE 'UTC', 'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"'));
  IF p_manifest IS NOT NULL THEN
    PERFORM cdkf_store_input(p_run, p_batch, p_manifest, p_part_sha, p_part_data);
  END IF;
  INSERT INTO frames (run_id, batch, sequence, frame, detections, fused, tracks, tp, fp, fn, ids,
                      processing_ms)
    SELECT p_run, p_batch, u.*
    FROM unnest(f_sequence, f_frame, f_detections, f_fused, f_tracks, f_tp, f_fp, f_fn, f_ids,
                f_ms) AS u;
  PERFORM cdkf_store_track_blocks(p_run, p_batch, b_sequence, b_first, b_last, b_tracks, b_data);
  UPDATE runs SET frames = frames + v_frames WHERE id = p_run;
  RETURN 'committed';
END
$$;
