// Compare page: a baseline and several cases → the Table-1-style comparison with
// changes against the baseline and the disturbance classification, overlaid
// scatter plots (one colour per case) and overlaid heading-error curves.

import { get, post, query } from '../api.js';
import { isCurrent, navigate, setTitle } from '../app.js';
import { CASE_COLOURS, chartBox, drawHeadingError, drawScatter, ellipseOutline, smithCurve } from '../charts.js';
import { el, field, notice, replace } from '../dom.js';
import { num, signed } from '../format.js';
import { analysisView, comparisonView, logPage } from '../models.js';
import { problemView } from './problem.js';

// Logs offered in the pickers; larger archives are narrowed on the Logs page.
const PICKER_LIMIT = 500;

function idsFromUrl() {
  const p = new URLSearchParams(location.search);
  const baseline = Number(p.get('baseline')) || null;
  const logs = (p.get('logs') || '').split(',').map((s) => Number(s.trim())).filter((n) => Number.isInteger(n) && n > 0 && n !== baseline);
  return { baseline, logs: [...new Set(logs)] };
}

export async function renderCompare(main, g) {
  setTitle('Compare');
  const { baseline, logs } = idsFromUrl();
  const pickerBox = el('div');
  const resultBox = el('div', { 'aria-live': 'polite' });
  replace(main, el('h1', { text: 'Compare logs' }), pickerBox, resultBox);

  const listR = await get(`/logs${query({ sort: 'id', order: 'asc', limit: PICKER_LIMIT })}`);
  if (!isCurrent(g)) return;
  const names = new Map();
  if (listR.ok) {
    const page = logPage(listR.data);
    for (const log of page.items) names.set(log.id, log);
    replace(pickerBox, picker(page.items, baseline, logs));
  } else {
    replace(pickerBox, problemView(listR.problem));
  }
  if (!baseline || !logs.length) {
    replace(resultBox, notice('info', 'Choose a baseline (e.g. the original-field run) and one or more cases.'));
    return;
  }
  setTitle(`Compare #${baseline} with ${logs.map((id) => `#${id}`).join(', ')}`);
  replace(resultBox, notice('info', 'Comparing…'));
  const cmpR = await post('/comparisons', { baseline, logs });
  if (!isCurrent(g)) return;
  if (!cmpR.ok) {
    replace(resultBox, problemView(cmpR.problem));
    return;
  }
  const cmp = comparisonView(cmpR.data);
  const scatter = chartBox('Overlaid mx–my scatter of every case', 'compare-scatter');
  const errors = chartBox('Overlaid heading error after compensation of every case', 'compare-heading-error');
  replace(resultBox,
    el('h2', { text: 'Fitted ellipses (Table 1 style)' }),
    comparisonTable(cmp, baseline, names),
    cmp.warnings.length ? el('ul', { class: 'warnings' }, cmp.warnings.map((w) => el('li', { text: typeof w === 'string' ? w : (w.message ?? JSON.stringify(w)) }))) : null,
    el('div', { class: 'grid2' },
      el('section', {}, el('h2', { text: 'Horizontal field' }), scatter),
      el('section', {}, el('h2', { text: 'Heading error after compensation' }), errors)));
  await drawOverlays(scatter, errors, [baseline, ...logs], names, g);
}

function picker(items, baseline, logs) {
  const options = items.map((log) => [log.id, `#${log.id} ${log.name}${log.case_label ? ` (${log.case_label})` : ''}`]);
  const base = field('Baseline', 'baseline', { type: 'select', value: baseline ?? '', options: [['', '— choose —'], ...options] });
  const cases = field('Cases (hold Ctrl or Shift to select several)', 'logs', { type: 'select', options, multiple: true, size: Math.min(8, Math.max(3, options.length)) });
  for (const opt of cases.input.options) opt.selected = logs.includes(Number(opt.value));
  const form = el('form', { class: 'filters' }, base.wrapper, cases.wrapper, el('div', { class: 'actions' }, el('button', { type: 'submit', text: 'Compare' })));
  form.addEventListener('submit', (event) => {
    event.preventDefault();
    const chosen = [...cases.input.selectedOptions].map((o) => o.value).filter((v) => v !== base.input.value);
    navigate(`/compare${query({ baseline: base.input.value, logs: chosen.join(',') })}`);
  });
  return form;
}

function comparisonTable(cmp, baselineId, names) {
  const base = cmp.baseline ?? cmp.rows.find((r) => r.log_id === baselineId) ?? null;
  if (base && base.log_id === undefined) base.log_id = baselineId;
  const rows = base ? [base, ...cmp.rows.filter((r) => r !== base && r.log_id !== base.log_id)] : cmp.rows;
  // The server's change when it sends one, else case minus baseline.
  const change = (r, key) => {
    if (r === base) return '';
    const d = r.d[key] ?? (base && Number.isFinite(r[key]) && Number.isFinite(base[key]) ? r[key] - base[key] : undefined);
    return signed(d, key === 'phi' ? 2 : 1);
  };
  const header = ['Log', 'Case', 'Cx', 'Cy', 'Rx', 'Ry', 'φ (rad)', 'ΔCx', 'ΔCy', 'ΔRx', 'ΔRy', 'Δφ', 'Centre shift',
    'Zero offset (°)', 'Relative error (°)', 'Classification'];
  return el('div', { class: 'table-box' }, el('table', { class: 'data compare', 'data-testid': 'comparison' },
    el('thead', {}, el('tr', {}, header.map((h) => el('th', { scope: 'col', text: h })))),
    el('tbody', {}, rows.map((r) => {
      const known = names.get(r.log_id);
      const name = known?.name || r.name || '';
      const shift = r === base ? '' : num(r.d.center ?? (base ? Math.hypot(r.cx - base.cx, r.cy - base.cy) : undefined));
      return el('tr', { dataset: { logId: r.log_id, baseline: r === base ? 'true' : 'false' } },
        el('td', {}, el('a', { href: `/logs/${r.log_id}`, 'data-link': true, text: `#${r.log_id} ${name}` })),
        el('td', { text: known?.case_label || r.case_label || '' }),
        ...['cx', 'cy', 'rx', 'ry'].map((k) => el('td', { class: 'num', text: num(r[k]) })),
        el('td', { class: 'num', text: num(r.phi, 2) }),
        ...['cx', 'cy', 'rx', 'ry', 'phi'].map((k) => el('td', { class: 'num', text: change(r, k) })),
        el('td', { class: 'num', text: shift }),
        el('td', { class: 'num', text: num(r.zero_offset, 2) }),
        el('td', { class: 'num', text: num(r.relative_error, 2) }),
        el('td', { class: 'classification', text: r === base ? 'baseline' : String(r.classification).replaceAll('_', ' ') }));
    }))),
  // The deciding figures, as the server wrote them, below the table to keep it narrow.
  el('ul', { class: 'reasons', 'aria-label': 'Why each case was classified so' },
    rows.filter((r) => r !== base && r.explanation).map((r) => el('li', {},
      el('strong', { text: `#${r.log_id} ${names.get(r.log_id)?.name || r.name || ''}: ` }), r.explanation))));
}

async function drawOverlays(scatterNode, errorNode, ids, names, g) {
  const loaded = await Promise.all(ids.map(async (id) => {
    const a = await get(`/logs/${id}/analysis`);
    return { id, analysis: a.ok && a.status === 200 ? analysisView(a.data) : null };
  }));
  if (!isCurrent(g)) return;
  const scatterTraces = [], errorTraces = [];
  loaded.forEach(({ id, analysis }, i) => {
    if (!analysis) return;
    const colour = CASE_COLOURS[i % CASE_COLOURS.length];
    const known = names.get(id);
    const label = `#${id} ${known?.case_label || known?.name || ''}`.trim();
    const group = String(id);
    const e = analysis.ellipse;
    const s = analysis.series;
    scatterTraces.push({ type: 'scatter', mode: 'markers', name: label, legendgroup: group, x: s.raw.x, y: s.raw.y, marker: { size: 3, color: colour, opacity: 0.45 } });
    if ([e.cx, e.cy, e.rx, e.ry].every(Number.isFinite)) {
      const o = ellipseOutline({ ...e, phi: e.phi ?? 0 });
      scatterTraces.push({ type: 'scatter', mode: 'lines', name: `${label} fit`, legendgroup: group, showlegend: false, x: o.x, y: o.y, line: { color: colour, width: 2 }, hoverinfo: 'skip' });
      scatterTraces.push({ type: 'scatter', mode: 'markers', name: `${label} centre`, legendgroup: group, showlegend: false, x: [e.cx], y: [e.cy], marker: { size: 10, symbol: 'x', color: colour } });
    }
    if (s.compensated_heading.length) {
      errorTraces.push({ type: 'scatter', mode: 'markers', name: label, legendgroup: group, x: s.compensated_heading, y: s.deviation_compensated, marker: { size: 3, color: colour, opacity: 0.4 } });
    }
    if (analysis.after.coefficients) {
      const c = smithCurve(analysis.after.coefficients);
      errorTraces.push({ type: 'scatter', mode: 'lines', name: `${label} A–E`, legendgroup: group, showlegend: false, x: c.x, y: c.y, line: { color: colour, width: 2 } });
    }
  });
  if (scatterTraces.length) drawScatter(scatterNode, scatterTraces, { title: 'mx–my, one colour per case', unit: loaded.find((l) => l.analysis)?.analysis.unit });
  else scatterNode.replaceWith(notice('info', 'No analysed samples to draw.'));
  if (errorTraces.length) drawHeadingError(errorNode, errorTraces, { title: 'reference − compensated heading' });
  else errorNode.replaceWith(notice('info', 'No heading error to draw.'));
}
