-- Numbered with migrations/postgres/0005_blob_compression.sql, which switches
-- PostgreSQL's compression of the stored bytes and channels to lz4. SQLite
-- stores blobs as they are: nothing changes here.
SELECT 1;
