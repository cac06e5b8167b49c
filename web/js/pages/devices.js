// Fleet pages: every device with its last swing and whether a swing is due
// (/devices), and one device's swings over time with the changes marked
// (/devices/{id}): the centre track in the mx–my plane, A–E and heading RMS.

import { get, query } from '../api.js';
import { isCurrent, navigate, setTitle } from '../app.js';
import { CASE_COLOURS, chartBox, drawOverTime, drawScatter } from '../charts.js';
import { el, field, notice, replace } from '../dom.js';
import { dateTime, fieldDigits, num } from '../format.js';
import { problemView } from './problem.js';

// A fleet of hundreds of vehicles fits on one page; the history of one device too.
const FLEET_PAGE = 500;
const HISTORY_PAGE = 1000;
const CHANGED_COLOUR = '#D55E00';

const deviceHref = (id) => `/devices/${encodeURIComponent(id)}`;

export async function renderDevices(main, g) {
  setTitle('Fleet');
  const dueOnly = new URLSearchParams(location.search).get('due') === 'true';
  const box = field('Only devices due a swing', 'due', { type: 'checkbox' });
  box.input.checked = dueOnly;
  box.input.addEventListener('change', () => navigate(`/devices${query({ due: box.input.checked ? 'true' : '' })}`, { replace: true }));
  const status = el('div', { 'aria-live': 'polite' }, notice('info', 'Loading…'));
  replace(main, el('h1', { text: 'Fleet' }),
    el('p', { text: 'Every device named by a log, with its last analysed swing. A device is due when its last swing is older than the swing interval, when the calibration changed at that swing, or when its heading error after compensation is above the tolerance.' }),
    el('form', { class: 'filters', 'aria-label': 'Filter devices' }, box.wrapper), status);
  const r = await get(`/devices${query({ due: dueOnly ? 'true' : '', limit: FLEET_PAGE })}`);
  if (!isCurrent(g)) return;
  if (!r.ok) {
    replace(status, problemView(r.problem));
    return;
  }
  const { items, total, swing_interval_days: interval, heading_tolerance_deg: tolerance } = r.data;
  if (!items.length) {
    replace(status, notice('info', dueOnly ? 'No device is due a swing.' : 'No log names a device yet (set Device on upload).'));
    return;
  }
  replace(status,
    el('p', { class: 'muted', text: `${total} device${total === 1 ? '' : 's'}; swing interval ${num(interval, 0)} days, heading tolerance ±${num(tolerance, 1)}°.` }),
    el('div', { class: 'table-box' }, el('table', { class: 'data', 'aria-label': 'Devices' },
      el('thead', {}, el('tr', {}, ['Device', 'Logs', 'Last swing', 'Heading RMS after (°)', 'Change at last swing', 'Due', 'Due at']
        .map((h) => el('th', { scope: 'col', text: h })))),
      el('tbody', {}, items.map((d) => el('tr', { dataset: { device: d.device_id }, class: d.due ? 'due' : '' },
        el('td', {}, el('a', { href: deviceHref(d.device_id), 'data-link': true, text: d.device_id })),
        el('td', { class: 'num', text: d.log_count }),
        el('td', {}, d.last_swing ? el('a', { href: `/logs/${d.last_swing.log_id}`, 'data-link': true, text: dateTime(d.last_swing.uploaded_at) }) : '—'),
        el('td', { class: 'num', text: d.last_swing ? num(d.last_swing.heading_rms_after_deg, 2) : '' }),
        el('td', { text: changeText(d.last_swing?.change) }),
        el('td', { class: 'due-state', title: d.due_reasons.join('; ') || undefined, text: d.due ? `due: ${d.due_reasons.join('; ')}` : 'no' }),
        el('td', { text: d.due_at ? dateTime(d.due_at) : '' })))))));
}

// "hard_iron" → "hard iron (since #12)"; nothing when unchanged.
function changeText(change) {
  if (!change) return '—';
  if (!change.changed) return 'unchanged';
  return `${change.classification.replaceAll('_', ' ')} (against #${change.reference_log_id})`;
}

// The device id from its URL segment; a malformed escape is shown as written.
function decodeSegment(segment) {
  try {
    return decodeURIComponent(segment);
  } catch {
    return segment;
  }
}

export async function renderDevice(main, segment, g) {
  const id = decodeSegment(segment);
  setTitle(`Device ${id}`);
  replace(main, el('h1', { text: `Device ${id}` }), notice('info', 'Loading…'));
  const r = await get(`/devices/${encodeURIComponent(id)}/history${query({ limit: HISTORY_PAGE })}`);
  if (!isCurrent(g)) return;
  if (!r.ok) {
    replace(main, el('h1', { text: `Device ${id}` }), problemView(r.problem));
    return;
  }
  const h = r.data;
  const swings = h.items;
  const analysed = swings.filter((s) => s.status === 'ok');
  const changed = analysed.filter((s) => s.change?.changed);
  const track = chartBox('Centre of the fitted ellipse per swing in the mx–my plane, changed swings marked', 'centre-track');
  const smith = chartBox('A to E coefficients before compensation per swing', 'smith-over-time');
  const rms = chartBox('Heading RMS before and after compensation per swing', 'rms-over-time');
  replace(main,
    el('h1', { text: `Device ${id}` }),
    el('p', { text: `${swings.length} swing${swings.length === 1 ? '' : 's'}, ${analysed.length} analysed; ` +
      (changed.length ? `calibration changed at ${changed.map((s) => `#${s.log_id}`).join(', ')}.` : 'no calibration change.') }),
    h.warnings.length ? el('ul', { class: 'warnings' }, h.warnings.map((w) => el('li', { text: w.message }))) : null,
    el('div', { class: 'grid2' },
      el('section', { 'aria-labelledby': 'track-h' }, el('h2', { id: 'track-h', text: 'Centre track (hard iron)' }), track),
      el('section', { 'aria-labelledby': 'rms-h' }, el('h2', { id: 'rms-h', text: 'Heading RMS' }), rms)),
    el('section', { 'aria-labelledby': 'smith-h' }, el('h2', { id: 'smith-h', text: 'A–E before compensation' }), smith),
    el('section', { 'aria-labelledby': 'swings-h' }, el('h2', { id: 'swings-h', text: 'Swings' }), swingsTable(swings, h.unit)));
  if (!analysed.length) return;
  drawTrack(track, analysed, h.unit);
  drawRms(rms, analysed);
  drawSmith(smith, analysed);
}

function swingsTable(swings, unit) {
  const fd = fieldDigits(swings.find((s) => s.field_magnitude)?.field_magnitude);
  const u = unit ? ` (${unit})` : '';
  return el('div', { class: 'table-box' }, el('table', { class: 'data', 'aria-label': 'Swings of the device' },
    el('thead', {}, el('tr', {}, ['Uploaded', 'Log', 'Case', 'Status', `Centre${u}`, `Rx${u}`, `Ry${u}`, 'RMS before (°)', 'RMS after (°)', 'Change', 'Why']
      .map((t) => el('th', { scope: 'col', text: t })))),
    el('tbody', {}, swings.map((s) => el('tr', { dataset: { logId: s.log_id }, class: s.change?.changed ? 'changed' : '' },
      el('td', { text: dateTime(s.uploaded_at) }),
      el('td', {}, el('a', { href: `/logs/${s.log_id}`, 'data-link': true, text: `#${s.log_id} ${s.file_name}` }), s.baseline ? el('span', { class: 'tag', text: 'baseline' }) : null),
      el('td', { text: s.case_label }),
      el('td', { text: s.status.replaceAll('_', ' ') }),
      el('td', { class: 'num', text: s.center ? `${num(s.center[0], fd)}, ${num(s.center[1], fd)}` : '' }),
      el('td', { class: 'num', text: num(s.rx, fd) }),
      el('td', { class: 'num', text: num(s.ry, fd) }),
      el('td', { class: 'num', text: num(s.heading_rms_before_deg, 2) }),
      el('td', { class: 'num', text: num(s.heading_rms_after_deg, 2) }),
      el('td', { class: 'change', text: s.change ? changeText(s.change) : (s.baseline ? 'baseline' : '—') }),
      el('td', { text: s.change?.changed ? s.change.reason : '' }))))));
}

// The swings split into unchanged and changed, for marking.
function marked(swings, x, y) {
  const plain = { x: [], y: [], text: [] }, flagged = { x: [], y: [], text: [] };
  for (const s of swings) {
    const to = s.change?.changed ? flagged : plain;
    to.x.push(x(s));
    to.y.push(y(s));
    to.text.push(`#${s.log_id} ${dateTime(s.uploaded_at)}`);
  }
  return { plain, flagged };
}

function drawTrack(node, swings, unit) {
  const { plain, flagged } = marked(swings, (s) => s.center[0], (s) => s.center[1]);
  const traces = [
    { type: 'scatter', mode: 'lines', name: 'track', x: swings.map((s) => s.center[0]), y: swings.map((s) => s.center[1]), line: { color: '#999', width: 1 }, hoverinfo: 'skip' },
    { type: 'scatter', mode: 'markers', name: 'swing', x: plain.x, y: plain.y, text: plain.text, marker: { size: 8, color: CASE_COLOURS[0] } },
  ];
  if (flagged.x.length) traces.push({ type: 'scatter', mode: 'markers', name: 'calibration changed', x: flagged.x, y: flagged.y, text: flagged.text, marker: { size: 12, symbol: 'x', color: CHANGED_COLOUR } });
  drawScatter(node, traces, { title: 'centre per swing', unit });
}

function drawRms(node, swings) {
  const at = (s) => s.uploaded_at;
  const traces = [
    { type: 'scatter', mode: 'lines+markers', name: 'before compensation', x: swings.map(at), y: swings.map((s) => s.heading_rms_before_deg), marker: { color: CASE_COLOURS[1] } },
    { type: 'scatter', mode: 'lines+markers', name: 'after compensation', x: swings.map(at), y: swings.map((s) => s.heading_rms_after_deg), marker: { color: CASE_COLOURS[0] } },
  ];
  const { flagged } = marked(swings, at, (s) => s.heading_rms_before_deg);
  if (flagged.x.length) traces.push({ type: 'scatter', mode: 'markers', name: 'calibration changed', x: flagged.x, y: flagged.y, text: flagged.text, marker: { size: 14, symbol: 'x', color: CHANGED_COLOUR } });
  drawOverTime(node, traces, { title: 'heading RMS per swing', yTitle: 'RMS (deg)' });
}

function drawSmith(node, swings) {
  const withSmith = swings.filter((s) => s.smith_before);
  if (!withSmith.length) {
    node.replaceWith(notice('info', 'No swing of this device has a reference heading: no A–E to draw.'));
    return;
  }
  const traces = ['A', 'B', 'C', 'D', 'E'].map((k, i) => ({
    type: 'scatter', mode: 'lines+markers', name: k, x: withSmith.map((s) => s.uploaded_at), y: withSmith.map((s) => s.smith_before[k]), marker: { color: CASE_COLOURS[i] },
  }));
  const { flagged } = marked(withSmith, (s) => s.uploaded_at, () => 0);
  if (flagged.x.length) traces.push({ type: 'scatter', mode: 'markers', name: 'calibration changed', x: flagged.x, y: flagged.y, text: flagged.text, marker: { size: 14, symbol: 'x', color: CHANGED_COLOUR } });
  drawOverTime(node, traces, { title: 'A–E per swing', yTitle: 'coefficient (deg)' });
}
