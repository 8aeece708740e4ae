-- 004_run_owner.sql: who owns a run. `owner` is the client that began it (its DDS client id,
-- informational); `credential_sha256` is the SHA-256 (hex) of the run's credential, the secret
-- BeginRun returned to its owner: a request from another client that changes the run (a resume,
-- an abort, an end) must present it. Runs stored before this version have neither ('') and may be
-- resumed or aborted by any client, as before.
ALTER TABLE runs ADD COLUMN owner TEXT NOT NULL DEFAULT '';
ALTER TABLE runs ADD COLUMN credential_sha256 TEXT NOT NULL DEFAULT '';

PRAGMA user_version = 4;
