// Compare page: a baseline and several cases → the Table-1-style comparison with
// changes against the baseline, the heading error before and after compensation
// and the disturbance classification; overlaid scatter and heading error before
// and after compensation (one colour per case, as the seed paper's figures).
// Logs the analysis refuses are listed apart while the others compare.

import { get, post, query } from '../api.js';
import { isCurrent, navigate, setTitle } from '../app.js';
import { CASE_COLOURS, chartBox, drawHeadingError, drawScatter, ellipseOutline, smithCurve } from '../charts.js';
import { el, field, notice, replace } from '../dom.js';
import { fieldDigits, num, signed } from '../format.js';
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
  const ids = [baseline, ...logs];
  const [cmpR, analyses] = await Promise.all([post('/comparisons', { baseline, logs }), loadAnalyses(ids)]);
  if (!isCurrent(g)) return;
  if (!cmpR.ok) {
    replace(resultBox, problemView(cmpR.problem));
    return;
  }
  const cmp = comparisonView(cmpR.data);
  const refusedIds = new Set(cmp.refused.map((r) => r.log_id));
  // One colour per case, the same in every chart and in the table.
  const colours = new Map(ids.filter((id) => !refusedIds.has(id)).map((id, i) => [id, CASE_COLOURS[i % CASE_COLOURS.length]]));
  const scatter = chartBox('Overlaid mx–my scatter of every case', 'compare-scatter');
  const before = chartBox('Overlaid heading error before compensation of every case', 'compare-heading-error-before');
  const after = chartBox('Overlaid heading error after compensation of every case', 'compare-heading-error');
  replace(resultBox,
    el('h2', { text: 'Fitted ellipses (Table 1 style)' }),
    comparisonTable(cmp, baseline, names, analyses, colours),
    refusedList(cmp.refused, names),
    cmp.warnings.length ? el('ul', { class: 'warnings' }, cmp.warnings.map((w) => el('li', { text: typeof w === 'string' ? w : (w.message ?? JSON.stringify(w)) }))) : null,
    el('section', {}, el('h2', { text: 'Horizontal field' }), scatter),
    el('div', { class: 'grid2' },
      el('section', {}, el('h2', { text: 'Heading error before compensation' }), before),
      el('section', {}, el('h2', { text: 'Heading error after compensation' }), after)));
  drawOverlays(scatter, before, after, ids.filter((id) => colours.has(id)), names, analyses, colours);
}

// The stored result of each log (for the series and the before/after figures); null when none.
async function loadAnalyses(ids) {
  const loaded = await Promise.all(ids.map(async (id) => {
    const a = await get(`/logs/${id}/analysis?include=series`);
    return [id, a.ok && a.status === 200 ? analysisView(a.data) : null];
  }));
  return new Map(loaded);
}

function refusedList(refused, names) {
  if (!refused.length) return null;
  return el('section', { 'data-testid': 'refused' },
    el('h3', { text: `Refused by the analysis, not compared (${refused.length})` }),
    el('ul', { class: 'warnings' }, refused.map((r) => el('li', { dataset: { logId: r.log_id } },
      el('a', { href: `/logs/${r.log_id}`, 'data-link': true, text: `#${r.log_id} ${names.get(r.log_id)?.name ?? ''}`.trim() }),
      `: ${r.message}${r.kind ? ` (${r.kind.replaceAll('_', ' ')})` : ''}`))));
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

// The Table-1 figures: phi and its change are "—" where a fit is near-circular,
// with the analysis' reason below the table.
const UNDETERMINED = '—';

function comparisonTable(cmp, baselineId, names, analyses, colours) {
  const base = cmp.baseline ?? cmp.rows.find((r) => r.log_id === baselineId) ?? null;
  if (base && base.log_id === undefined) base.log_id = baselineId;
  const rows = base ? [base, ...cmp.rows.filter((r) => r !== base && r.log_id !== base.log_id)] : cmp.rows;
  const phiKnown = (r) => r.phi_determined !== false;
  // Field figures with digits for the baseline's field size (Table 1: one decimal).
  const fd = fieldDigits(base?.rx ?? rows[0]?.rx);
  // The server's change when it sends one, else case minus baseline.
  const change = (r, key) => {
    if (r === base) return '';
    if (key === 'phi' && (!phiKnown(r) || (base && !phiKnown(base)))) return UNDETERMINED;
    const d = r.d[key] ?? (base && Number.isFinite(r[key]) && Number.isFinite(base[key]) ? r[key] - base[key] : undefined);
    return signed(d, key === 'phi' ? 2 : fd);
  };
  // Heading error of the log's own result, raw heading and compensated heading.
  const error = (r, which) => analyses.get(r.log_id)?.[which]?.stats?.absolute_rms_deg;
  const header = ['Log', 'Case', 'Cx', 'Cy', 'Rx', 'Ry', 'φ (rad)', 'ΔCx', 'ΔCy', 'ΔRx', 'ΔRy', 'Δφ', 'Centre shift',
    'Error before, RMS (°)', 'Error after, RMS (°)', 'Zero offset (°)', 'Relative error (°)', 'Classification'];
  const undetermined = rows.filter((r) => !phiKnown(r));
  return el('div', {},
    el('div', { class: 'table-box' }, el('table', { class: 'data compare', 'data-testid': 'comparison' },
      el('thead', {}, el('tr', {}, header.map((h) => el('th', { scope: 'col', text: h })))),
      el('tbody', {}, rows.map((r) => {
        const known = names.get(r.log_id);
        const name = known?.name || r.name || '';
        const shift = r === base ? '' : num(r.d.center ?? (base ? Math.hypot(r.cx - base.cx, r.cy - base.cy) : undefined), fd);
        return el('tr', { dataset: { logId: r.log_id, baseline: r === base ? 'true' : 'false' } },
          el('td', {}, el('span', { class: 'swatch', style: `background:${colours.get(r.log_id) ?? 'transparent'}`, 'aria-hidden': 'true' }),
            el('a', { href: `/logs/${r.log_id}`, 'data-link': true, text: `#${r.log_id} ${name}` })),
          el('td', { text: known?.case_label || r.case_label || '' }),
          ...['cx', 'cy', 'rx', 'ry'].map((k) => el('td', { class: 'num', text: num(r[k], fd) })),
          el('td', { class: 'num phi', title: phiKnown(r) ? undefined : r.phi_reason, text: phiKnown(r) ? num(r.phi, 2) : UNDETERMINED }),
          ...['cx', 'cy', 'rx', 'ry', 'phi'].map((k) => el('td', { class: `num d-${k}`, text: change(r, k) })),
          el('td', { class: 'num', text: shift }),
          el('td', { class: 'num error-before', text: num(error(r, 'before'), 2) }),
          el('td', { class: 'num error-after', text: num(error(r, 'after'), 2) }),
          el('td', { class: 'num', text: num(r.zero_offset, 2) }),
          el('td', { class: 'num', text: num(r.relative_error, 2) }),
          el('td', { class: 'classification', text: r === base ? 'baseline' : String(r.classification).replaceAll('_', ' ') }));
      })))),
    el('p', { class: 'muted', text: 'Error before/after: RMS of reference − compass heading of each log, raw and after the ellipse map. ' +
      'Zero offset and relative error: the compensated heading against the baseline\'s zero, as in the seed paper.' }),
    undetermined.length
      ? el('ul', { class: 'reasons', 'data-testid': 'phi-undetermined', 'aria-label': 'Why φ is not determined' },
        undetermined.map((r) => el('li', { dataset: { logId: r.log_id } },
          el('strong', { text: `#${r.log_id} ${names.get(r.log_id)?.name || r.name || ''}: φ ${UNDETERMINED} ` }),
          r.phi_reason || 'near-circular fit: φ is not determined')))
      : null,
    // The deciding figures, as the server wrote them, below the table to keep it narrow.
    el('ul', { class: 'reasons', 'aria-label': 'Why each case was classified so' },
      rows.filter((r) => r !== base && r.explanation).map((r) => el('li', {},
        el('strong', { text: `#${r.log_id} ${names.get(r.log_id)?.name || r.name || ''}: ` }), r.explanation))));
}

function drawOverlays(scatterNode, beforeNode, afterNode, ids, names, analyses, colours) {
  const scatterTraces = [], beforeTraces = [], afterTraces = [];
  for (const id of ids) {
    const analysis = analyses.get(id);
    if (!analysis) continue;
    const colour = colours.get(id);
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
    for (const [traces, heading, deviation, report] of [
      [beforeTraces, s.raw_heading, s.deviation_raw, analysis.before],
      [afterTraces, s.compensated_heading, s.deviation_compensated, analysis.after]]) {
      if (heading.length) traces.push({ type: 'scatter', mode: 'markers', name: label, legendgroup: group, x: heading, y: deviation, marker: { size: 3, color: colour, opacity: 0.4 } });
      if (report.coefficients) {
        const c = smithCurve(report.coefficients);
        traces.push({ type: 'scatter', mode: 'lines', name: `${label} A–E`, legendgroup: group, showlegend: false, x: c.x, y: c.y, line: { color: colour, width: 2 } });
      }
    }
  }
  if (scatterTraces.length) drawScatter(scatterNode, scatterTraces, { title: 'mx–my, one colour per case', unit: ids.map((id) => analyses.get(id)?.unit).find(Boolean) });
  else scatterNode.replaceWith(notice('info', 'No analysed samples to draw.'));
  if (beforeTraces.length) drawHeadingError(beforeNode, beforeTraces, { title: 'reference − raw heading' });
  else beforeNode.replaceWith(notice('info', 'No heading error before compensation to draw.'));
  if (afterTraces.length) drawHeadingError(afterNode, afterTraces, { title: 'reference − compensated heading' });
  else afterNode.replaceWith(notice('info', 'No heading error after compensation to draw.'));
}
