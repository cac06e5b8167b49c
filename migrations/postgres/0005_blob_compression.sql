-- PostgreSQL compresses large values it moves out of line (TOAST) with pglz
-- by default, which costs more CPU than the rest of an upload together (an
-- upload's bytes and its channels' doubles compress little). lz4 is several
-- times faster at a like ratio; values stored before keep their pglz form and
-- stay readable.
ALTER TABLE log_files ALTER COLUMN bytes SET COMPRESSION lz4;
ALTER TABLE log_samples ALTER COLUMN data SET COMPRESSION lz4;
