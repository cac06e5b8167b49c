-- A batch job resumes from a cursor, not from a count: the last log id it
-- processed (batches run in ascending log id) and the highest log id it covers,
-- fixed when it starts. Logs of the batch that were deleted before it reached
-- them are counted apart, so done + skipped = total when it ends.
ALTER TABLE jobs ADD COLUMN progress_skipped BIGINT NOT NULL DEFAULT 0 CHECK (progress_skipped >= 0);
ALTER TABLE jobs ADD COLUMN progress_cursor BIGINT;
ALTER TABLE jobs ADD COLUMN progress_through BIGINT;

-- How many times this (log, version, parameters) result has been computed and
-- saved: 1 for the first save, + 1 for each replacement.
ALTER TABLE analyses ADD COLUMN revision BIGINT NOT NULL DEFAULT 1 CHECK (revision >= 1);
