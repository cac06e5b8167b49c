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
  ['device_id', 'Device', 'text'],
  ['platform', 'Platform', 'text'],
  ['case_label', 'Case label', 'text'],
  ['session_id', 'Session', 'text'],
  ['tag', 'Tag', 'text'],
  ['from', 'Uploaded from', 'date'],
  ['to', 'Uploaded before', 'date'],
  // The outcome the list shows per row (the server's status filter).
  ['status', 'Analysis status', 'select', [['', 'Any'], ['ok', 'analysed'], ['refused', 'refused'], ['failed', 'failed (error)'],
    ['queued', 'queued'], ['running', 'running'], ['succeeded', 'done, older analysis version'], ['none', 'not analysed']]],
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
    status: pick(raw, 'latest_job.state', 'job.state') ?? pick(log, 'analysis_status') ?? '',
    // The list's outcome of the analysis (GET /logs items): {status, rms_after, warnings, error}.
    outcome: pick(log, 'analysis') ? {
      status: pick(log, 'analysis.status') ?? '',
      rms_after: pick(log, 'analysis.heading_rms_after_deg'),
      warnings: pick(log, 'analysis.warnings'),
      error: pick(log, 'analysis.error') ?? '',
    } : null,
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
      // Logs of a batch deleted before it reached them: neither done nor failed.
      skipped: pick(job, 'progress.skipped', 'skipped') ?? 0,
    },
    error: pick(job, 'error') ?? '',
    created_at: pick(job, 'created_at') ?? '',
    finished_at: pick(job, 'finished_at') ?? '',
    attempts: pick(job, 'attempts'),
  };
}

export const isTerminal = (state) => state === 'succeeded' || state === 'failed';

// A–E coefficients {A..E} from the result's {a, b, c, d, e, residual_rms_deg}, or null.
function smith(raw) {
  if (!raw || typeof raw !== 'object') return null;
  const k = { A: raw.a ?? raw.A, B: raw.b ?? raw.B, C: raw.c ?? raw.C, D: raw.d ?? raw.D, E: raw.e ?? raw.E };
  return ['A', 'B', 'C', 'D', 'E'].every((key) => Number.isFinite(k[key])) ? { ...k, residual: raw.residual_rms_deg } : null;
}

// One deviation report {stats, coefficients, card[], after_smith} of the result.
function report(raw) {
  return {
    stats: pick(raw, 'stats') ?? null,
    coefficients: smith(pick(raw, 'coefficients')),
    card: (pick(raw, 'card') ?? []).map((row) => ({ heading: row.heading_deg, deviation: row.deviation_deg })),
    after_smith: pick(raw, 'after_smith') ?? null,
  };
}

// The parts of an analysis result (GET /logs/{id}/analysis, status "ok") the pages
// draw. phi in rad, headings and deviations in degrees, field values in `unit`.
export function analysisView(raw) {
  const a = raw ?? {};
  const ellipse = pick(a, 'ellipse') ?? {};
  const sigma = pick(ellipse, 'sigma') ?? {};
  const coverage = pick(a, 'coverage') ?? {};
  const series = pick(a, 'series') ?? {};
  // A stale result of analysis version 1 kept the compensated report at the top of deviation.
  const after = report(pick(a, 'deviation.after') ?? pick(a, 'deviation'));
  const before = report(pick(a, 'deviation.before'));
  return {
    version: pick(a, 'analysis_version') ?? '',
    unit: pick(a, 'unit') ?? '',
    axes: pick(a, 'axes') ?? '',
    sample_count: pick(a, 'sample_count'),
    ellipse: { cx: ellipse.cx, cy: ellipse.cy, rx: ellipse.rx, ry: ellipse.ry, phi: pick(ellipse, 'phi_rad', 'phi') },
    sigma: { cx: sigma.cx, cy: sigma.cy, rx: sigma.rx, ry: sigma.ry, phi: pick(sigma, 'phi_rad', 'phi') },
    quality: {
      rms: pick(a, 'fit.rms_residual'),
      rms_pct: pick(a, 'fit.rms_residual_pct'),
      axis_ratio: pick(a, 'fit.axis_ratio'),
      phi_determined: pick(a, 'fit.phi_determined'),
      points: pick(a, 'fit.point_count'),
      outliers: pick(a, 'fit.outlier_count'),
    },
    coverage: {
      sectors: pick(coverage, 'samples_per_sector') ?? [],
      width: pick(coverage, 'sector_width_deg') ?? 10,
      occupied: pick(coverage, 'occupied_sectors'),
      gap: pick(coverage, 'largest_gap_deg'),
      full: pick(coverage, 'full_turn'),
    },
    reference: pick(a, 'reference') ?? {},
    after, before,
    coefficients: after.coefficients,
    card: after.card,
    series: {
      raw: pick(series, 'raw') ?? { x: [], y: [] },
      compensated: pick(series, 'compensated') ?? { x: [], y: [] },
      raw_heading: pick(series, 'raw_heading_deg') ?? [],
      compensated_heading: pick(series, 'compensated_heading_deg') ?? [],
      deviation_raw: pick(series, 'deviation_raw_deg') ?? [],
      deviation_compensated: pick(series, 'deviation_compensated_deg') ?? [],
      // Per drawn sample: true when the robust fit gave it zero weight.
      outlier: pick(series, 'outlier') ?? [],
    },
    warnings: (pick(a, 'warnings') ?? []).map((w) => (typeof w === 'string' ? { code: '', message: w } : { code: w.code ?? '', message: w.message ?? '' })),
    models: pick(a, 'model_comparison') ?? null,
    horizontal: pick(a, 'horizontal') ?? null,
  };
}

// A comparison from POST /comparisons: {baseline_id, baseline, rows[]}, each row
// {log_id, name, cx, cy, rx, ry, phi, phi_determined, phi_reason, d{cx, cy, rx, ry, phi,
// center}, classification, explanation, zero_offset, relative_error}, and refused[].
export function comparisonView(raw) {
  const c = pick(raw, 'comparison') ?? raw;
  const rows = pick(c, 'cases', 'rows', 'logs', 'items') ?? [];
  const base = pick(c, 'baseline') ?? null;
  const toRow = (r) => {
    const e = pick(r, 'row.ellipse', 'ellipse') ?? r;
    const center = pick(e, 'center');
    const change = pick(r, 'change', 'changes', 'delta') ?? {};
    const dev = pick(r, 'against_baseline', 'deviation') ?? {};
    return {
      log_id: pick(r, 'log_id', 'row.log_id', 'id', 'log.id'),
      name: pick(r, 'file_name', 'log.file_name', 'row.name', 'name') ?? '',
      case_label: pick(r, 'case_label', 'log.case_label') ?? '',
      cx: Array.isArray(center) ? center[0] : pick(e, 'cx'),
      cy: Array.isArray(center) ? center[1] : pick(e, 'cy'),
      rx: pick(e, 'rx'), ry: pick(e, 'ry'), phi: pick(e, 'phi_rad'),
      // false for a near-circular fit: phi (and a change of phi) means nothing.
      phi_determined: pick(e, 'phi_determined'),
      phi_reason: pick(e, 'phi_undetermined_reason') ?? '',
      d: {
        cx: pick(change, 'dcx', 'cx'), cy: pick(change, 'dcy', 'cy'),
        rx: pick(change, 'drx', 'rx'), ry: pick(change, 'dry', 'ry'), phi: pick(change, 'dphi_rad'),
        center: pick(change, 'center_shift'),
      },
      classification: pick(r, 'disturbance', 'classification.kind', 'classification') ?? '',
      explanation: pick(r, 'reason', 'classification.reason') ?? '',
      zero_offset: pick(dev, 'zero_offset_deg'),
      relative_error: pick(dev, 'relative_max_deg'),
    };
  };
  const baseRow = base ? toRow(base) : null;
  if (baseRow) {
    const dev = pick(c, 'baseline_deviation') ?? {};
    baseRow.zero_offset ??= pick(dev, 'zero_offset_deg');
    baseRow.relative_error ??= pick(dev, 'relative_max_deg');
    baseRow.log_id ??= pick(c, 'baseline_id', 'baseline_log_id');
  }
  return {
    baseline: baseRow,
    baseline_id: baseRow?.log_id ?? pick(c, 'baseline_id'),
    rows: rows.map(toRow),
    // Logs whose analysis refused their data: {log_id, kind, message}.
    refused: (pick(c, 'refused') ?? []).map((r) => ({ log_id: r.log_id, kind: r.kind ?? '', message: r.message ?? '' })),
    warnings: pick(c, 'warnings') ?? [],
  };
}
