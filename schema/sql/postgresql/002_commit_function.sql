-- 002_commit_function.sql: a batch's whole commit as one server-side function, so that it costs
-- one round trip instead of eight (BEGIN, the run's row locked, batch, input, frames, tracks, the
-- frame count, COMMIT): on the 2-core development machine a commit of 8 frames took 4.1 ms as
-- statements and the round trips were most of it. Called in its own (implicit) transaction: a
-- violated constraint raises and rolls back everything. Returns 'committed', 'duplicate' (the
-- batch was committed before; nothing changed), 'missing' (no such run), 'status:<status>'
-- (the run is not running) or 'server:<id>' (another server holds the run: p_server's lease on
-- it ran out).

CREATE FUNCTION cdkf_commit_batch(
    p_server TEXT, p_run BIGINT, p_batch BIGINT, p_input BYTEA,
    f_sequence TEXT[], f_frame INTEGER[], f_detections INTEGER[], f_fused INTEGER[],
    f_tracks INTEGER[], f_tp INTEGER[], f_fp INTEGER[], f_fn INTEGER[], f_ids INTEGER[],
    f_ms DOUBLE PRECISION[],
    t_sequence TEXT[], t_frame INTEGER[], t_id INTEGER[], t_x DOUBLE PRECISION[],
    t_y DOUBLE PRECISION[], t_z DOUBLE PRECISION[], t_l DOUBLE PRECISION[],
    t_w DOUBLE PRECISION[], t_h DOUBLE PRECISION[], t_yaw DOUBLE PRECISION[],
    t_score DOUBLE PRECISION[])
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
  INSERT INTO tracks (run_id, sequence, frame, track_id, x, y, z, l, w, h, yaw, score)
    SELECT p_run, u.*
    FROM unnest(t_sequence, t_frame, t_id, t_x, t_y, t_z, t_l, t_w, t_h, t_yaw, t_score) AS u;
  UPDATE runs SET frames = frames + v_frames WHERE id = p_run;
  RETURN 'committed';
END
$$;
