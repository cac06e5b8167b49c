// Upload page: drop or pick one or many logs, add metadata, watch each file's
// upload progress and then its analysis; refused files show the server's problem.

import { get, sleep, uploadFile } from '../api.js';
import { setTitle } from '../app.js';
import { el, field, replace } from '../dom.js';
import { bytes, fieldDigits, num } from '../format.js';
import { METADATA_FIELDS, analysisView, jobView, logView, pick } from '../models.js';
import { problemView } from './problem.js';

// Analysis of a 100,000-sample log takes well under a second; polling twice a
// second shows progress promptly without loading the server.
const POLL_INTERVAL_MS = 500;
// Give up watching (not the job) after this long, e.g. when the queue is long.
const POLL_TIMEOUT_MS = 5 * 60 * 1000;

export function renderUpload(main) {
  setTitle('Upload');
  const files = [];
  const picker = el('input', { type: 'file', id: 'upload-files', name: 'files', multiple: true, accept: '.csv,.txt,.tsv,.json,.nmea,.log,text/*,application/json' });
  const chosen = el('ul', { class: 'chosen', 'aria-live': 'polite' });
  // Each file may have its own case label (a swing of several cases in one upload);
  // empty means the label of the metadata below.
  const caseLabels = new Map();
  const showChosen = () => replace(chosen, files.map((f) => {
    if (!caseLabels.has(f)) caseLabels.set(f, el('input', { type: 'text', name: 'file_case_label', 'aria-label': `Case label of ${f.name}`, placeholder: 'case label (default below)' }));
    return el('li', {}, el('span', { text: `${f.name} (${bytes(f.size)}) ` }), caseLabels.get(f), filePreview(f));
  }));
  const addFiles = (list) => {
    for (const f of list) if (!files.some((g) => g.name === f.name && g.size === f.size)) files.push(f);
    showChosen();
    submit.disabled = files.length === 0;
  };
  picker.addEventListener('change', () => addFiles(picker.files));

  const zone = el('div', { class: 'dropzone', 'data-testid': 'dropzone' },
    el('label', { for: 'upload-files', text: 'Drop rotation logs here, or choose files (CSV, JSON, NMEA):' }),
    picker, chosen);
  for (const type of ['dragenter', 'dragover']) {
    zone.addEventListener(type, (e) => { e.preventDefault(); zone.classList.add('over'); });
  }
  for (const type of ['dragleave', 'drop']) zone.addEventListener(type, () => zone.classList.remove('over'));
  zone.addEventListener('drop', (e) => {
    e.preventDefault();
    if (e.dataTransfer?.files?.length) addFiles(e.dataTransfer.files);
  });

  const meta = {};
  const fieldset = el('fieldset', {}, el('legend', { text: 'Metadata (applies to every file of this upload; a case label beside a file overrides it)' }));
  for (const [name, label] of METADATA_FIELDS) {
    const f = field(label, name, { type: name === 'notes' ? 'textarea' : 'text' });
    meta[name] = f.input;
    fieldset.append(f.wrapper);
  }
  const reading = readingOptions();
  const analysing = analysisOptions();
  const submit = el('button', { type: 'submit', disabled: true, text: 'Upload' });
  const results = el('ol', { class: 'uploads', 'aria-label': 'Uploads', 'aria-live': 'polite' });
  const form = el('form', { class: 'upload-form' }, zone, fieldset, reading.fieldset, analysing.fieldset, el('div', { class: 'actions' }, submit));
  form.addEventListener('submit', async (event) => {
    event.preventDefault();
    const batch = files.splice(0, files.length).map((f) => ({ file: f, case_label: caseLabels.get(f)?.value.trim() ?? '' }));
    caseLabels.clear();
    showChosen();
    picker.value = '';
    submit.disabled = true;
    const metadata = {};
    for (const [name, input] of Object.entries(meta)) metadata[name] = input.value.trim();
    Object.assign(metadata, reading.values(), analysing.values());
    // One upload at a time keeps each progress bar meaningful; analyses run meanwhile.
    for (const { file, case_label } of batch) await uploadOne(file, case_label ? { ...metadata, case_label } : metadata, results);
  });

  replace(main, el('h1', { text: 'Upload logs' }), form, el('h2', { text: 'Uploads' }), results);
}

async function uploadOne(file, metadata, results) {
  const bar = el('progress', { max: 1, value: 0, 'aria-label': `Upload progress of ${file.name}` });
  const state = el('span', { class: 'state', text: 'uploading' });
  const detail = el('div', { class: 'upload-detail' });
  const item = el('li', { class: 'upload', dataset: { file: file.name } },
    el('div', { class: 'upload-head' }, el('span', { class: 'file-name', text: file.name }), el('span', { class: 'muted', text: bytes(file.size) }), bar, state),
    detail);
  results.append(item);

  const result = await uploadFile(file, metadata, (fraction) => { bar.value = fraction; });
  if (!result.ok) {
    item.classList.add('failed');
    state.textContent = 'refused';
    replace(detail, problemView(result.problem));
    return;
  }
  const log = logView(result.data);
  const duplicate = result.status === 200 || pick(result.data, 'duplicate') === true;
  const link = el('a', { href: `/logs/${log.id}`, 'data-link': true, text: `Open log #${log.id}` });
  state.textContent = duplicate ? 'already stored' : 'queued';
  item.dataset.logId = log.id;
  replace(detail, duplicate ? el('p', {}, 'The same file was stored before. ', link) : el('p', {}, link));
  const readAs = readAsText(pick(result.data, 'read_as'));
  if (readAs) item.append(el('p', { class: 'read-as muted', text: readAs }));
  const parseWarnings = pick(result.data, 'warnings') ?? [];
  const differences = pick(result.data, 'metadata_differences') ?? [];
  const notes = [
    ...parseWarnings.map((w) => `${w.line ? `line ${w.line}: ` : ''}${w.message}`),
    ...differences.map((d) => `metadata differs from the stored log: ${d}`),
  ];
  // Kept beside the analysis state, which replaces the rest of the detail.
  if (notes.length) item.append(el('ul', { class: 'upload-warnings warnings' }, notes.map((n) => el('li', { text: n }))));
  // Not awaited: the next file uploads while this one is analysed.
  watchAnalysis(log.id, state, detail, link);
}

// Polls GET /logs/{id}/analysis until a result or a failure, showing the job state.
async function watchAnalysis(id, state, detail, link) {
  const deadline = Date.now() + POLL_TIMEOUT_MS;
  while (Date.now() < deadline) {
    const r = await get(`/logs/${id}/analysis`);
    if (r.ok && r.status === 200) {
      const a = analysisView(r.data);
      state.textContent = 'analysed';
      state.closest('li').classList.add('done');
      const e = a.ellipse;
      const fd = fieldDigits(e.rx);
      replace(detail, el('p', {}, link, ` — centre (${num(e.cx, fd)}, ${num(e.cy, fd)}), Rx ${num(e.rx, fd)}, Ry ${num(e.ry, fd)}, ` +
        `${a.warnings.length} warning${a.warnings.length === 1 ? '' : 's'}`));
      return;
    }
    if (r.ok) {
      const job = jobView(r.data);
      if (job.state === 'failed') {
        state.textContent = 'analysis failed';
        replace(detail, el('p', {}, link), problemView({ title: 'Analysis failed', detail: job.error, kind_prefix: true }));
        return;
      }
      state.textContent = job.state || 'queued';
    } else {
      state.textContent = 'analysis failed';
      state.closest('li').classList.add('failed');
      replace(detail, el('p', {}, link), problemView(r.problem));
      return;
    }
    await sleep(POLL_INTERVAL_MS);
  }
  state.textContent = 'still waiting (see the log page)';
}

// How the file is to be read (POST /logs fields); empty: recognised by the server.
const TIME_UNITS = [['', 'recognise (name, spacing)'], ['s', 's'], ['ms', 'ms'], ['us', 'µs'], ['ns', 'ns']];
const FIELD_UNITS = [['', 'from the file'], ['uT', 'µT'], ['nT', 'nT'], ['mT', 'mT'], ['T', 'T'], ['G', 'G (gauss)'], ['mG', 'mG'], ['counts', 'counts']];

function readingOptions() {
  const columns = field('Column mapping', 'columns', { placeholder: 'e.g. mx:mag_x,my:mag_y,mz:mag_z or mx:1,my:2' });
  const timeUnit = field('Time unit', 'time_unit', { type: 'select', options: TIME_UNITS });
  const unit = field('Field unit', 'unit', { type: 'select', options: FIELD_UNITS });
  const instance = field('Magnetometer instance (ULog, DataFlash)', 'instance', { type: 'number', min: 0, max: 255, placeholder: 'first' });
  const fieldset = el('fieldset', {}, el('legend', { text: 'Reading the files (empty: recognised from the file; see docs/log-formats.md)' }),
    columns.wrapper, timeUnit.wrapper, unit.wrapper, instance.wrapper);
  const values = () => filled({ columns, time_unit: timeUnit, unit, instance });
  return { fieldset, values };
}

// The trimmed, non-empty values of form fields by name.
function filled(fields) {
  const out = {};
  for (const [name, f] of Object.entries(fields)) {
    const v = f.input.value.trim();
    if (v) out[name] = v;
  }
  return out;
}

// How the files are to be analysed: the upload's "parameters" field, kept by
// the server for every later reprocess of the log. Empty: the defaults.
// auto: the log's reference column when it has one, else a uniform turn.
const REFERENCES = [['', 'auto'], ['column', 'reference column'], ['uniform_rotation', 'uniform rotation']];
// auto: the pitch/roll columns when the log has them, else a quaternion, else
// the gyro with the accelerometer, else the accelerometer (pipeline/attitude.hpp).
const ATTITUDES = [['', 'auto'], ['pitch_roll_columns', 'pitch/roll columns'], ['quaternion_columns', 'quaternion'],
  ['gyro_accelerometer', 'gyro + accelerometer'], ['accelerometer', 'accelerometer'], ['none', 'none (level)']];

function analysisOptions() {
  const reference = field('Reference heading', 'reference_mode', { type: 'select', options: REFERENCES });
  const column = field('Reference column', 'reference_column', { placeholder: 'heading_ref' });
  const axes = field('Axes', 'axes', { placeholder: 'x,y or -y,x; three for a sensor on its side: x,-z,y' });
  const attitude = field('Attitude (tilt)', 'attitude', { type: 'select', options: ATTITUDES });
  const fieldset = el('fieldset', {}, el('legend', { text: 'Analysing the files (empty: defaults; kept for reprocessing)' }),
    reference.wrapper, column.wrapper, axes.wrapper, attitude.wrapper);
  const values = () => {
    const parameters = filled({ reference_mode: reference, reference_column: column, axes, attitude });
    return Object.keys(parameters).length ? { parameters: JSON.stringify(parameters) } : {};
  };
  return { fieldset, values };
}

// The first lines of a text file, before it is sent; binary logs say so.
const PREVIEW_LINES = 5;
const PREVIEW_BYTES = 4096;
const BINARY_EXTENSIONS = /\.(ulg|bin)$/i;

function filePreview(file) {
  const box = el('details', { class: 'preview' }, el('summary', { text: 'First lines' }));
  if (BINARY_EXTENSIONS.test(file.name)) {
    box.append(el('p', { class: 'muted', text: 'Binary flight log: read by the server (PX4 ULog or ArduPilot DataFlash).' }));
    return box;
  }
  const pre = el('pre', { 'data-testid': 'file-preview' });
  box.append(pre);
  file.slice(0, PREVIEW_BYTES).text().then((text) => {
    pre.textContent = text.split(/\r?\n/).slice(0, PREVIEW_LINES).join('\n');
  }).catch(() => { pre.textContent = '(cannot be read here)'; });
  return box;
}

// The server's "channel:source,..." mapping (a source with , ; or " is quoted) as pairs.
function mappingPairs(text) {
  const pairs = [];
  let item = '', quoted = false;
  const flush = () => {
    const colon = item.indexOf(':');
    if (colon > 0) pairs.push([item.slice(0, colon), item.slice(colon + 1).replace(/^"(.*)"$/s, '$1')]);
    item = '';
  };
  for (const ch of text) {
    if (ch === '"') quoted = !quoted;
    if (ch === ',' && !quoted) flush(); else item += ch;
  }
  flush();
  return pairs;
}

// "read as mx←mag_x, my←mag_y; time in ms; extra columns: temp" from the upload's read_as.
function readAsText(readAs) {
  if (!readAs) return '';
  const parts = [];
  const columns = readAs.columns;
  if (columns && typeof columns === 'object' && Object.keys(columns).length) {
    parts.push(`columns ${Object.entries(columns).map(([k, v]) => `${k}←${v}`).join(', ')}`);
  } else if (typeof columns === 'string' && columns) {
    parts.push(`columns ${mappingPairs(columns).map(([k, v]) => `${k}←${v}`).join(', ')}`);
  }
  if (readAs.time_unit) parts.push(`time in ${readAs.time_unit}`);
  if (readAs.instance !== null && readAs.instance !== undefined) parts.push(`magnetometer instance ${readAs.instance}`);
  if (Array.isArray(readAs.extra_columns) && readAs.extra_columns.length) parts.push(`also kept: ${readAs.extra_columns.join(', ')}`);
  return parts.length ? `Read as: ${parts.join('; ')}.` : '';
}
