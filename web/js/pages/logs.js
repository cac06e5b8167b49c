// Logs page: the stored logs with the API's filters, sorting and pagination;
// select several to compare, delete one after confirmation. State lives in the URL.

import { del, get, query } from '../api.js';
import { confirmDialog, isCurrent, navigate, setTitle } from '../app.js';
import { el, field, notice, replace } from '../dom.js';
import { dateTime, num } from '../format.js';
import { LIST_FILTERS, SORT_FIELDS, logPage } from '../models.js';
import { problemView } from './problem.js';

const PAGE_SIZES = [10, 25, 50, 100];
const DEFAULT_PAGE_SIZE = 25;

// Reads filters, sort and page from the URL query.
function stateFromUrl() {
  const p = new URLSearchParams(location.search);
  const state = { sort: p.get('sort') || 'uploaded_at', order: p.get('order') === 'asc' ? 'asc' : 'desc' };
  for (const [name] of LIST_FILTERS) state[name] = p.get(name) || '';
  state.limit = PAGE_SIZES.includes(Number(p.get('limit'))) ? Number(p.get('limit')) : DEFAULT_PAGE_SIZE;
  state.offset = Math.max(0, Number(p.get('offset')) || 0);
  return state;
}

// Date inputs give a day; the API compares ISO timestamps.
function apiParams(state) {
  const params = { ...state };
  if (params.from) params.from = `${params.from}T00:00:00.000Z`;
  if (params.to) params.to = `${params.to}T00:00:00.000Z`;
  return params;
}

export async function renderLogs(main, g) {
  setTitle('Logs');
  const state = stateFromUrl();
  const form = el('form', { class: 'filters', role: 'search', 'aria-label': 'Filter logs' });
  const inputs = {};
  for (const [name, label, type, options] of LIST_FILTERS) {
    const f = field(label, name, { type, value: state[name], options });
    inputs[name] = f.input;
    form.append(f.wrapper);
  }
  const sort = field('Sort by', 'sort', { type: 'select', value: state.sort, options: SORT_FIELDS });
  const order = field('Order', 'order', { type: 'select', value: state.order, options: [['desc', 'Descending'], ['asc', 'Ascending']] });
  const size = field('Per page', 'limit', { type: 'select', value: state.limit, options: PAGE_SIZES.map((n) => [n, String(n)]) });
  form.append(sort.wrapper, order.wrapper, size.wrapper,
    el('div', { class: 'actions' }, el('button', { type: 'submit', text: 'Apply' }), el('a', { href: '/', 'data-link': true, class: 'button secondary', text: 'Clear' })));
  form.addEventListener('submit', (event) => {
    event.preventDefault();
    const next = { sort: sort.input.value, order: order.input.value, limit: size.input.value };
    for (const name of Object.keys(inputs)) next[name] = inputs[name].value.trim();
    navigate(`/${query(next)}`, { replace: true });
  });

  const status = el('div', { 'aria-live': 'polite' });
  const tableBox = el('div', { class: 'table-box' });
  const pager = el('nav', { class: 'pager', 'aria-label': 'Pages' });
  const compareButton = el('button', { type: 'button', disabled: true, text: 'Compare selected' });
  const selectionNote = el('span', { class: 'muted', text: 'Select two or more logs; the first selected is the baseline.' });
  replace(main,
    el('h1', { text: 'Logs' }),
    form,
    el('div', { class: 'toolbar' }, compareButton, selectionNote, el('a', { href: '/upload', 'data-link': true, class: 'button secondary', text: 'Upload logs' })),
    status, tableBox, pager);

  const selected = [];
  compareButton.addEventListener('click', () => {
    const [baseline, ...rest] = selected;
    navigate(`/compare${query({ baseline, logs: rest.join(',') })}`);
  });
  const updateSelection = () => {
    compareButton.disabled = selected.length < 2;
    selectionNote.textContent = selected.length
      ? `${selected.length} selected; baseline #${selected[0]}.`
      : 'Select two or more logs; the first selected is the baseline.';
  };

  replace(status, notice('info', 'Loading…'));
  const result = await get(`/logs${query(apiParams(state))}`);
  if (!isCurrent(g)) return;
  if (!result.ok) {
    replace(status, problemView(result.problem));
    return;
  }
  const page = logPage(result.data);
  replace(status);
  if (!page.items.length) {
    replace(tableBox, notice('info', 'No logs match. ', el('a', { href: '/upload', 'data-link': true, text: 'Upload some.' })));
  } else {
    replace(tableBox, logsTable(page.items, selected, updateSelection, async (log) => {
      const ok = await confirmDialog(`Delete log #${log.id} “${log.name}” with its samples and analyses? This cannot be undone.`);
      if (!ok) return;
      const r = await del(`/logs/${log.id}`);
      if (!r.ok) replace(status, problemView(r.problem));
      else navigate(location.pathname + location.search, { replace: true });
    }, state));
  }
  const first = page.total ? state.offset + 1 : 0;
  const last = Math.min(state.offset + page.items.length, page.total);
  const pageUrl = (offset) => `/${query({ ...Object.fromEntries(new URLSearchParams(location.search)), offset })}`;
  replace(pager,
    el('span', { text: `Showing ${first}–${last} of ${page.total}` }),
    state.offset > 0 ? el('a', { href: pageUrl(Math.max(0, state.offset - state.limit)), 'data-link': true, class: 'button secondary', text: '← Previous' }) : null,
    last < page.total ? el('a', { href: pageUrl(state.offset + state.limit), 'data-link': true, class: 'button secondary', text: 'Next →' }) : null);
}

// "analysed", "refused", or the job state while there is no result yet.
function outcomeText(o) {
  if (!o) return '';
  return { ok: 'analysed', refused: 'refused', none: 'not analysed' }[o.status] ?? o.status;
}

function logsTable(items, selected, onSelect, onDelete, sort) {
  const head = [['Select'], ['Id', 'id'], ['Name', 'file_name'], ['Case', 'case_label'], ['Device', 'device_id'], ['Platform'],
    ['Session'], ['Tags'], ['Samples', 'sample_count'], ['Analysis'], ['Heading RMS after (°)'], ['Warnings'], ['Uploaded', 'uploaded_at'], ['']];
  const body = items.map((log) => {
    const box = el('input', { type: 'checkbox', 'aria-label': `Select log ${log.id}`, value: log.id });
    box.addEventListener('change', () => {
      const i = selected.indexOf(log.id);
      if (box.checked && i < 0) selected.push(log.id);
      if (!box.checked && i >= 0) selected.splice(i, 1);
      onSelect();
    });
    return el('tr', { dataset: { logId: log.id } },
      el('td', {}, box),
      el('td', { text: log.id }),
      el('td', {}, el('a', { href: `/logs/${log.id}`, 'data-link': true, class: 'log-name', text: log.name || `log ${log.id}` })),
      el('td', { text: log.case_label }),
      el('td', { text: log.device }),
      el('td', { text: log.platform }),
      el('td', { text: log.session }),
      el('td', {}, log.tags.map((t) => el('span', { class: 'tag', text: t }))),
      el('td', { class: 'num', text: log.sample_count ?? '' }),
      el('td', { class: `outcome outcome-${log.outcome?.status ?? 'none'}`, title: log.outcome?.error || undefined, text: outcomeText(log.outcome) }),
      el('td', { class: 'num rms-after', text: log.outcome?.status === 'ok' ? num(log.outcome.rms_after, 2) : '' }),
      el('td', { class: 'num warnings-count', text: log.outcome?.status === 'ok' ? String(log.outcome.warnings ?? '') : '' }),
      el('td', { text: dateTime(log.uploaded_at) }),
      el('td', {}, el('button', { type: 'button', class: 'danger small', 'aria-label': `Delete log ${log.id}`, text: 'Delete', onclick: () => onDelete(log) })));
  });
  return el('table', { class: 'data', 'aria-label': 'Stored logs' },
    el('thead', {}, el('tr', {}, head.map(([h, key]) => headerCell(h, key, sort)))),
    el('tbody', {}, body));
}

// A column header; sortable columns hold a button that sorts by them (again: reverses).
function headerCell(label, key, state) {
  if (!key) return el('th', { scope: 'col', text: label });
  const active = state.sort === key;
  const order = active && state.order === 'desc' ? 'asc' : 'desc';
  const params = { ...Object.fromEntries(new URLSearchParams(location.search)), sort: key, order, offset: 0 };
  return el('th', { scope: 'col', 'aria-sort': active ? (state.order === 'asc' ? 'ascending' : 'descending') : undefined },
    el('a', { href: `/${query(params)}`, 'data-link': true, class: 'sort', text: `${label}${active ? (state.order === 'asc' ? ' ▲' : ' ▼') : ''}` }));
}
