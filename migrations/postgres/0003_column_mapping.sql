-- How the log's file was read: the column mapping given at upload (the text
-- form of ingest::format_column_mapping, e.g. "heading_ref:yaw,mx:mag_x"),
-- and the clock and magnetometer instance chosen for it, so that a re-read of
-- the stored bytes (reprocessing) binds the same columns. Empty = defaults.
-- TEXT is COLLATE "C" (byte order, as in SQLite), as in 0001_initial.sql.
ALTER TABLE logs ADD COLUMN column_mapping TEXT COLLATE "C" NOT NULL DEFAULT '';
ALTER TABLE logs ADD COLUMN time_unit TEXT COLLATE "C" NOT NULL DEFAULT '';
ALTER TABLE logs ADD COLUMN instance BIGINT CHECK (instance IS NULL OR instance >= 0);
