-- Initial schema: rotation logs (metadata, original bytes, columnar samples,
-- tags), analysis results keyed by (log, version, parameters), and the job table.

CREATE TABLE logs (
  id            INTEGER PRIMARY KEY,
  content_hash  TEXT NOT NULL UNIQUE CHECK (length(content_hash) = 64),
  file_name     TEXT NOT NULL DEFAULT '',
  source_format TEXT NOT NULL DEFAULT '',
  unit          TEXT NOT NULL DEFAULT '',
  device_id     TEXT NOT NULL DEFAULT '',
  platform      TEXT NOT NULL DEFAULT '',
  case_label    TEXT NOT NULL DEFAULT '',
  session_id    TEXT NOT NULL DEFAULT '',
  notes         TEXT NOT NULL DEFAULT '',
  uploaded_at   TEXT NOT NULL,
  sample_count  INTEGER NOT NULL CHECK (sample_count > 0),
  -- Comma-separated canonical channel names, in Channel order ("t,mx,my").
  channels      TEXT NOT NULL,
  byte_size     INTEGER NOT NULL CHECK (byte_size > 0)
) STRICT;

CREATE INDEX logs_uploaded_at ON logs (uploaded_at, id);
CREATE INDEX logs_device ON logs (device_id);
CREATE INDEX logs_session ON logs (session_id, uploaded_at);

CREATE TABLE log_tags (
  log_id INTEGER NOT NULL REFERENCES logs (id) ON DELETE CASCADE,
  tag    TEXT NOT NULL CHECK (tag <> ''),
  PRIMARY KEY (log_id, tag)
) STRICT, WITHOUT ROWID;

CREATE INDEX log_tags_tag ON log_tags (tag, log_id);

-- The upload byte for byte, kept apart so that listing logs never reads it.
CREATE TABLE log_files (
  log_id INTEGER PRIMARY KEY REFERENCES logs (id) ON DELETE CASCADE,
  bytes  BLOB NOT NULL
) STRICT;

-- One row per present channel: sample_count little-endian IEEE-754 doubles.
CREATE TABLE log_samples (
  log_id  INTEGER NOT NULL REFERENCES logs (id) ON DELETE CASCADE,
  channel TEXT NOT NULL,
  data    BLOB NOT NULL,
  PRIMARY KEY (log_id, channel)
) STRICT;

CREATE TABLE analyses (
  id               INTEGER PRIMARY KEY,
  log_id           INTEGER NOT NULL REFERENCES logs (id) ON DELETE CASCADE,
  analysis_version TEXT NOT NULL,
  parameters_key   TEXT NOT NULL,
  result           TEXT NOT NULL,
  created_at       TEXT NOT NULL,
  UNIQUE (log_id, analysis_version, parameters_key)
) STRICT;

CREATE INDEX analyses_latest ON analyses (log_id, analysis_version, created_at);

CREATE TABLE jobs (
  id               INTEGER PRIMARY KEY,
  kind             TEXT NOT NULL CHECK (kind IN ('analyze', 'reprocess')),
  state            TEXT NOT NULL CHECK (state IN ('queued', 'running', 'succeeded', 'failed')),
  log_id           INTEGER REFERENCES logs (id) ON DELETE CASCADE,
  payload          TEXT NOT NULL DEFAULT '',
  attempts         INTEGER NOT NULL DEFAULT 0 CHECK (attempts >= 0),
  max_attempts     INTEGER NOT NULL CHECK (max_attempts >= 1),
  error            TEXT,
  progress_done    INTEGER NOT NULL DEFAULT 0,
  progress_total   INTEGER NOT NULL DEFAULT 0,
  progress_failed  INTEGER NOT NULL DEFAULT 0,
  created_at       TEXT NOT NULL,
  started_at       TEXT,
  finished_at      TEXT,
  lease_expires_at TEXT,
  -- Terminal states, and only they, carry finished_at.
  CHECK ((state IN ('succeeded', 'failed')) = (finished_at IS NOT NULL)),
  -- A running job always has a start and a lease.
  CHECK (state <> 'running' OR (started_at IS NOT NULL AND lease_expires_at IS NOT NULL))
) STRICT;

CREATE INDEX jobs_state_created ON jobs (state, created_at, id);
CREATE INDEX jobs_log ON jobs (log_id);
