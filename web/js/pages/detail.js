// Log detail page: metadata, the raw and compensated scatter with the fitted
// ellipse, heading error before/after compensation with the A–E curve, the
// deviation card, fit figures with uncertainties, coverage, warnings, downloads.

import { API, get, patch, sleep } from '../api.js';
import { isCurrent, setTitle } from '../app.js';
import {
  CASE_COLOURS, chartBox, draw3d, drawCoverage, drawHeadingError, drawScatter, ellipseOutline, smithCurve,
} from '../charts.js';
import { el, field, notice, replace } from '../dom.js';
import { RAD_TO_DEG, angle, bytes, dateTime, fieldDigits, num, signed, withSigma } from '../format.js';
import { analysisView, jobView, logView } from '../models.js';
import { problemView } from './problem.js';
import { coverageGaps, ellipsoidSurface } from '../view3d.js';

const POLL_INTERVAL_MS = 500;

export async function renderDetail(main, id, g) {
  setTitle(`Log ${id}`);
  replace(main, el('h1', { text: `Log #${id}` }), notice('info', 'Loading…'));
  const logR = await get(`/logs/${id}`);
  if (!isCurrent(g)) return;
  if (!logR.ok) {
    replace(main, el('h1', { text: `Log #${id}` }), problemView(logR.problem));
    return;
  }
  const log = logView(logR.data);
  setTitle(`${log.name || `Log ${id}`} (#${id})`);
  const analysisBox = el('div', { class: 'analysis', 'aria-live': 'polite' });
  const title = el('span', { class: 'log-title', text: log.name || `Log ${id}` });
  const meta = el('div');
  const showMetadata = (shown) => {
    title.textContent = shown.name || `Log ${id}`;
    replace(meta, metadataSection(shown, () => replace(meta, metadataEditor(shown, showMetadata, () => showMetadata(shown)))));
  };
  showMetadata(log);
  const threeAxisBox = el('div', { class: 'three-axis', 'aria-live': 'polite' });
  replace(main,
    el('h1', {}, title, el('span', { class: 'muted', text: ` #${id}` })),
    meta, downloads(id, log), analysisBox, threeAxisBox);
  // A three-axis log also gets the 3-D view, drawn while the analysis loads.
  if ((log.channels || []).includes('mz')) renderThreeAxis(threeAxisBox, id, log, g);

  let analysisR = await get(`/logs/${id}/analysis?include=series`);
  while (analysisR.ok && analysisR.status === 202 && isCurrent(g)) {
    const job = jobView(analysisR.data);
    replace(analysisBox, notice('info', `Analysis ${job.state || 'queued'}…`));
    await sleep(POLL_INTERVAL_MS);
    analysisR = await get(`/logs/${id}/analysis?include=series`);
  }
  if (!isCurrent(g)) return;
  if (!analysisR.ok) {
    replace(analysisBox, el('h2', { text: 'Analysis' }), problemView(analysisR.problem));
    return;
  }
  renderAnalysis(analysisBox, log, analysisView(analysisR.data));
}

// Samples drawn in the 3-D view: enough to show the shape and the gaps while
// the WebGL scene stays responsive on a phone.
const THREE_AXIS_POINTS = 2000;

// Raw samples, the fitted ellipsoid and the coverage gaps of a three-axis log;
// a refused calibration shows its reason under the samples.
async function renderThreeAxis(box, id, log, g) {
  const [samplesR, calR] = await Promise.all([
    get(`/logs/${id}/samples?max_points=${THREE_AXIS_POINTS}`), get(`/logs/${id}/calibration`)]);
  if (!isCurrent(g) || !samplesR.ok) return;
  const c = samplesR.data.channels || {};
  const unit = samplesR.data.unit || log.unit;
  const chart = chartBox('Three-axis samples with the fitted ellipsoid and the directions not yet visited', 'samples-3d');
  const caption = el('p', { 'data-testid': 'coverage-3d' });
  replace(box, el('h2', { text: 'Three-axis view' }), chart, caption);
  const traces = [{ type: 'scatter3d', mode: 'markers', name: 'raw samples', x: c.mx, y: c.my, z: c.mz,
    marker: { size: 2, color: CASE_COLOURS[0], opacity: 0.7 } }];
  if (calR.ok) {
    const cal = calR.data.calibration, coverage = calR.data.coverage;
    const surface = ellipsoidSurface(cal);
    if (surface) {
      traces.push({ type: 'surface', name: `fitted ellipsoid (${calR.data.chosen})`, ...surface, opacity: 0.25,
        showscale: false, showlegend: true, colorscale: [[0, CASE_COLOURS[2]], [1, CASE_COLOURS[2]]], hoverinfo: 'skip' });
    }
    const gaps = coverageGaps(cal, coverage);
    if (gaps.x.length) {
      traces.push({ type: 'scatter3d', mode: 'markers', name: 'not visited', ...gaps,
        marker: { size: 5, symbol: 'diamond', color: CASE_COLOURS[1] } });
    }
    const missing = coverage.missing_directions || [];
    caption.textContent = `${coverage.occupied_cells} of ${coverage.cell_count} equal-area direction cells hold samples` +
      (gaps.x.length ? ` (${gaps.x.length} not visited, marked on the ellipsoid)` : '') +
      (missing.length ? `; still to visit: ${missing.join(', ')}.` : '; every axis direction was visited.');
  } else {
    caption.textContent = `No ellipsoid fitted: ${calR.problem?.detail ?? 'the calibration was refused'}`;
  }
  await draw3d(chart, traces, { title: `mx–my–mz (${(c.mx || []).length} samples)`, unit });
}

function metadataSection(log, onEdit) {
  const rows = [
    ['File name', log.name], ['Case label', log.case_label], ['Device', log.device],
    ['Platform', log.platform], ['Session', log.session], ['Tags', log.tags.join(', ')],
    ['Notes', log.notes], ['Format', log.source_format], ['Unit', log.unit],
    ['Samples', log.sample_count ?? ''], ['Channels', log.channels.join(', ')],
    ['Size', bytes(log.byte_size)], ['Uploaded', dateTime(log.uploaded_at)], ['SHA-256', log.content_hash],
    ['Latest job', log.status],
  ];
  return el('section', { 'aria-labelledby': 'meta-h' }, el('h2', { id: 'meta-h', text: 'Metadata' }),
    el('dl', { class: 'meta' }, rows.filter(([, v]) => v !== '' && v !== undefined).flatMap(([k, v]) => [el('dt', { text: k }), el('dd', { text: v })])),
    el('div', { class: 'actions' }, el('button', { type: 'button', class: 'secondary', text: 'Edit metadata', onclick: onEdit })));
}

// The editable metadata: PATCH /logs/{id} field name, label, and the log view's key.
const EDITABLE_FIELDS = [
  ['file_name', 'File name', 'name'], ['case_label', 'Case label', 'case_label'], ['device_id', 'Device', 'device'],
  ['platform', 'Platform', 'platform'], ['session_id', 'Session', 'session'], ['tags', 'Tags (comma separated)', 'tags'],
  ['unit', 'Unit', 'unit'], ['notes', 'Notes', 'notes'],
];

// A form over the metadata that sends only the changed fields; the server's
// refusal is shown in the form and the stored log stays as it was.
function metadataEditor(log, onSaved, onCancel) {
  const inputs = {};
  const form = el('form', { class: 'metadata-editor', 'aria-label': 'Edit metadata' });
  for (const [name, label, key] of EDITABLE_FIELDS) {
    const value = key === 'tags' ? log.tags.join(', ') : log[key];
    const f = field(label, name, { type: name === 'notes' ? 'textarea' : 'text', value });
    inputs[name] = { input: f.input, before: value };
    form.append(f.wrapper);
  }
  const status = el('div', { 'aria-live': 'polite' });
  const save = el('button', { type: 'submit', text: 'Save metadata' });
  form.append(el('div', { class: 'actions' }, save, el('button', { type: 'button', class: 'secondary', text: 'Cancel', onclick: onCancel })), status);
  form.addEventListener('submit', async (event) => {
    event.preventDefault();
    const body = {};
    for (const [name, { input, before }] of Object.entries(inputs)) {
      const value = input.value.trim();
      if (value === String(before ?? '').trim()) continue;
      body[name] = name === 'tags' ? value.split(',').map((t) => t.trim()).filter(Boolean) : value;
    }
    if (!Object.keys(body).length) {
      onCancel();
      return;
    }
    save.disabled = true;
    const r = await patch(`/logs/${log.id}`, body);
    save.disabled = false;
    if (!r.ok) {
      replace(status, problemView(r.problem));
      return;
    }
    onSaved(logView(r.data));
  });
  return el('section', { 'aria-labelledby': 'meta-edit-h' }, el('h2', { id: 'meta-edit-h', text: 'Edit metadata' }), form);
}

function downloads(id, log) {
  const links = [
    el('li', {}, el('a', { href: `${API}/logs/${id}/raw`, download: '', text: 'Original file' })),
    el('li', {}, el('a', { href: `${API}/logs/${id}/samples?format=csv`, download: `log-${id}-samples.csv`, text: 'Samples (CSV)' })),
    el('li', {}, el('a', { href: `${API}/logs/${id}/analysis?include=series`, download: `log-${id}-analysis.json`, text: 'Analysis result (JSON)' })),
    el('li', {}, el('a', { href: `/logs/${id}/report`, 'data-link': true, text: 'Deviation card and adjustment report (print)' })),
  ];
  // A three-axis log can also be calibrated for an autopilot (ellipsoid fit).
  if ((log.channels || []).includes('mz')) {
    for (const [format, label] of [['json', 'Calibration (JSON)'], ['ardupilot', 'ArduPilot parameters'], ['px4', 'PX4 parameters'], ['c-header', 'C header']]) {
      links.push(el('li', {}, el('a', { href: `${API}/logs/${id}/calibration?format=${format}`, text: label })));
    }
  }
  return el('section', { 'aria-labelledby': 'dl-h' }, el('h2', { id: 'dl-h', text: 'Downloads' }),
    el('ul', { class: 'downloads' }, links));
}

function renderAnalysis(box, log, a) {
  const unit = a.unit || log.unit;
  const e = a.ellipse;
  const scatter = chartBox('Raw and compensated horizontal field with the fitted ellipse', 'scatter');
  const errorChart = chartBox('Heading error against heading before and after compensation', 'heading-error');
  const coverageChart = chartBox('Samples per 10 degree sector around the fitted centre', 'coverage');
  replace(box,
    el('h2', { text: 'Analysis' }),
    warningsSection(a),
    modelsSection(a),
    el('div', { class: 'grid2' },
      el('section', { 'aria-labelledby': 'fit-h' }, el('h3', { id: 'fit-h', text: 'Fitted ellipse' }), fitTable(a, unit)),
      el('section', { 'aria-labelledby': 'dev-h' }, el('h3', { id: 'dev-h', text: 'Deviation' }), deviationSummary(a))),
    el('div', { class: 'grid2' },
      el('section', { 'aria-labelledby': 'sc-h' }, el('h3', { id: 'sc-h', text: 'Horizontal field (mx–my, equal scale)' }), scatter),
      el('section', { 'aria-labelledby': 'he-h' }, el('h3', { id: 'he-h', text: 'Heading error' }), errorChart)),
    el('div', { class: 'grid2' },
      el('section', { 'aria-labelledby': 'card-h' }, el('h3', { id: 'card-h', text: 'Deviation card' }), cardTable(a)),
      el('section', { 'aria-labelledby': 'cov-h' }, el('h3', { id: 'cov-h', text: 'Coverage' }), coverageSummary(a), coverageChart)));

  const haveEllipse = [e.cx, e.cy, e.rx, e.ry].every(Number.isFinite);
  if (haveEllipse) drawFieldChart(scatter, a, unit);
  drawErrorChart(errorChart, a);
  if (a.coverage.sectors.length) drawCoverage(coverageChart, a.coverage.sectors);
  else coverageChart.replaceWith(notice('info', 'No coverage sectors in the result.'));
}

// Which heading model to use for this log, scored against its reference column.
function modelsSection(a) {
  const m = a.models;
  const source = a.horizontal && a.horizontal.source === 'tilt_compensated'
    ? el('p', { class: 'muted', text: `Horizontal field tilt-compensated (attitude from ${a.horizontal.attitude}).` })
    : null;
  if (!m) return source;
  if (!m.available) {
    return el('section', { 'aria-labelledby': 'models-h' }, el('h3', { id: 'models-h', text: 'Model comparison' }), source,
      el('p', { class: 'muted', text: `Not compared: ${m.reason}` }));
  }
  return el('section', { 'aria-labelledby': 'models-h', 'data-testid': 'model-comparison' },
    el('h3', { id: 'models-h', text: 'Model comparison' }), source,
    el('div', { class: 'table-box' }, el('table', { class: 'data' },
      el('thead', {}, el('tr', {}, ['Model', 'RMS (deg)', 'Max (deg)', 'Zero offset (deg)', 'Note'].map((t) => el('th', { scope: 'col', text: t })))),
      el('tbody', {}, m.scores.map((s) => el('tr', { dataset: { model: s.model } },
        el('th', { scope: 'row', text: s.model + (s.model === m.recommended ? ' (recommended)' : '') }),
        el('td', { class: 'num', text: s.available ? num(s.rms_deg, 2) : '–' }),
        el('td', { class: 'num', text: s.available ? num(s.max_abs_deg, 2) : '–' }),
        el('td', { class: 'num', text: s.available ? signed(s.zero_offset_deg, 2) : '–' }),
        el('td', { text: s.available ? '' : s.reason })))))),
    el('p', { text: m.recommendation }));
}

function warningsSection(a) {
  if (!a.warnings.length) return el('p', { class: 'ok', text: 'No warnings.' });
  return el('section', { class: 'warnings', 'aria-labelledby': 'warn-h' },
    el('h3', { id: 'warn-h', text: `Warnings (${a.warnings.length})` }),
    // The message alone, in plain text; the code stays as data for scripts.
    el('ul', {}, a.warnings.map((w) => el('li', { dataset: { code: w.code }, text: w.message }))));
}

function fitTable(a, unit) {
  const e = a.ellipse, s = a.sigma, q = a.quality;
  const u = unit ? ` (${unit})` : '';
  // Field figures with digits for the field's size: a gauss-scale log is not "0.0 ± 0.0".
  const fd = fieldDigits(e.rx);
  const rows = [
    [`Centre Cx${u}`, withSigma(e.cx, s.cx, fd), 'cx'],
    [`Centre Cy${u}`, withSigma(e.cy, s.cy, fd), 'cy'],
    [`Semi-major Rx${u}`, withSigma(e.rx, s.rx, fd), 'rx'],
    [`Semi-minor Ry${u}`, withSigma(e.ry, s.ry, fd), 'ry'],
    ['Rotation φ (rad)', withSigma(e.phi, s.phi, 3), 'phi'],
    ['Rotation φ (deg)', withSigma(e.phi === undefined ? undefined : e.phi * RAD_TO_DEG, s.phi === undefined ? undefined : s.phi * RAD_TO_DEG, 1), 'phi-deg'],
    ['φ determined', q.phi_determined === undefined ? '–' : (q.phi_determined ? 'yes' : 'no (near circle)'), 'phi-determined'],
    ['Axis ratio Rx/Ry', num(q.axis_ratio, 4), 'axis-ratio'],
    [`RMS residual${u}`, q.rms_pct === undefined ? num(q.rms, fd + 1) : `${num(q.rms, fd + 1)} (${num(q.rms_pct, 3)} %)`, 'rms'],
    ['Points fitted', q.points ?? '–', 'points'],
    ['Outliers (zero weight)', q.outliers ?? '–', 'outliers'],
  ];
  return el('table', { class: 'figures', 'data-testid': 'fit-figures' },
    el('tbody', {}, rows.map(([k, v, key]) => el('tr', { dataset: { field: key } }, el('th', { scope: 'row', text: k }), el('td', { class: 'num', text: v })))));
}

// The paper's figures (zero offset, relative error) and the absolute ones, and the
// A–E terms, for the raw heading and for the compensated heading side by side.
const STAT_ROWS = [
  ['zero_offset_deg', 'Zero offset (deg)'], ['relative_max_deg', 'Relative error, max (deg)'],
  ['relative_rms_deg', 'Relative error, RMS (deg)'], ['absolute_max_deg', 'Absolute error, max (deg)'],
  ['absolute_rms_deg', 'Absolute error, RMS (deg)'],
];

function deviationSummary(a) {
  const b = a.before, c = a.after;
  if (!b.stats && !c.stats) return notice('info', 'No deviation figures in the result.');
  const rows = STAT_ROWS.map(([key, label]) => [label, b.stats?.[key], c.stats?.[key], key]);
  for (const key of ['A', 'B', 'C', 'D', 'E']) rows.push([`${key} (deg)`, b.coefficients?.[key], c.coefficients?.[key], `smith-${key}`]);
  rows.push(['Left after A–E, RMS (deg)', b.after_smith?.relative_rms_deg, c.after_smith?.relative_rms_deg, 'after-smith']);
  const ref = a.reference ?? {};
  return el('div', {},
    el('table', { class: 'data figures-2', 'data-testid': 'deviation-figures' },
      el('thead', {}, el('tr', {}, el('th', { scope: 'col', text: '' }), el('th', { scope: 'col', class: 'num', text: 'raw heading' }), el('th', { scope: 'col', class: 'num', text: 'compensated' }))),
      el('tbody', {}, rows.map(([label, before, after, key]) => el('tr', { dataset: { field: key } },
        el('th', { scope: 'row', text: label }), el('td', { class: 'num', text: num(before, 2) }), el('td', { class: 'num', text: num(after, 2) }))))),
    el('p', { class: 'muted', text: `Reference heading: ${String(ref.source ?? 'unknown').replaceAll('_', ' ')}` +
      `${Number.isFinite(ref.zero_deg) ? `, zero ${angle(ref.zero_deg, 2)}°` : ''}${ref.baseline_zero_applied ? ' (baseline zero)' : ''}; axes ${a.axes || 'x,y'}.` }));
}

function cardTable(a) {
  if (!a.card.length) return notice('info', 'No deviation card in the result.');
  return el('table', { class: 'data card', 'data-testid': 'deviation-card' },
    el('thead', {}, el('tr', {}, el('th', { scope: 'col', text: 'Compass heading (deg)' }), el('th', { scope: 'col', text: 'Deviation (deg)' }))),
    el('tbody', {}, a.card.map((r) => el('tr', {}, el('td', { class: 'num', text: num(r.heading, 0) }), el('td', { class: 'num', text: num(r.deviation, 2) })))));
}

function coverageSummary(a) {
  const c = a.coverage;
  return el('p', { 'data-testid': 'coverage-summary', text:
    `${c.occupied ?? '–'} of ${c.sectors.length || 36} sectors occupied; largest gap ${num(c.gap)}°; ` +
    (c.full === undefined ? '' : c.full ? 'full turn.' : 'not a full turn.') });
}

function drawFieldChart(node, a, unit) {
  const e = a.ellipse;
  const phi = e.phi ?? 0;
  const outline = ellipseOutline({ ...e, phi });
  const radius = e.rx;
  const circle = ellipseOutline({ cx: 0, cy: 0, rx: radius, ry: radius, phi: 0 });
  const axis = (len, angle) => ({ x: [e.cx - len * Math.cos(angle), e.cx + len * Math.cos(angle)], y: [e.cy - len * Math.sin(angle), e.cy + len * Math.sin(angle)] });
  const major = axis(e.rx, phi), minor = axis(e.ry, phi + Math.PI / 2);
  const { raw, compensated } = a.series;
  const kept = splitOutliers(raw, a.series.outlier);
  const traces = [
    { type: 'scatter', mode: 'markers', name: 'raw samples', x: kept.inliers.x, y: kept.inliers.y, marker: { size: 4, color: CASE_COLOURS[0], opacity: 0.6 } },
    { type: 'scatter', mode: 'lines', name: 'fitted ellipse', x: outline.x, y: outline.y, line: { color: CASE_COLOURS[1], width: 2 } },
    { type: 'scatter', mode: 'lines', name: 'major axis (Rx)', x: major.x, y: major.y, line: { color: CASE_COLOURS[1], dash: 'dash', width: 1 } },
    { type: 'scatter', mode: 'lines', name: 'minor axis (Ry)', x: minor.x, y: minor.y, line: { color: CASE_COLOURS[1], dash: 'dot', width: 1 } },
    { type: 'scatter', mode: 'markers', name: 'centre', x: [e.cx], y: [e.cy], marker: { size: 11, symbol: 'x', color: CASE_COLOURS[1] } },
    { type: 'scatter', mode: 'markers', name: 'compensated', x: compensated.x, y: compensated.y, marker: { size: 4, color: CASE_COLOURS[2], opacity: 0.6 } },
    { type: 'scatter', mode: 'lines', name: 'compensated circle', x: circle.x, y: circle.y, line: { color: CASE_COLOURS[3], width: 1.5 } },
  ];
  if (kept.outliers.x.length) {
    traces.push({ type: 'scatter', mode: 'markers', name: `outliers, not fitted (${kept.outliers.x.length} drawn)`, x: kept.outliers.x, y: kept.outliers.y,
      marker: { size: 8, symbol: 'x', color: '#000' } });
  }
  drawScatter(node, traces, { title: `mx–my (${raw.x.length} of ${a.sample_count ?? raw.x.length} samples)`, unit });
}

// The drawn raw samples split by the series' outlier flags (absent flags: all inliers).
function splitOutliers(raw, flags) {
  const inliers = { x: [], y: [] }, outliers = { x: [], y: [] };
  raw.x.forEach((x, i) => {
    const to = flags[i] === true ? outliers : inliers;
    to.x.push(x);
    to.y.push(raw.y[i]);
  });
  return { inliers, outliers };
}

// Heading error (reference − compass) per sample before and after the ellipse map,
// each with its fitted A–E curve.
function drawErrorChart(node, a) {
  const s = a.series;
  const traces = [];
  if (s.raw_heading.length) traces.push({ type: 'scatter', mode: 'markers', name: 'before compensation', x: s.raw_heading, y: s.deviation_raw, marker: { size: 3, color: CASE_COLOURS[1], opacity: 0.5 } });
  if (a.before.coefficients) {
    const c = smithCurve(a.before.coefficients);
    traces.push({ type: 'scatter', mode: 'lines', name: 'A–E fit before', x: c.x, y: c.y, line: { color: CASE_COLOURS[1], width: 2, dash: 'dash' } });
  }
  if (s.compensated_heading.length) traces.push({ type: 'scatter', mode: 'markers', name: 'after compensation', x: s.compensated_heading, y: s.deviation_compensated, marker: { size: 3, color: CASE_COLOURS[0], opacity: 0.6 } });
  if (a.after.coefficients) {
    const c = smithCurve(a.after.coefficients);
    traces.push({ type: 'scatter', mode: 'lines', name: 'A–E fit after', x: c.x, y: c.y, line: { color: '#000', width: 2 } });
  }
  if (!traces.length) {
    node.replaceWith(notice('info', 'The result has no heading series: no heading error to draw.'));
    return;
  }
  drawHeadingError(node, traces, { title: 'reference − compass heading' });
}
