// Reading the API's JSON into the few shapes the pages draw. The server's DTOs are
// the reference (server/README.md); these accessors keep that knowledge in one place.

// Returns the first of the dotted paths that is defined in obj, else undefined.
export function pick(obj, ...paths) {
  for (const path of paths) {
    let cur = obj;
    for (const key of path.split('.')) {
      if (cur === null || cur === undefined) break;
      cur = cur[key];
    }
    if (cur !== undefined && cur !== null) return cur;
  }
  return undefined;
}

// Names of the upload form fields sent to POST /logs (multipart) and of the
// matching query parameters of GET /logs.
export const METADATA_FIELDS = [
  ['case_label', 'Case label'],
  ['device_id', 'Device'],
  ['platform', 'Platform'],
  ['session_id', 'Session'],
  ['tags', 'Tags (comma separated)'],
  ['notes', 'Notes'],
];

export const LIST_FILTERS = [
  ['q', 'Search name or notes', 'search'],
  ['device', 'Device', 'text'],
  ['platform', 'Platform', 'text'],
  ['case_label', 'Case label', 'text'],
  ['session', 'Session', 'text'],
  ['tag', 'Tag', 'text'],
  ['from', 'Uploaded from', 'date'],
  ['to', 'Uploaded before', 'date'],
];

export const SORT_FIELDS = [
  ['uploaded_at', 'Upload time'],
  ['id', 'Id'],
  ['file_name', 'File name'],
  ['device_id', 'Device'],
  ['case_label', 'Case label'],
  ['sample_count', 'Samples'],
];

// A stored log: {id, name, case_label, device, platform, session, tags[], notes,
// uploaded_at, sample_count, unit, channels[], byte_size, status}.
export function logView(raw) {
  const log = pick(raw, 'log') ?? raw;
  const tags = pick(log, 'tags', 'metadata.tags') ?? [];
  return {
    id: pick(log, 'id'),
    name: pick(log, 'file_name', 'metadata.file_name', 'name') ?? '',
    case_label: pick(log, 'case_label', 'metadata.case_label') ?? '',
    device: pick(log, 'device_id', 'metadata.device_id', 'device') ?? '',
    platform: pick(log, 'platform', 'metadata.platform') ?? '',
    session: pick(log, 'session_id', 'metadata.session_id', 'session') ?? '',
    tags: Array.isArray(tags) ? tags : String(tags).split(',').filter(Boolean),
    notes: pick(log, 'notes', 'metadata.notes') ?? '',
    unit: pick(log, 'unit', 'metadata.unit') ?? '',
    source_format: pick(log, 'source_format', 'metadata.source_format') ?? '',
    uploaded_at: pick(log, 'uploaded_at') ?? '',
    sample_count: pick(log, 'sample_count'),
    byte_size: pick(log, 'byte_size'),
    channels: pick(log, 'channels') ?? [],
    content_hash: pick(log, 'content_hash') ?? '',
    status: pick(log, 'analysis_status', 'status', 'analysis.state', 'job.state') ?? '',
  };
}

// A page of logs: {items: logView[], total}.
export function logPage(raw) {
  const rows = pick(raw, 'items', 'logs', 'rows', 'data') ?? (Array.isArray(raw) ? raw : []);
  return { items: rows.map(logView), total: pick(raw, 'total') ?? rows.length };
}

// A job: {id, kind, state, progress: {done, total, failed}, error}.
export function jobView(raw) {
  const job = pick(raw, 'job') ?? raw;
  return {
    id: pick(job, 'id'),
    kind: pick(job, 'kind') ?? '',
    state: pick(job, 'state', 'status') ?? '',
    log_id: pick(job, 'log_id'),
    progress: {
      done: pick(job, 'progress.done', 'done') ?? 0,
      total: pick(job, 'progress.total', 'total') ?? 0,
      failed: pick(job, 'progress.failed', 'failed') ?? 0,
    },
    error: pick(job, 'error') ?? '',
    created_at: pick(job, 'created_at') ?? '',
    finished_at: pick(job, 'finished_at') ?? '',
    attempts: pick(job, 'attempts'),
  };
}

export const isTerminal = (state) => state === 'succeeded' || state === 'failed';

// The parts of an analysis result the pages draw. Angles: phi in rad, headings in deg.
export function analysisView(raw) {
  const a = pick(raw, 'analysis', 'result') ?? raw;
  const ellipse = pick(a, 'ellipse', 'fit.ellipse') ?? {};
  const sigma = pick(a, 'ellipse.sigma', 'ellipse.uncertainty', 'fit.sigma', 'sigma', 'uncertainty') ?? {};
  const center = pick(ellipse, 'center') ?? {};
  const cx = Array.isArray(center) ? center[0] : pick(ellipse, 'cx', 'center.x');
  const cy = Array.isArray(center) ? center[1] : pick(ellipse, 'cy', 'center.y');
  const coeffRaw = pick(a, 'deviation.coefficients', 'coefficients', 'smith', 'deviation.smith') ?? {};
  const card = pick(a, 'deviation.card', 'card', 'deviation_card') ?? [];
  const coverage = pick(a, 'coverage', 'fit.coverage', 'ellipse.coverage') ?? {};
  const warnings = pick(a, 'warnings') ?? [];
  return {
    version: pick(a, 'analysis_version', 'version') ?? '',
    unit: pick(a, 'unit') ?? '',
    ellipse: {
      cx, cy,
      rx: pick(ellipse, 'rx', 'semi_major'),
      ry: pick(ellipse, 'ry', 'semi_minor'),
      phi: pick(ellipse, 'phi', 'angle'),
    },
    sigma: {
      cx: pick(sigma, 'cx'), cy: pick(sigma, 'cy'), rx: pick(sigma, 'rx'),
      ry: pick(sigma, 'ry'), phi: pick(sigma, 'phi'),
    },
    quality: {
      rms: pick(a, 'fit.rms_residual', 'rms_residual', 'ellipse.rms_residual'),
      rms_pct: pick(a, 'fit.rms_residual_pct', 'rms_residual_pct', 'ellipse.rms_residual_pct'),
      axis_ratio: pick(a, 'fit.axis_ratio', 'axis_ratio', 'ellipse.axis_ratio'),
      phi_determined: pick(a, 'fit.phi_determined', 'phi_determined', 'ellipse.phi_determined'),
      points: pick(a, 'fit.point_count', 'point_count', 'ellipse.point_count'),
    },
    coverage: {
      sectors: pick(coverage, 'samples_per_sector', 'sectors') ?? [],
      occupied: pick(coverage, 'occupied_sectors'),
      gap: pick(coverage, 'largest_gap_deg'),
      full: pick(coverage, 'full_turn'),
    },
    coefficients: Array.isArray(coeffRaw)
      ? { A: coeffRaw[0], B: coeffRaw[1], C: coeffRaw[2], D: coeffRaw[3], E: coeffRaw[4] }
      : { A: pick(coeffRaw, 'A', 'a'), B: pick(coeffRaw, 'B', 'b'), C: pick(coeffRaw, 'C', 'c'),
          D: pick(coeffRaw, 'D', 'd'), E: pick(coeffRaw, 'E', 'e') },
    card: card.map((row) => ({
      heading: pick(row, 'heading', 'heading_deg', 'compass_heading') ?? row[0],
      deviation: pick(row, 'deviation', 'deviation_deg', 'correction') ?? row[1],
    })),
    stats: pick(a, 'deviation.stats', 'deviation_stats', 'stats', 'compensation.stats') ?? {},
    compensation: pick(a, 'compensation') ?? {},
    reference: pick(a, 'reference.source', 'reference_source', 'reference') ?? '',
    warnings: warnings.map((w) => (typeof w === 'string' ? { code: '', message: w } : { code: pick(w, 'code') ?? '', message: pick(w, 'message', 'detail') ?? JSON.stringify(w) })),
    raw: a,
  };
}

// Decimated samples from GET /logs/{id}/samples as columns {t, mx, my, heading_ref, ...}.
export function sampleColumns(raw) {
  const src = pick(raw, 'columns', 'channels', 'samples') ?? raw;
  if (Array.isArray(src)) {
    const out = {};
    for (const row of src) for (const [k, v] of Object.entries(row)) (out[k] ??= []).push(v);
    return out;
  }
  return src ?? {};
}

// A comparison from POST /comparisons: {baseline, rows[{log_id, name, cx..phi, d_*, classification}]}.
export function comparisonView(raw) {
  const c = pick(raw, 'comparison') ?? raw;
  const rows = pick(c, 'rows', 'cases', 'logs', 'items') ?? [];
  const base = pick(c, 'baseline') ?? {};
  const toRow = (r) => {
    const e = pick(r, 'ellipse') ?? r;
    const center = pick(e, 'center');
    const delta = pick(r, 'change', 'changes', 'delta', 'vs_baseline') ?? {};
    return {
      log_id: pick(r, 'log_id', 'id', 'log.id'),
      name: pick(r, 'file_name', 'name', 'log.file_name', 'case_label') ?? '',
      case_label: pick(r, 'case_label', 'log.case_label') ?? '',
      cx: Array.isArray(center) ? center[0] : pick(e, 'cx'),
      cy: Array.isArray(center) ? center[1] : pick(e, 'cy'),
      rx: pick(e, 'rx'), ry: pick(e, 'ry'), phi: pick(e, 'phi'),
      d: {
        cx: pick(delta, 'cx', 'dcx'), cy: pick(delta, 'cy', 'dcy'),
        rx: pick(delta, 'rx', 'drx'), ry: pick(delta, 'ry', 'dry'), phi: pick(delta, 'phi', 'dphi'),
        center: pick(delta, 'center_shift', 'center', 'shift'),
      },
      classification: pick(r, 'classification.kind', 'classification.label', 'classification', 'class', 'disturbance') ?? '',
      explanation: pick(r, 'classification.reason', 'classification.explanation', 'reason', 'explanation') ?? '',
      zero_offset: pick(r, 'zero_offset_deg', 'zero_offset', 'deviation.zero_offset_deg'),
      relative_error: pick(r, 'relative_error_deg', 'relative_error', 'deviation.relative_error_deg'),
    };
  };
  return {
    baseline: Object.keys(base).length ? toRow(base) : null,
    baseline_id: pick(base, 'log_id', 'id') ?? pick(c, 'baseline_id'),
    rows: rows.map(toRow),
    warnings: pick(c, 'warnings') ?? [],
  };
}
