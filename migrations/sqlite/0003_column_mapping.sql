-- How the log's file was read: the column mapping given at upload (the text
-- form of ingest::format_column_mapping, e.g. "heading_ref:yaw,mx:mag_x"),
-- and the clock and magnetometer instance chosen for it, so that a re-read of
-- the stored bytes (reprocessing) binds the same columns. Empty = defaults.
ALTER TABLE logs ADD COLUMN column_mapping TEXT NOT NULL DEFAULT '';
ALTER TABLE logs ADD COLUMN time_unit TEXT NOT NULL DEFAULT '';
ALTER TABLE logs ADD COLUMN instance INTEGER CHECK (instance IS NULL OR instance >= 0);
