-- 002_batch_inputs.sql: every committed batch keeps the input frames it was given, so a run cut
-- short by a crash (status interrupted) or a failed commit (status failed) can rebuild its
-- tracker state exactly by replaying them, and then continue (cdkf submit --resume RUN,
-- TrackingService::ResumeRun). The frames are stored in the batch's own transaction, so the
-- inputs and the results of a batch are committed together or not at all.

ALTER TABLE batches ADD COLUMN input BLOB;  -- the batch's input frames in the encoding of
                                            -- server/frame_codec.h; NULL for batches committed
                                            -- under schema 1 (such a run cannot be resumed)

PRAGMA user_version = 2;
