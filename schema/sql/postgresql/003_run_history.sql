-- 003_run_history.sql: the history metadata of SQLite's 005_run_history.sql (where a run came
-- from, its note and tags) and the tracks' output order, in PostgreSQL's types. The commit
-- function is replaced to store each track's ordinal: tracks come frame after frame in the
-- batch's arrays, each frame's in its output order, so the array position orders them within
-- their frame, and its object class (SQLite's 005: `type`), from a new array argument: the
-- function of 002 is dropped.
ALTER TABLE runs ADD COLUMN client_version TEXT NOT NULL DEFAULT '';
ALTER TABLE runs ADD COLUMN source_commit TEXT NOT NULL DEFAULT '';
ALTER TABLE runs ADD COLUMN note TEXT NOT NULL DEFAULT '';

CREATE TABLE run_tags (
  run_id BIGINT NOT NULL REFERENCES runs (id) ON DELETE CASCADE,  -- the run tagged
  key    TEXT NOT NULL,           -- [A-Za-z0-9_.-]{1,64}, starting with a letter or digit
  value  TEXT NOT NULL,           -- at most 256 bytes; may be ''
  PRIMARY KEY (run_id, key)
);
CREATE INDEX run_tags_by_key ON run_tags (key, value);

ALTER TABLE tracks ADD COLUMN ordinal INTEGER;  -- position in its frame's output; NULL: earlier
ALTER TABLE tracks ADD COLUMN type INTEGER;     -- object class: 1 pedestrian, 2 car, 3 cyclist

DROP FUNCTION cdkf_commit_batch(TEXT, BIGINT, BIGINT, BYTEA, TEXT[], INTEGER[], INTEGER[],
    INTEGER[], INTEGER[], INTEGER[], INTEGER[], INTEGER[], INTEGER[], DOUBLE PRECISION[], TEXT[],
    INTEGER[], INTEGER[], DOUBLE PRECISION[], DOUBLE PRECISION[], DOUBLE PRECISION[],
    DOUBLE PRECISION[], DOUBLE PRECISION[], DOUBLE PRECISION[], DOUBLE PRECISION[],
    DOUBLE PRECISION[]);

CREATE FUNCTION cdkf_commit_batch(
    p_server TEXT, p_run BIGINT, p_batch BIGINT, p_input BYTEA,
    f_sequence TEXT[], f_frame INTEGER[], f_detections INTEGER[], f_fused INTEGER[],
    f_tracks INTEGER[], f_tp INTEGER[], f_fp INTEGER[], f_fn INTEGER[], f_ids INTEGER[],
    f_ms DOUBLE PRECISION[],
    t_sequence TEXT[], t_frame INTEGER[], t_id INTEGER[], t_x DOUBLE PRECISION[],
    t_y DOUBLE PRECISION[], t_z DOUBLE PRECISION[], t_l DOUBLE PRECISION[],
    t_w DOUBLE PRECISION[], t_h DOUBLE PRECISION[], t_yaw DOUBLE PRECISION[],
    t_score DOUBLE PRECISION[], t_type INTEGER[])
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
  IF p_input IS NOT NULL THEN
    INSERT INTO batch_inputs (run_id, batch, input) VALUES (p_run, p_batch, p_input);
  END IF;
  INSERT INTO frames (run_id, batch, sequence, frame, detections, fused, tracks, tp, fp, fn, ids,
                      processing_ms)
    SELECT p_run, p_batch, u.*
    FROM unnest(f_sequence, f_frame, f_detections, f_fused, f_tracks, f_tp, f_fp, f_fn, f_ids,
                f_ms) AS u;
  INSERT INTO tracks (run_id, sequence, frame, track_id, x, y, z, l, w, h, yaw, score, type,
                      ordinal)
    SELECT p_run, u.s, u.f, u.i, u.x, u.y, u.z, u.l, u.w, u.h, u.yaw, u.score, u.t, u.n - 1
    FROM unnest(t_sequence, t_frame, t_id, t_x, t_y, t_z, t_l, t_w, t_h, t_yaw, t_score, t_type)
         WITH ORDINALITY AS u (s, f, i, x, y, z, l, w, h, yaw, score, t, n);
  UPDATE runs SET frames = frames + v_frames WHERE id = p_run;
  RETURN 'committed';
END
$$;
