// Reprocess page: start one batch job that re-analyses every log matching a
// filter with the current analysis version, and follow its progress bar.

import { get, post, query, sleep } from '../api.js';
import { isCurrent, navigate, setTitle } from '../app.js';
import { el, field, notice, replace } from '../dom.js';
import { dateTime } from '../format.js';
import { LIST_FILTERS, jobView, isTerminal, logPage } from '../models.js';
import { problemView } from './problem.js';

// A batch updates its progress after each log; once a second is smooth enough.
const POLL_INTERVAL_MS = 1000;
const RECENT_JOBS = 10;
// The match count follows typing without a request per key stroke.
const PREVIEW_DELAY_MS = 300;
// Analysis parameters a batch may set (POST /reprocess "parameters"); empty means the server's default.
const REFERENCE_MODES = [['', 'Server default'], ['auto', 'Auto (column, else uniform rotation)'], ['column', 'Reference column'],
  ['uniform_rotation', 'Uniform rotation']];

export async function renderReprocess(main, g) {
  setTitle('Reprocess');
  const params = new URLSearchParams(location.search);
  const inputs = {};
  const form = el('form', { class: 'filters', 'aria-label': 'Logs to reprocess' });
  for (const [name, label, type, options] of LIST_FILTERS) {
    // The filter of the followed job stays in the URL, so its failed logs can be listed.
    const f = field(label, name, { type, value: params.get(name) ?? '', options });
    inputs[name] = f.input;
    form.append(f.wrapper);
  }
  const parameters = parameterFields();
  form.append(parameters.fieldset);
  const preview = el('p', { class: 'preview', 'data-testid': 'reprocess-preview', 'aria-live': 'polite' });
  const start = el('button', { type: 'submit', text: 'Start reprocessing' });
  form.append(preview, el('div', { class: 'actions' }, start));
  const progressBox = el('div', { class: 'job-progress', 'aria-live': 'polite' });
  const jobsBox = el('div');
  replace(main, el('h1', { text: 'Reprocess logs' }),
    el('p', { text: 'Re-analyses every matching log with the current analysis version. An empty filter means every stored log.' }),
    form, progressBox, el('h2', { text: 'Recent jobs' }), jobsBox);

  let previewTimer = null;
  const schedulePreview = () => {
    clearTimeout(previewTimer);
    previewTimer = setTimeout(() => showPreview(preview, filterOf(inputs), g), PREVIEW_DELAY_MS);
  };
  for (const input of Object.values(inputs)) input.addEventListener('input', schedulePreview);
  showPreview(preview, filterOf(inputs), g);

  form.addEventListener('submit', async (event) => {
    event.preventDefault();
    const filter = filterOf(inputs);
    const chosen = parameters.values();
    start.disabled = true;
    const r = await post('/reprocess', Object.keys(chosen).length ? { filter, parameters: chosen } : { filter });
    start.disabled = false;
    if (!r.ok) {
      replace(progressBox, problemView(r.problem));
      return;
    }
    const shown = Object.fromEntries(Object.entries(inputs).map(([name, input]) => [name, input.value.trim()]));
    navigate(`/reprocess${query({ job: jobView(r.data).id, ...shown })}`, { replace: true });
  });

  const jobId = Number(params.get('job')) || null;
  loadJobs(jobsBox, g);
  if (jobId) await follow(jobId, progressBox, jobsBox, g);
}

// The filter of the form as POST /reprocess and GET /logs take it.
function filterOf(inputs) {
  const filter = {};
  for (const [name, input] of Object.entries(inputs)) {
    const v = input.value.trim();
    if (v) filter[name] = input.type === 'date' ? `${v}T00:00:00.000Z` : v;
  }
  return filter;
}

// How many stored logs the filter matches, before anything is started.
async function showPreview(box, filter, g) {
  box.textContent = 'Counting matching logs…';
  const r = await get(`/logs${query({ ...filter, limit: 1 })}`);
  if (!isCurrent(g)) return;
  if (!r.ok) {
    replace(box, problemView(r.problem));
    return;
  }
  const total = logPage(r.data).total;
  box.textContent = total === 1 ? '1 stored log matches: it will be re-analysed.'
    : `${total} stored logs match${total ? ': they will be re-analysed.' : '; nothing to re-analyse.'}`;
}

// The analysis parameters of the batch: reference mode, reference column, axes.
function parameterFields() {
  const mode = field('Reference heading', 'reference_mode', { type: 'select', options: REFERENCE_MODES });
  const column = field('Reference column', 'reference_column', { placeholder: 'e.g. ref' });
  const axes = field('Axes (forward,right[,down])', 'axes', { placeholder: 'e.g. x,y or y,-x, or x,-z,y' });
  const fieldset = el('fieldset', {}, el('legend', { text: 'Analysis parameters (empty: the server\'s defaults)' }),
    mode.wrapper, column.wrapper, axes.wrapper);
  const values = () => {
    const out = {};
    for (const [name, input] of [['reference_mode', mode.input], ['reference_column', column.input], ['axes', axes.input]]) {
      const v = input.value.trim();
      if (v) out[name] = v;
    }
    return out;
  };
  return { fieldset, values };
}

async function loadJobs(box, g) {
  const r = await get(`/jobs${query({ limit: RECENT_JOBS })}`);
  if (!isCurrent(g)) return;
  if (!r.ok) {
    replace(box, problemView(r.problem));
    return;
  }
  const rows = (r.data?.items ?? r.data?.jobs ?? (Array.isArray(r.data) ? r.data : [])).map(jobView);
  if (!rows.length) {
    replace(box, notice('info', 'No jobs yet.'));
    return;
  }
  replace(box, el('div', { class: 'table-box' }, el('table', { class: 'data', 'aria-label': 'Recent jobs' },
    el('thead', {}, el('tr', {}, ['Id', 'Kind', 'Log', 'State', 'Progress', 'Created', 'Finished', 'Error'].map((h) => el('th', { scope: 'col', text: h })))),
    el('tbody', {}, rows.map((j) => el('tr', {},
      el('td', {}, j.kind === 'reprocess' ? el('a', { href: `/reprocess?job=${j.id}`, 'data-link': true, text: j.id }) : String(j.id)),
      el('td', { text: j.kind }),
      el('td', {}, j.log_id ? el('a', { href: `/logs/${j.log_id}`, 'data-link': true, text: `#${j.log_id}` }) : ''),
      el('td', { text: j.state }),
      el('td', { text: j.progress.total ? `${j.progress.done}/${j.progress.total}` : '' }),
      el('td', { text: dateTime(j.created_at) }),
      el('td', { text: dateTime(j.finished_at) }),
      el('td', { text: j.error })))))));
}

// Logs matching the job's filter (from the URL) whose analysis is refused, with the reason.
const FAILED_LIST_LIMIT = 1000;
async function listFailed(box, g) {
  const p = new URLSearchParams(location.search);
  const filter = {};
  for (const [name, , type] of LIST_FILTERS) {
    const v = p.get(name);
    if (v) filter[name] = type === 'date' ? `${v}T00:00:00.000Z` : v;
  }
  const r = await get(`/logs${query({ ...filter, status: 'refused', limit: FAILED_LIST_LIMIT })}`);
  if (!isCurrent(g) || !r.ok) return;
  const refused = logPage(r.data).items;
  if (!refused.length) return;
  box.append(el('section', { 'data-testid': 'failed-logs' },
    el('h3', { text: `Refused by the analysis (${refused.length})` }),
    el('ul', { class: 'warnings' }, refused.map((log) => el('li', { dataset: { logId: log.id } },
      el('a', { href: `/logs/${log.id}`, 'data-link': true, text: `#${log.id} ${log.name}` }),
      `: ${log.outcome.error}`)))));
}

// Polls GET /jobs/{id} until the job ends, drawing done/total and failures.
async function follow(id, box, jobsBox, g) {
  const bar = el('progress', { max: 1, value: 0, 'aria-label': `Progress of job ${id}` });
  const text = el('span', { class: 'job-state', 'data-testid': 'job-state' });
  replace(box, el('h2', { text: `Job #${id}` }), el('div', { class: 'upload-head' }, bar, text));
  for (;;) {
    const r = await get(`/jobs/${id}`);
    if (!isCurrent(g)) return;
    if (!r.ok) {
      box.append(problemView(r.problem));
      return;
    }
    const job = jobView(r.data);
    const { done, total, failed, skipped } = job.progress;
    bar.max = Math.max(1, total);
    bar.value = done + skipped;
    text.textContent = `${job.state}: ${done} of ${total} logs${failed ? `, ${failed} failed` : ''}` +
      `${skipped ? `, ${skipped} deleted before they were reached` : ''}`;
    if (isTerminal(job.state)) {
      if (job.error) box.append(problemView({ title: 'Job failed', detail: job.error, kind_prefix: true }));
      if (failed) await listFailed(box, g);
      loadJobs(jobsBox, g);
      return;
    }
    await sleep(POLL_INTERVAL_MS);
  }
}
