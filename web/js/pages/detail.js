// Log detail page: metadata, the raw and compensated scatter with the fitted
// ellipse, heading error before/after compensation with the A–E curve, the
// deviation card, fit figures with uncertainties, coverage, warnings, downloads.

import { API, get, query, sleep } from '../api.js';
import { isCurrent, setTitle } from '../app.js';
import {
  CASE_COLOURS, chartBox, compensate, drawCoverage, drawHeadingError, drawScatter,
  ellipseOutline, hasCoefficients, heading, smithCurve, wrap180,
} from '../charts.js';
import { el, notice, replace } from '../dom.js';
import { RAD_TO_DEG, bytes, dateTime, num, withSigma } from '../format.js';
import { analysisView, jobView, logView, sampleColumns } from '../models.js';
import { problemView } from './problem.js';

// Points per chart trace: SVG scatter stays fluid up to a few thousand markers,
// and 2,000 points still show every sector of a 100,000-sample swing.
export const CHART_MAX_POINTS = 2000;
const POLL_INTERVAL_MS = 500;

export async function renderDetail(main, id, g) {
  setTitle(`Log ${id}`);
  replace(main, el('h1', { text: `Log #${id}` }), notice('info', 'Loading…'));
  const [logR, samplesR] = await Promise.all([
    get(`/logs/${id}`),
    get(`/logs/${id}/samples${query({ max_points: CHART_MAX_POINTS })}`),
  ]);
  if (!isCurrent(g)) return;
  if (!logR.ok) {
    replace(main, el('h1', { text: `Log #${id}` }), problemView(logR.problem));
    return;
  }
  const log = logView(logR.data);
  setTitle(`${log.name || `Log ${id}`} (#${id})`);
  const analysisBox = el('div', { class: 'analysis', 'aria-live': 'polite' });
  replace(main,
    el('h1', {}, el('span', { class: 'log-title', text: log.name || `Log ${id}` }), el('span', { class: 'muted', text: ` #${id}` })),
    metadataSection(log), downloads(id), analysisBox);

  let analysisR = await get(`/logs/${id}/analysis`);
  while (analysisR.ok && analysisR.status === 202 && isCurrent(g)) {
    const job = jobView(analysisR.data);
    replace(analysisBox, notice('info', `Analysis ${job.state || 'queued'}…`));
    await sleep(POLL_INTERVAL_MS);
    analysisR = await get(`/logs/${id}/analysis`);
  }
  if (!isCurrent(g)) return;
  if (!analysisR.ok) {
    replace(analysisBox, el('h2', { text: 'Analysis' }), problemView(analysisR.problem));
    return;
  }
  const analysis = analysisView(analysisR.data);
  const columns = samplesR.ok ? sampleColumns(samplesR.data) : null;
  renderAnalysis(analysisBox, log, analysis, columns, samplesR.ok ? null : samplesR.problem);
}

function metadataSection(log) {
  const rows = [
    ['File name', log.name], ['Case label', log.case_label], ['Device', log.device],
    ['Platform', log.platform], ['Session', log.session], ['Tags', log.tags.join(', ')],
    ['Notes', log.notes], ['Format', log.source_format], ['Unit', log.unit],
    ['Samples', log.sample_count ?? ''], ['Channels', log.channels.join(', ')],
    ['Size', bytes(log.byte_size)], ['Uploaded', dateTime(log.uploaded_at)], ['SHA-256', log.content_hash],
  ];
  return el('section', { 'aria-labelledby': 'meta-h' }, el('h2', { id: 'meta-h', text: 'Metadata' }),
    el('dl', { class: 'meta' }, rows.filter(([, v]) => v !== '' && v !== undefined).flatMap(([k, v]) => [el('dt', { text: k }), el('dd', { text: v })])));
}

function downloads(id) {
  return el('section', { 'aria-labelledby': 'dl-h' }, el('h2', { id: 'dl-h', text: 'Downloads' }),
    el('ul', { class: 'downloads' },
      el('li', {}, el('a', { href: `${API}/logs/${id}/raw`, download: '', text: 'Original file' })),
      el('li', {}, el('a', { href: `${API}/logs/${id}/samples?format=csv`, download: `log-${id}-samples.csv`, text: 'Samples (CSV)' })),
      el('li', {}, el('a', { href: `${API}/logs/${id}/analysis`, download: `log-${id}-analysis.json`, text: 'Analysis result (JSON)' }))));
}

function renderAnalysis(box, log, a, columns, samplesProblem) {
  const unit = a.unit || log.unit;
  const e = a.ellipse;
  const scatter = chartBox('Raw and compensated horizontal field with the fitted ellipse', 'scatter');
  const errorChart = chartBox('Heading error against heading before and after compensation', 'heading-error');
  const coverageChart = chartBox('Samples per 10 degree sector around the fitted centre', 'coverage');
  replace(box,
    el('h2', { text: 'Analysis' }),
    warningsSection(a),
    el('div', { class: 'grid2' },
      el('section', { 'aria-labelledby': 'fit-h' }, el('h3', { id: 'fit-h', text: 'Fitted ellipse' }), fitTable(a, unit)),
      el('section', { 'aria-labelledby': 'dev-h' }, el('h3', { id: 'dev-h', text: 'Deviation' }), deviationSummary(a))),
    el('section', { 'aria-labelledby': 'sc-h' }, el('h3', { id: 'sc-h', text: 'Horizontal field (mx–my, equal scale)' }),
      samplesProblem ? problemView(samplesProblem) : scatter),
    el('section', { 'aria-labelledby': 'he-h' }, el('h3', { id: 'he-h', text: 'Heading error' }), errorChart),
    el('div', { class: 'grid2' },
      el('section', { 'aria-labelledby': 'card-h' }, el('h3', { id: 'card-h', text: 'Deviation card' }), cardTable(a)),
      el('section', { 'aria-labelledby': 'cov-h' }, el('h3', { id: 'cov-h', text: 'Coverage' }), coverageSummary(a), coverageChart)));

  const haveEllipse = [e.cx, e.cy, e.rx, e.ry].every(Number.isFinite);
  if (columns && Array.isArray(columns.mx) && haveEllipse) drawFieldChart(scatter, columns, a, unit);
  drawErrorChart(errorChart, columns, a);
  if (a.coverage.sectors.length) drawCoverage(coverageChart, a.coverage.sectors);
  else coverageChart.replaceWith(notice('info', 'No coverage sectors in the result.'));
}

function warningsSection(a) {
  if (!a.warnings.length) return el('p', { class: 'ok', text: 'No warnings.' });
  return el('section', { class: 'warnings', 'aria-labelledby': 'warn-h' },
    el('h3', { id: 'warn-h', text: `Warnings (${a.warnings.length})` }),
    el('ul', {}, a.warnings.map((w) => el('li', {}, w.code ? el('code', { text: w.code }) : null, w.code ? ' ' : null, w.message))));
}

function fitTable(a, unit) {
  const e = a.ellipse, s = a.sigma, q = a.quality;
  const u = unit ? ` (${unit})` : '';
  const rows = [
    [`Centre Cx${u}`, withSigma(e.cx, s.cx), 'cx'],
    [`Centre Cy${u}`, withSigma(e.cy, s.cy), 'cy'],
    [`Semi-major Rx${u}`, withSigma(e.rx, s.rx), 'rx'],
    [`Semi-minor Ry${u}`, withSigma(e.ry, s.ry), 'ry'],
    ['Rotation φ (rad)', withSigma(e.phi, s.phi, 3), 'phi'],
    ['Rotation φ (deg)', withSigma(e.phi === undefined ? undefined : e.phi * RAD_TO_DEG, s.phi === undefined ? undefined : s.phi * RAD_TO_DEG, 1), 'phi-deg'],
    ['φ determined', q.phi_determined === undefined ? '–' : (q.phi_determined ? 'yes' : 'no (near circle)'), 'phi-determined'],
    ['Axis ratio Rx/Ry', num(q.axis_ratio, 4), 'axis-ratio'],
    [`RMS residual${u}`, q.rms_pct === undefined ? num(q.rms) : `${num(q.rms, 2)} (${num(q.rms_pct, 3)} %)`, 'rms'],
    ['Points fitted', q.points ?? '–', 'points'],
  ];
  return el('table', { class: 'figures', 'data-testid': 'fit-figures' },
    el('tbody', {}, rows.map(([k, v, key]) => el('tr', { dataset: { field: key } }, el('th', { scope: 'row', text: k }), el('td', { class: 'num', text: v })))));
}

function deviationSummary(a) {
  const k = a.coefficients;
  const rows = [];
  if (hasCoefficients(k)) {
    for (const key of ['A', 'B', 'C', 'D', 'E']) rows.push([`${key} (deg)`, num(k[key], 2), key]);
  }
  for (const [key, value] of Object.entries(a.stats ?? {})) {
    if (typeof value === 'number') rows.push([key.replaceAll('_', ' '), num(value, 2), key]);
    else if (typeof value === 'string' || typeof value === 'boolean') rows.push([key.replaceAll('_', ' '), String(value), key]);
  }
  if (a.reference && typeof a.reference === 'string') rows.push(['reference heading', a.reference, 'reference']);
  if (!rows.length) return notice('info', 'No deviation figures in the result.');
  return el('table', { class: 'figures', 'data-testid': 'deviation-figures' },
    el('tbody', {}, rows.map(([name, v, key]) => el('tr', { dataset: { field: key } }, el('th', { scope: 'row', text: name }), el('td', { class: 'num', text: v })))));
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

function drawFieldChart(node, cols, a, unit) {
  const e = a.ellipse;
  const phi = e.phi ?? 0;
  const outline = ellipseOutline({ ...e, phi });
  const comp = cols.mx_comp && cols.my_comp ? { x: cols.mx_comp, y: cols.my_comp } : compensate(cols.mx, cols.my, { ...e, phi });
  const circle = ellipseOutline({ cx: 0, cy: 0, rx: e.rx, ry: e.rx, phi: 0 });
  const axis = (len, angle) => ({ x: [e.cx - len * Math.cos(angle), e.cx + len * Math.cos(angle)], y: [e.cy - len * Math.sin(angle), e.cy + len * Math.sin(angle)] });
  const major = axis(e.rx, phi), minor = axis(e.ry, phi + Math.PI / 2);
  const traces = [
    { type: 'scatter', mode: 'markers', name: 'raw samples', x: cols.mx, y: cols.my, marker: { size: 4, color: CASE_COLOURS[0], opacity: 0.6 } },
    { type: 'scatter', mode: 'lines', name: 'fitted ellipse', x: outline.x, y: outline.y, line: { color: CASE_COLOURS[1], width: 2 } },
    { type: 'scatter', mode: 'lines', name: 'major axis (Rx)', x: major.x, y: major.y, line: { color: CASE_COLOURS[1], dash: 'dash', width: 1 } },
    { type: 'scatter', mode: 'lines', name: 'minor axis (Ry)', x: minor.x, y: minor.y, line: { color: CASE_COLOURS[1], dash: 'dot', width: 1 } },
    { type: 'scatter', mode: 'markers', name: 'centre', x: [e.cx], y: [e.cy], marker: { size: 10, symbol: 'x', color: CASE_COLOURS[1] } },
    { type: 'scatter', mode: 'markers', name: 'compensated', x: comp.x, y: comp.y, marker: { size: 4, color: CASE_COLOURS[2], opacity: 0.6 } },
    { type: 'scatter', mode: 'lines', name: 'compensated circle', x: circle.x, y: circle.y, line: { color: CASE_COLOURS[3], width: 1.5 } },
  ];
  drawScatter(node, traces, { title: 'mx–my', unit });
}

// Per-sample heading error needs a reference heading; without one only the A–E curve is drawn.
function drawErrorChart(node, cols, a) {
  const e = a.ellipse;
  const traces = [];
  const ref = cols?.heading_ref;
  if (Array.isArray(ref) && ref.length && Array.isArray(cols.mx) && [e.cx, e.rx, e.ry].every(Number.isFinite)) {
    const comp = compensate(cols.mx, cols.my, { ...e, phi: e.phi ?? 0 });
    const before = { x: [], y: [] }, after = { x: [], y: [] };
    for (let i = 0; i < ref.length; i++) {
      if (!Number.isFinite(ref[i])) continue;
      const hb = heading(cols.mx[i], cols.my[i]);
      const ha = heading(comp.x[i], comp.y[i]);
      before.x.push(hb); before.y.push(wrap180(ref[i] - hb));
      after.x.push(ha); after.y.push(wrap180(ref[i] - ha));
    }
    traces.push({ type: 'scatter', mode: 'markers', name: 'before compensation', x: before.x, y: before.y, marker: { size: 3, color: CASE_COLOURS[1], opacity: 0.5 } });
    traces.push({ type: 'scatter', mode: 'markers', name: 'after compensation', x: after.x, y: after.y, marker: { size: 3, color: CASE_COLOURS[0], opacity: 0.6 } });
  }
  if (hasCoefficients(a.coefficients)) {
    const curve = smithCurve(a.coefficients);
    traces.push({ type: 'scatter', mode: 'lines', name: 'A–E fit', x: curve.x, y: curve.y, line: { color: '#000', width: 2 } });
  }
  if (!traces.length) {
    node.replaceWith(notice('info', 'This log has no reference heading and the result has no A–E coefficients: no heading error to draw.'));
    return;
  }
  drawHeadingError(node, traces, { title: 'reference − compass heading' });
}

