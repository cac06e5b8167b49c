// Deviation card and adjustment report of one log, laid out for one A4 page
// (print CSS in style.css): vehicle/device, session, dates, the cards before
// and after compensation at every 15°, A–E, residual, pass/fail against the
// tolerance setting, corrector guidance in the adjuster's terms, a sign-off line.

import { get, sleep } from '../api.js';
import { isCurrent, setTitle } from '../app.js';
import { el, field, notice, replace } from '../dom.js';
import { dateTime, num, signed } from '../format.js';
import { analysisView, jobView, logView } from '../models.js';
import { problemView } from './problem.js';
import { getTolerance, setTolerance } from '../settings.js';

const POLL_INTERVAL_MS = 500;
// A coefficient below this share of the tolerance is left alone: the five terms
// add, and four such terms together still stay within the tolerance.
const NEGLIGIBLE_SHARE = 0.25;

export async function renderReport(main, id, g) {
  setTitle(`Report for log ${id}`);
  replace(main, el('h1', { text: `Adjustment report, log #${id}` }), notice('info', 'Loading…'));
  const logR = await get(`/logs/${id}`);
  if (!isCurrent(g)) return;
  if (!logR.ok) {
    replace(main, el('h1', { text: `Log #${id}` }), problemView(logR.problem));
    return;
  }
  const log = logView(logR.data);
  let analysisR = await get(`/logs/${id}/analysis`);
  while (analysisR.ok && analysisR.status === 202 && isCurrent(g)) {
    replace(main, el('h1', { text: `Adjustment report, log #${id}` }), notice('info', `Analysis ${jobView(analysisR.data).state || 'queued'}…`));
    await sleep(POLL_INTERVAL_MS);
    analysisR = await get(`/logs/${id}/analysis`);
  }
  if (!isCurrent(g)) return;
  if (!analysisR.ok) {
    replace(main, el('h1', { text: `Adjustment report, log #${id}` }), problemView(analysisR.problem));
    return;
  }
  setTitle(`Report: ${log.name || `log ${id}`} (#${id})`);
  const a = analysisView(analysisR.data);
  const body = el('div');
  const tolerance = field('Tolerance (± deg)', 'tolerance', { type: 'number', value: getTolerance(), min: 0.1, step: 0.1 });
  tolerance.input.addEventListener('change', () => {
    const v = Number(tolerance.input.value);
    if (!(v > 0)) return;
    setTolerance(v);
    replace(body, report(log, a, v));
  });
  replace(main,
    el('div', { class: 'toolbar no-print' },
      el('a', { href: `/logs/${id}`, 'data-link': true, text: `← Log #${id}` }),
      tolerance.wrapper,
      el('button', { type: 'button', text: 'Print', onclick: () => window.print() })),
    body);
  replace(body, report(log, a, getTolerance()));
}

// Largest |deviation| of a card, or undefined for an empty card.
const worst = (card) => (card.length ? Math.max(...card.map((r) => Math.abs(r.deviation))) : undefined);

function verdict(card, tolerance) {
  const max = worst(card);
  if (max === undefined) return { text: 'no card', pass: null };
  return { text: `${max <= tolerance ? 'PASS' : 'FAIL'} (largest ${num(max, 1)}° against ±${num(tolerance, 1)}°)`, pass: max <= tolerance };
}

function report(log, a, tolerance) {
  const before = a.before, after = a.after;
  const ref = a.reference ?? {};
  const vb = verdict(before.card, tolerance), va = verdict(after.card, tolerance);
  return el('article', { class: 'report', 'data-testid': 'report' },
    el('h1', { text: 'Compass deviation card and adjustment report' }),
    el('dl', { class: 'meta report-meta' },
      ...[['Vehicle / platform', log.platform || '—'], ['Device', log.device || '—'], ['Session', log.session || '—'],
        ['Case', log.case_label || '—'], ['Log', `#${log.id} ${log.name}`], ['Uploaded', dateTime(log.uploaded_at)],
        ['Report date', dateTime(new Date().toISOString())],
        ['Reference', `${String(ref.source ?? 'unknown').replaceAll('_', ' ')}; analysis ${a.version}`]]
        .flatMap(([k, v]) => [el('dt', { text: k }), el('dd', { text: v })])),
    el('div', { class: 'report-grid' },
      el('section', {},
        el('h2', { text: 'Deviation card (deg, + = easterly)' }),
        cards(before.card, after.card, tolerance)),
      el('section', {},
        el('h2', { text: 'Result' }),
        el('table', { class: 'data figures-2', 'data-testid': 'verdict' },
          el('thead', {}, el('tr', {}, ['', 'before', 'after'].map((t) => el('th', { scope: 'col', text: t })))),
          el('tbody', {},
            el('tr', { dataset: { field: 'verdict' } }, el('th', { scope: 'row', text: `Within ±${num(tolerance, 1)}°` }),
              el('td', { class: `verdict ${vb.pass ? 'ok' : 'fail'}`, text: vb.text }), el('td', { class: `verdict ${va.pass ? 'ok' : 'fail'}`, text: va.text })),
            el('tr', {}, el('th', { scope: 'row', text: 'Absolute error, RMS' }),
              el('td', { class: 'num', text: `${num(before.stats?.absolute_rms_deg, 2)}°` }), el('td', { class: 'num', text: `${num(after.stats?.absolute_rms_deg, 2)}°` })),
            el('tr', {}, el('th', { scope: 'row', text: 'Residual after A–E, RMS' }),
              el('td', { class: 'num', text: `${num(before.coefficients?.residual, 2)}°` }), el('td', { class: 'num', text: `${num(after.coefficients?.residual, 2)}°` })),
            ...['A', 'B', 'C', 'D', 'E'].map((k) => el('tr', { dataset: { field: `smith-${k}` } }, el('th', { scope: 'row', text: k }),
              el('td', { class: 'num', text: `${signed(before.coefficients?.[k], 2)}°` }), el('td', { class: 'num', text: `${signed(after.coefficients?.[k], 2)}°` }))))),
        el('p', { class: 'muted small', text: 'Before: the raw compass heading. After: the heading compensated by the fitted ellipse map.' }),
        el('h2', { text: 'Corrector guidance (from A–E before)' }),
        guidance(before.coefficients, tolerance))),
    el('div', { class: 'signoff' },
      el('span', { text: 'Adjusted by: ____________________' }),
      el('span', { text: 'Signature: ____________________' }),
      el('span', { text: 'Date: ____________' })));
}

function cards(before, after, tolerance) {
  if (!before.length && !after.length) return notice('info', 'No deviation card: A–E could not be fitted.');
  const headings = (after.length ? after : before).map((r) => r.heading);
  const at = (card, h) => card.find((r) => r.heading === h)?.deviation;
  const cell = (v) => el('td', { class: `num${Number.isFinite(v) && Math.abs(v) > tolerance ? ' over' : ''}`, text: signed(v, 1) });
  return el('table', { class: 'data card report-card', 'data-testid': 'report-card' },
    el('thead', {}, el('tr', {}, ['Heading', 'Before', 'After'].map((t) => el('th', { scope: 'col', class: 'num', text: t })))),
    el('tbody', {}, headings.map((h) => el('tr', { dataset: { heading: h } },
      el('td', { class: 'num', text: `${String(Math.round(h) % 360).padStart(3, '0')}°` }), cell(at(before, h)), cell(at(after, h))))));
}

const side = (v) => (v >= 0 ? 'E' : 'W');
const deg = (v) => `${signed(v, 1)}° (${side(v)})`;

// What an adjuster does with each coefficient (NGA Pub. 226): a correction
// changes the reading by +coefficient on the heading where the term is largest.
function guidance(k, tolerance) {
  if (!k) return notice('info', 'A–E could not be fitted: no guidance.');
  const negligible = NEGLIGIBLE_SHARE * tolerance;
  const rows = [
    ['A', 'Lubber line / mounting', `All headings read ${deg(k.A)} off: rotate the compass or its mount so every reading changes by ${signed(k.A, 1)}° (electronic compass: heading offset ${signed(k.A, 1)}°). Magnets do not remove A.`],
    ['B', 'Fore-and-aft correctors', `On 090° set the fore-and-aft magnets so the reading changes by ${signed(k.B, 1)}° (on 270° it changes by ${signed(-k.B, 1)}°). Induced B from vertical soft iron changes with latitude (Flinders bar).`],
    ['C', 'Athwartship correctors', `On 000° set the athwartship magnets so the reading changes by ${signed(k.C, 1)}° (on 180° by ${signed(-k.C, 1)}°).`],
    ['D', 'Quadrantal correctors', `On 045° move the spheres ${k.D >= 0 ? 'in (spheres athwartship correct +D)' : 'fore-and-aft (−D)'} so the reading changes by ${signed(k.D, 1)}° (on 135° by ${signed(-k.D, 1)}°).`],
    ['E', 'Quadrantal correctors (slew)', `On 000° slew the spheres so the reading changes by ${signed(k.E, 1)}° (on 090° by ${signed(-k.E, 1)}°).`],
  ];
  return el('table', { class: 'data guidance', 'data-testid': 'guidance' },
    el('caption', { class: 'muted small', text: 'Usual order: spheres for D and E, then B on an east/west heading, C on a north/south heading; then swing again and record the card.' }),
    el('thead', {}, el('tr', {}, ['', 'Value', 'Corrector', 'Action'].map((t) => el('th', { scope: 'col', text: t })))),
    el('tbody', {}, rows.map(([key, corrector, action]) => {
      const small = Math.abs(k[key]) <= negligible;
      return el('tr', { dataset: { coefficient: key } },
        el('th', { scope: 'row', text: key }),
        el('td', { class: 'num', text: deg(k[key]) }),
        el('td', { text: corrector }),
        el('td', { class: 'action', text: small ? `Within ${num(negligible, 2)}°: no correction needed.` : action }));
    })),);
}
