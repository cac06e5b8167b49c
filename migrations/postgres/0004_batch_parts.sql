-- A batch reprocess shared by several servers is split into parts: reprocess
-- jobs of their own, each over the log ids after its progress_cursor up to its
-- progress_through, that any server's worker claims. parent_id names the batch
-- job whose progress each part adds to; NULL for every other job.
ALTER TABLE jobs ADD COLUMN parent_id BIGINT REFERENCES jobs (id) ON DELETE CASCADE;

CREATE INDEX jobs_parent ON jobs (parent_id);
