// Browser tests of the swinglab web UI against the real server: starts
// `swinglab serve` on a free loopback port with a temporary database, drives
// headless Debian Chromium with playwright-core, saves a screenshot per page.
// Prints "N passed, M failed" last and exits non-zero when a test fails.

import { execFile, spawn } from 'node:child_process';
import { mkdtempSync, mkdirSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { parseArgs, promisify } from 'node:util';
import { chromium } from 'playwright-core';
import Ajv2020 from 'ajv/dist/2020.js';
import addFormats from 'ajv-formats';
import { TABLE1, TUMBLE, badCsv, caseCsv, tumbleCsv } from './fixtures.mjs';

const { values: opts } = parseArgs({ options: { 'build-dir': { type: 'string' }, repo: { type: 'string' }, filter: { type: 'string' } } });
const buildDir = path.resolve(opts['build-dir']);
const repo = path.resolve(opts.repo);
const shotsDir = path.join(buildDir, 'screenshots');
mkdirSync(shotsDir, { recursive: true });

// Generous for a 2-core machine shared with compilers: waiting ends as soon as the page is ready.
const STARTUP_TIMEOUT_MS = 30_000;
const ANALYSIS_TIMEOUT_MS = 90_000;
const CHROMIUM = process.env.SWINGLAB_CHROMIUM || '/usr/bin/chromium';
// A laptop screen: the layout must work at this size.
const VIEWPORT = { width: 1366, height: 900 };
// A phone (iPhone 12–15 width): every page must stay usable at this size.
const PHONE = { width: 390, height: 844 };

// ---- server ---------------------------------------------------------------

function startServer(dbPath, extraArgs = []) {
  const exe = path.join(buildDir, 'cli', 'swinglab');
  const child = spawn(exe, ['serve', '--port', '0', '--db', dbPath, '--web-root', path.join(repo, 'web'), ...extraArgs], { stdio: ['ignore', 'pipe', 'pipe'] });
  let log = '';
  const onData = (chunk) => { log += chunk.toString(); };
  child.stderr.on('data', onData);
  return new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`server did not print its address within ${STARTUP_TIMEOUT_MS} ms:\n${log}`)), STARTUP_TIMEOUT_MS);
    child.on('exit', (code) => { clearTimeout(timer); reject(new Error(`server exited with ${code} before listening:\n${log}`)); });
    let out = '';
    child.stdout.on('data', (chunk) => {
      out += chunk.toString();
      onData(chunk);
      const m = out.match(/listening on (http:\/\/[^\s]+)/);
      if (m) {
        clearTimeout(timer);
        child.removeAllListeners('exit');
        resolve({ child, base: m[1].replace(/\/$/, ''), log: () => log });
      }
    });
  });
}

function stopServer(server) {
  return new Promise((resolve) => {
    if (server.child.exitCode !== null) return resolve();
    const kill = setTimeout(() => server.child.kill('SIGKILL'), 10_000);
    server.child.on('exit', () => { clearTimeout(kill); resolve(); });
    server.child.kill('SIGTERM');
  });
}

// ---- tiny test runner -----------------------------------------------------

const tests = [];
const test = (name, fn) => tests.push({ name, fn });

class AssertionError extends Error {}
function assert(condition, message) {
  if (!condition) throw new AssertionError(message);
}
function assertNear(actual, expected, tolerance, what) {
  assert(Number.isFinite(actual) && Math.abs(actual - expected) <= tolerance,
    `${what}: ${actual} is not within ${tolerance} of ${expected}`);
}

// ---- shared state between the tests (they run in order) -------------------

const ctx = { ids: {} };

async function api(pathname, init) {
  const r = await fetch(`${ctx.base}/api/v1${pathname}`, init);
  const text = await r.text();
  let body = text;
  try { body = JSON.parse(text); } catch { /* keep text */ }
  return { status: r.status, body };
}

async function shot(page, name) {
  await page.screenshot({ path: path.join(shotsDir, `${name}.png`), fullPage: true });
}

// Screenshots at laptop width (name.png) and at phone width (name-390.png).
async function shots(page, name) {
  await shot(page, name);
  await page.setViewportSize(PHONE);
  // Plotly redraws on the resize event; give it a frame or two.
  await page.waitForTimeout(400);
  await shot(page, `${name}-390`);
  await page.setViewportSize(VIEWPORT);
  await page.waitForTimeout(200);
}

// Uploads files through the Upload page; returns {name: li element handle}.
async function uploadThroughPage(page, files, metadata) {
  await page.goto(`${ctx.base}/upload`);
  await page.setInputFiles('#upload-files', files.map((f) => ({ name: f.name, mimeType: 'text/csv', buffer: Buffer.from(f.text) })));
  for (const [label, value] of Object.entries(metadata)) await page.getByLabel(label, { exact: true }).fill(value);
  await page.getByRole('button', { name: 'Upload', exact: true }).click();
}

// Waits until the upload of `name` reaches one of the final states; returns its state text.
async function uploadState(page, name, states) {
  const item = page.locator('li.upload').filter({ has: page.locator('.file-name', { hasText: name }) });
  await item.locator('.state').filter({ hasText: new RegExp(`^(${states.join('|')})$`) }).waitFor({ timeout: ANALYSIS_TIMEOUT_MS });
  return { item, state: await item.locator('.state').textContent(), logId: Number(await item.getAttribute('data-log-id')) };
}

// Number of drawn markers in a Plotly chart container.
const markerCount = (page, testid) => page.locator(`[data-testid="${testid}"] .scatterlayer path.point`).count();

// ---- tests ----------------------------------------------------------------

test('UploadShowsChartAndFittedFigures', async (page) => {
  const original = TABLE1.find((c) => c.name === 'original');
  await uploadThroughPage(page, [{ name: 'original.csv', text: caseCsv(original) }],
    { 'Case label': 'original', Session: 'table1', Device: 'sim-hmr3000', 'Tags (comma separated)': 'table1, simulated', Notes: 'Seed paper Table 1, original field' });
  const { state, logId } = await uploadState(page, 'original.csv', ['analysed', 'analysis failed', 'refused']);
  await shot(page, 'upload');
  assert(state === 'analysed', `upload ended "${state}"`);
  ctx.ids.original = logId;

  await page.getByRole('link', { name: `Open log #${logId}` }).click();
  await page.waitForURL(`**/logs/${logId}`);
  await page.locator('[data-testid="fit-figures"]').waitFor();
  await page.locator('[data-testid="scatter"] .main-svg').first().waitFor();
  const points = await markerCount(page, 'scatter');
  assert(points >= 2 * 200, `scatter shows ${points} markers, expected raw and compensated samples`);
  assert(await markerCount(page, 'heading-error') > 100, 'heading error chart has no points');
  assert(await page.locator('[data-testid="deviation-card"] tbody tr').count() === 24, 'deviation card is not 24 rows');
  assert((await page.title()).includes('original.csv'), `page title "${await page.title()}"`);
  // The log has a reference column, so the page scores the heading models and names one.
  const models = page.locator('[data-testid="model-comparison"]');
  const modelNames = await models.locator('tbody tr').evaluateAll((rows) => rows.map((r) => r.dataset.model));
  const expectedModels = ['none', 'ellipse', 'ellipsoid+tilt', 'ellipse+A-E', 'A-E'];
  assert(JSON.stringify(modelNames) === JSON.stringify(expectedModels), `model comparison rows ${modelNames}`);
  assert((await models.locator('tbody th').allTextContents()).some((t) => t.includes('(recommended)')), 'no model recommended');

  const result = await api(`/logs/${logId}/analysis`);
  assert(result.status === 200, `analysis answered ${result.status}`);
  const e = ellipseOf(result.body);
  for (const key of ['cx', 'cy', 'rx', 'ry']) {
    const text = await page.locator(`[data-testid="fit-figures"] tr[data-field="${key}"] td`).textContent();
    const shownText = text.split('±')[0].trim();
    const shown = Number(shownText);
    const decimals = (shownText.split('.')[1] ?? '').length;
    assert(decimals >= 1, `${key}: "${text}" has fewer decimals than Table 1`);
    assertNear(shown, e[key], 0.5 * 10 ** -decimals + 1e-9, `${key}: page shows ${text}, API has ${e[key]}`);
    const truth = { cx: original.cx, cy: original.cy, rx: Math.max(original.rx, original.ry), ry: Math.min(original.rx, original.ry) }[key];
    assertNear(shown, truth, 0.01 * original.rx, `${key} against the simulated truth`);
  }
  await shot(page, 'log-detail');
});

test('CompareClassifiesTable1Cases', async (page) => {
  assert(ctx.ids.original, 'needs the original upload of the first test');
  const cases = TABLE1.filter((c) => c.name !== 'original');
  await uploadThroughPage(page, cases.map((c) => ({ name: `${c.name}.csv`, text: caseCsv(c) })), { Session: 'table1', 'Tags (comma separated)': 'table1' });
  for (const c of cases) {
    const { state, logId } = await uploadState(page, `${c.name}.csv`, ['analysed', 'analysis failed', 'refused']);
    assert(state === 'analysed', `${c.name} ended "${state}"`);
    ctx.ids[c.name] = logId;
  }
  const ids = cases.map((c) => ctx.ids[c.name]);
  await page.goto(`${ctx.base}/compare?baseline=${ctx.ids.original}&logs=${ids.join(',')}`);
  await page.locator('[data-testid="comparison"] td.classification').first().waitFor();
  const expected = { hard1: /hard/i, hard2: /hard/i, soft1: /soft/i, soft2: /soft/i, combined: /combined/i };
  for (const c of cases) {
    const text = await page.locator(`[data-testid="comparison"] tr[data-log-id="${ctx.ids[c.name]}"] td.classification`).textContent();
    assert(expected[c.name].test(text), `${c.name} classified as "${text}"`);
    if (c.name.startsWith('hard')) assert(!/soft|combined/i.test(text), `${c.name} classified as "${text}"`);
    if (c.name.startsWith('soft')) assert(!/hard|combined/i.test(text), `${c.name} classified as "${text}"`);
  }
  await page.locator('[data-testid="compare-scatter"] .main-svg').first().waitFor();
  const points = await markerCount(page, 'compare-scatter');
  assert(points >= 6 * 100, `overlaid scatter shows ${points} markers`);
  const legend = await page.locator('[data-testid="compare-scatter"] .legend .traces').count();
  assert(legend >= 6, `overlaid scatter legend has ${legend} entries`);
  // Heading error before and after compensation, each with one trace per case.
  for (const chart of ['compare-heading-error-before', 'compare-heading-error']) {
    await page.locator(`[data-testid="${chart}"] .main-svg`).first().waitFor();
    assert(await markerCount(page, chart) >= 6 * 100, `${chart} shows too few markers`);
    const entries = await page.locator(`[data-testid="${chart}"] .legend .traces`).count();
    assert(entries === 6, `${chart} legend has ${entries} entries, expected one per case`);
  }
  // The table against the API: phi is "—" exactly where the fit says it is undetermined, with the reason.
  const cmp = await api('/comparisons', { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify({ baseline: ctx.ids.original, logs: ids }) });
  assert(cmp.status === 200, `comparison answered ${cmp.status}`);
  const rows = [{ log_id: ctx.ids.original, ellipse: cmp.body.baseline.ellipse }, ...cmp.body.cases];
  let undetermined = 0;
  for (const r of rows) {
    const tr = page.locator(`[data-testid="comparison"] tr[data-log-id="${r.log_id}"]`);
    const phi = (await tr.locator('td.phi').textContent()).trim();
    if (r.ellipse.phi_determined) {
      assert(phi === r.ellipse.phi_rad.toFixed(2), `log ${r.log_id}: φ shows "${phi}", API ${r.ellipse.phi_rad}`);
    } else {
      undetermined++;
      assert(phi === '—', `log ${r.log_id}: undetermined φ shows "${phi}"`);
      if (r.log_id !== ctx.ids.original) assert((await tr.locator('td.d-phi').textContent()) === '—', `log ${r.log_id}: Δφ is shown`);
      const reason = await page.locator(`[data-testid="phi-undetermined"] li[data-log-id="${r.log_id}"]`).textContent();
      assert(reason.includes(r.ellipse.phi_undetermined_reason), `log ${r.log_id}: reason "${reason}"`);
    }
    // Before and after error columns equal the log's own result.
    const result = (await api(`/logs/${r.log_id}/analysis`)).body;
    const beforeRms = Number(await tr.locator('td.error-before').textContent());
    const afterRms = Number(await tr.locator('td.error-after').textContent());
    assertNear(beforeRms, result.deviation.before.stats.absolute_rms_deg, 0.006, `log ${r.log_id} error before`);
    assertNear(afterRms, result.deviation.after.stats.absolute_rms_deg, 0.006, `log ${r.log_id} error after`);
  }
  // The near-circular original and hard-iron fits of Table 1 leave phi undetermined.
  assert(undetermined >= 3, `only ${undetermined} rows have φ undetermined`);
  const hard1 = page.locator(`[data-testid="comparison"] tr[data-log-id="${ctx.ids.hard1}"]`);
  assert(Number(await hard1.locator('td.error-before').textContent()) > 10 * Number(await hard1.locator('td.error-after').textContent()),
    'the magnet error before compensation is not much larger than after');
  await shots(page, 'compare');
});

test('CompareListsRefusedLogBesideTheOthers', async (page) => {
  assert(ctx.ids.original && ctx.ids.hard1, 'needs the Table 1 uploads of the first tests');
  // Every point on one line: stored, but the ellipse fit refuses it.
  const rows = ['t,mx,my'];
  for (let i = 0; i < 60; i++) rows.push(`${i},${10 * i},${20 * i}`);
  const created = await api('/logs?file_name=line.csv&session_id=refused-demo', { method: 'POST', headers: { 'content-type': 'text/csv' }, body: `${rows.join('\n')}\n` });
  // 200: the contract test may have stored the same bytes already (deduplicated).
  assert(created.status === 201 || created.status === 200, `upload answered ${created.status}`);
  const lineId = created.body.log.id;
  const deadline = Date.now() + ANALYSIS_TIMEOUT_MS;
  while ((await api(`/logs/${lineId}/analysis`)).status === 202 && Date.now() < deadline) await new Promise((r) => setTimeout(r, 100));
  const cmp = await api('/comparisons', { method: 'POST', headers: { 'content-type': 'application/json' }, body: JSON.stringify({ baseline: ctx.ids.original, logs: [ctx.ids.hard1, lineId] }) });
  assert(cmp.status === 200 && cmp.body.refused.length === 1, `comparison answered ${cmp.status} ${JSON.stringify(cmp.body.refused)}`);

  await page.goto(`${ctx.base}/compare?baseline=${ctx.ids.original}&logs=${ctx.ids.hard1},${lineId}`);
  await page.locator(`[data-testid="comparison"] tr[data-log-id="${ctx.ids.hard1}"] td.classification`).waitFor();
  assert(await page.locator(`[data-testid="comparison"] tr[data-log-id="${lineId}"]`).count() === 0, 'the refused log has a table row');
  const item = page.locator(`[data-testid="refused"] li[data-log-id="${lineId}"]`);
  const text = await item.textContent();
  assert(text.includes(`#${lineId} line.csv`) && text.includes(cmp.body.refused[0].message), `refused entry reads "${text}"`);
  assert(/hard/i.test(await page.locator(`tr[data-log-id="${ctx.ids.hard1}"] td.classification`).textContent()), 'hard1 is not classified');
  await page.locator('[data-testid="compare-heading-error"] .main-svg').first().waitFor();
  await shots(page, 'compare-refused');
  assert((await api(`/logs/${lineId}`, { method: 'DELETE' })).status === 204, 'could not delete the line log');
});

test('LogsPageFiltersAndSorts', async (page) => {
  await page.goto(`${ctx.base}/?session_id=table1&sort=file_name&order=asc`);
  await page.locator('table.data tbody tr').first().waitFor();
  const names = await page.locator('table.data tbody .log-name').allTextContents();
  const expected = TABLE1.map((c) => `${c.name}.csv`).sort();
  assert(JSON.stringify(names) === JSON.stringify(expected), `rows ${JSON.stringify(names)}`);
  assert((await page.locator('.pager').textContent()).includes('of 6'), 'pager does not show the total');
  await shot(page, 'logs');
  // Select two logs and follow "Compare selected": the first becomes the baseline.
  await page.getByLabel(`Select log ${ctx.ids.original}`).check();
  await page.getByLabel(`Select log ${ctx.ids.hard1}`).check();
  await page.getByRole('button', { name: 'Compare selected' }).click();
  await page.waitForURL(`**/compare?baseline=${ctx.ids.original}&logs=${ctx.ids.hard1}`);
  await page.locator('[data-testid="comparison"] td.classification').first().waitFor();
});

test('XssFileNameRendersAsText', async (page) => {
  const name = '<img src=x onerror=alert(1)>';
  const dialogs = [];
  page.on('dialog', (d) => { dialogs.push(d.message()); d.dismiss(); });
  const hard2 = TABLE1.find((c) => c.name === 'hard2');
  await uploadThroughPage(page, [{ name, text: caseCsv(hard2, { seed: 99 }) }], { Notes: '<script>alert(2)</script>', 'Tags (comma separated)': '<b>bold</b>' });
  const { state, logId } = await uploadState(page, name, ['analysed', 'analysis failed', 'refused']);
  assert(state === 'analysed', `upload ended "${state}"`);
  await shot(page, 'xss-upload');
  await page.goto(`${ctx.base}/?q=onerror`);
  const cell = page.locator(`tr[data-log-id="${logId}"] .log-name`);
  assert((await cell.textContent()) === name, 'the name is not shown as text in the logs table');
  await page.goto(`${ctx.base}/logs/${logId}`);
  await page.locator('.log-title').waitFor();
  assert((await page.locator('.log-title').textContent()) === name, 'the name is not shown as text on the detail page');
  assert(await page.locator('main img').count() === 0, 'an <img> element was injected');
  assert(await page.locator('main script, main b').count() === 0, 'markup from the notes or tags was injected');
  await page.locator('[data-testid="scatter"] .main-svg').first().waitFor();
  await shot(page, 'xss-detail');
  assert(dialogs.length === 0, `a dialog fired: ${dialogs.join(', ')}`);

  // Delete it through the Logs page after confirming in the page's own dialog.
  await page.goto(`${ctx.base}/?q=onerror`);
  await page.getByRole('button', { name: `Delete log ${logId}` }).click();
  await page.locator('dialog#confirm').waitFor();
  await page.locator('dialog#confirm button[value="ok"]').click();
  await page.locator(`tr[data-log-id="${logId}"]`).waitFor({ state: 'detached' });
  assert((await api(`/logs/${logId}`)).status === 404, 'the deleted log is still served');
});

test('XssUnitAndLabelsReachChartsAsText', async (page) => {
  // Plotly renders a subset of HTML in chart titles and legends. A unit holding a
  // link is refused at upload (units are a closed set); a case label holding one
  // is stored and must be drawn as its literal text.
  const unit = '<a href="https://evil.example">x</a>';
  const label = '<a href="https://evil.example/label">case & co</a>';
  const soft1 = TABLE1.find((c) => c.name === 'soft1');
  const refused = await api(`/logs?${new URLSearchParams({ unit, file_name: 'unit-xss.csv' })}`,
    { method: 'POST', headers: { 'content-type': 'text/csv' }, body: caseCsv(soft1, { seed: 76 }) });
  assert(refused.status === 422, `a hostile unit was answered ${refused.status}`);
  assert(refused.body.detail.includes('is not one of'), `refusal says "${refused.body.detail}"`);
  const query = new URLSearchParams({ unit: 'uT', case_label: label, file_name: 'unit-xss.csv' });
  const upload = async (params, seed) => {
    const created = await api(`/logs?${params}`, { method: 'POST', headers: { 'content-type': 'text/csv' }, body: caseCsv(soft1, { seed }) });
    // 200: the contract test may have stored the same bytes already (deduplicated).
  assert(created.status === 201 || created.status === 200, `upload answered ${created.status}`);
    const id = created.body.log.id;
    const deadline = Date.now() + ANALYSIS_TIMEOUT_MS;
    while ((await api(`/logs/${id}/analysis`)).status === 202 && Date.now() < deadline) await new Promise((r) => setTimeout(r, 100));
    return id;
  };
  const logId = await upload(query, 77);
  const baselineId = await upload(new URLSearchParams({ file_name: 'unit-xss-baseline.csv' }), 78);

  await page.goto(`${ctx.base}/logs/${logId}`);
  await page.locator('[data-testid="scatter"] .main-svg').first().waitFor();
  await shot(page, 'xss-unit-detail');
  assert(await page.locator('main a[href^="https://evil.example"]').count() === 0, 'a link from the label was injected');
  assert(await page.locator('[data-testid="scatter"] a').count() === 0, 'the scatter chart holds an <a> element');
  const xTitle = await page.locator('[data-testid="scatter"] .xtitle').textContent();
  assert(xTitle === 'mx (uT)', `x axis title shows "${xTitle}"`);
  const yTitle = await page.locator('[data-testid="scatter"] .ytitle').textContent();
  assert(yTitle === 'my (uT)', `y axis title shows "${yTitle}"`);

  await page.goto(`${ctx.base}/compare?baseline=${baselineId}&logs=${logId}`);
  await page.locator('[data-testid="compare-scatter"] .main-svg').first().waitFor();
  await shot(page, 'xss-unit-compare');
  assert(await page.locator('main a[href^="https://evil.example"]').count() === 0, 'a link from the case label was injected');
  const legend = await page.locator('[data-testid="compare-scatter"] .legend .legendtext').allTextContents();
  assert(legend.includes(`#${logId} ${label}`), `legend shows ${JSON.stringify(legend)}`);
  for (const id of [logId, baselineId]) assert((await api(`/logs/${id}`, { method: 'DELETE' })).status === 204, `could not delete log ${id}`);
});

test('BadFileShowsServerLineColumnError', async (page) => {
  const text = badCsv();
  await uploadThroughPage(page, [{ name: 'bad.csv', text }], {});
  const { state, item } = await uploadState(page, 'bad.csv', ['analysed', 'analysis failed', 'refused', 'queued']);
  assert(state === 'refused', `bad upload ended "${state}"`);
  const shown = await item.locator('[role="alert"]').textContent();
  // The server's own answer for the same bytes, to compare the wording.
  const form = new FormData();
  form.append('file', new Blob([text], { type: 'text/csv' }), 'bad.csv');
  const problem = await api('/logs', { method: 'POST', body: form });
  assert(problem.status >= 400 && problem.status < 500, `server answered ${problem.status}`);
  assert(typeof problem.body.detail === 'string' && shown.includes(problem.body.detail), `page shows "${shown}", server wrote "${problem.body.detail}"`);
  assert(/line 5/.test(shown), `no line number in "${shown}"`);
  assert(/column/i.test(shown), `no column in "${shown}"`);
  await shot(page, 'bad-file');
});

test('ReprocessShowsProgressToTheEnd', async (page) => {
  await page.goto(`${ctx.base}/reprocess`);
  await page.getByLabel('Session', { exact: true }).fill('table1');
  await page.getByRole('button', { name: 'Start reprocessing' }).click();
  await page.waitForURL(/\/reprocess\?job=\d+/);
  const state = page.locator('[data-testid="job-state"]');
  await state.filter({ hasText: /^(succeeded|failed)/ }).waitFor({ timeout: ANALYSIS_TIMEOUT_MS });
  const text = await state.textContent();
  assert(/^succeeded: 6 of 6 logs$/.test(text), `job ended "${text}"`);
  assert(await page.locator('progress').evaluate((p) => p.value === p.max), 'progress bar is not full');
  await shot(page, 'reprocess');
});

// The page's signed figure (format.js signed()): "+1.2", "−0.4".
const signedText = (v, digits = 1) => `${v >= 0 ? '+' : '−'}${Math.abs(v).toFixed(digits)}`;

// Number of pages of a PDF written by Chromium (one /Type /Page object per page).
const pdfPages = (pdf) => (pdf.toString('latin1').match(/\/Type\s*\/Page(?![s\w])/g) ?? []).length;

test('ReportPrintsOnOneA4Page', async (page) => {
  assert(ctx.ids.hard1, 'needs the Table 1 uploads of the first tests');
  const id = ctx.ids.hard1;
  const result = (await api(`/logs/${id}/analysis`)).body;
  const before = result.deviation.before, after = result.deviation.after;
  await page.goto(`${ctx.base}/logs/${id}`);
  await page.getByRole('link', { name: 'Deviation card and adjustment report (print)' }).click();
  await page.waitForURL(`**/logs/${id}/report`);
  const card = page.locator('[data-testid="report-card"] tbody tr');
  await card.first().waitFor();
  assert(await card.count() === 24, `the card has ${await card.count()} rows, expected one per 15°`);
  for (let i = 0; i < 24; i++) {
    const cells = await card.nth(i).locator('td').allTextContents();
    assert(cells[0] === `${String(after.card[i].heading_deg).padStart(3, '0')}°`, `row ${i} heading "${cells[0]}"`);
    assert(cells[1] === signedText(before.card[i].deviation_deg), `row ${i} before "${cells[1]}", API ${before.card[i].deviation_deg}`);
    assert(cells[2] === signedText(after.card[i].deviation_deg), `row ${i} after "${cells[2]}", API ${after.card[i].deviation_deg}`);
  }
  const report = page.locator('[data-testid="report"]');
  const text = await report.textContent();
  for (const want of ['table1', `#${id} hard1.csv`, 'Adjusted by', 'Signature']) assert(text.includes(want), `the report lacks "${want}"`);
  // Pass/fail at the default ±1° and at ±0.1°, from the API's cards.
  const maxAbs = (rows) => Math.max(...rows.map((r) => Math.abs(r.deviation_deg)));
  const checkVerdict = async (tolerance) => {
    const cells = await page.locator('[data-testid="verdict"] tr[data-field="verdict"] td').allTextContents();
    const expect = (rows) => `${maxAbs(rows) <= tolerance ? 'PASS' : 'FAIL'} (largest ${maxAbs(rows).toFixed(1)}° against ±${tolerance.toFixed(1)}°)`;
    assert(cells[0] === expect(before.card), `before verdict "${cells[0]}" at ±${tolerance}°`);
    assert(cells[1] === expect(after.card), `after verdict "${cells[1]}" at ±${tolerance}°`);
  };
  await checkVerdict(1);
  assert(maxAbs(before.card) > 1, 'the magnet case should fail before compensation');
  // Guidance: the magnet shows in B and C; each row carries the coefficient's sign.
  const coefficients = before.coefficients;
  for (const key of ['A', 'B', 'C', 'D', 'E']) {
    const row = page.locator(`[data-testid="guidance"] tr[data-coefficient="${key}"]`);
    const value = await row.locator('td').first().textContent();
    const v = coefficients[key.toLowerCase()];
    assert(value === `${signedText(v)}° (${v >= 0 ? 'E' : 'W'})`, `${key} shows "${value}", API ${v}`);
    const action = await row.locator('td.action').textContent();
    if (Math.abs(v) > 0.25) assert(action.includes(`by ${signedText(v)}°`), `${key} action "${action}" lacks the correction ${signedText(v)}°`);
    else assert(action.includes('no correction needed'), `${key} action "${action}"`);
  }
  const biggest = Math.max(Math.abs(coefficients.b), Math.abs(coefficients.c));
  assert(biggest > 5, `a hard-iron swing should have a large B or C, got ${biggest}`);
  await shots(page, 'report');

  // The tolerance is a setting: kept across pages, re-evaluated at once.
  await page.getByLabel('Tolerance (± deg)').fill('0.1');
  await page.getByLabel('Tolerance (± deg)').dispatchEvent('change');
  await checkVerdict(0.1);
  await page.reload();
  await page.locator('[data-testid="verdict"]').waitFor();
  await checkVerdict(0.1);
  await page.getByLabel('Tolerance (± deg)').fill('1');
  await page.getByLabel('Tolerance (± deg)').dispatchEvent('change');
  await checkVerdict(1);

  await page.emulateMedia({ media: 'print' });
  await shot(page, 'report-print');
  const pdf = await page.pdf({ format: 'A4', printBackground: true, preferCSSPageSize: true });
  await page.emulateMedia({ media: 'screen' });
  writeFileSync(path.join(shotsDir, 'report.pdf'), pdf);
  assert(pdfPages(pdf) === 1, `the printed report has ${pdfPages(pdf)} pages, expected 1 A4 page`);
});

test('GaussScaleFiguresAndPlainMessages', async (page) => {
  // The original case with a field of radius ~0.2 (gauss): figures keep their digits.
  const original = TABLE1.find((c) => c.name === 'original');
  const created = await api('/logs?file_name=gauss.csv&unit=gauss', { method: 'POST', headers: { 'content-type': 'text/csv' }, body: caseCsv(original, { seed: 31, scale: 1 / 30000 }) });
  // 200: the contract test may have stored the same bytes already (deduplicated).
  assert(created.status === 201 || created.status === 200, `upload answered ${created.status}`);
  const id = created.body.log.id;
  const deadline = Date.now() + ANALYSIS_TIMEOUT_MS;
  let result;
  while ((result = await api(`/logs/${id}/analysis`)).status === 202 && Date.now() < deadline) await new Promise((r) => setTimeout(r, 100));
  assert(result.status === 200, `analysis answered ${result.status}`);
  const e = ellipseOf(result.body);
  assert(e.rx > 0.1 && e.rx < 0.3, `radius ${e.rx} is not gauss-sized`);
  await page.goto(`${ctx.base}/logs/${id}`);
  await page.locator('[data-testid="fit-figures"]').waitFor();
  for (const key of ['cx', 'cy', 'rx', 'ry']) {
    const text = await page.locator(`[data-testid="fit-figures"] tr[data-field="${key}"] td`).textContent();
    const [value, sigma] = text.split('±').map((t) => t.trim());
    // Five significant digits of the radius: 0.21657, so Cx −0.0095934 reads −0.00959.
    const decimals = (value.split('.')[1] ?? '').length;
    assert(decimals >= 5, `${key} shows "${text}"`);
    assertNear(Number(value), e[key], 0.5 * 10 ** -decimals + 1e-12, `${key} shows "${text}", API ${e[key]}`);
    assert(Number(sigma) > 0, `${key}: the uncertainty reads "${sigma}"`);
  }
  // Warnings are each their message once, in plain text, without the internal code.
  const warnings = result.body.warnings ?? [];
  const shown = await page.locator('section.warnings li').allTextContents();
  assert(JSON.stringify(shown) === JSON.stringify(warnings.map((w) => w.message)), `warnings shown ${JSON.stringify(shown)}`);
  // A direction just below 360° reads 0°.
  const angles = await page.evaluate(async () => {
    const f = await import('/js/format.js');
    return [f.angle(359.999, 2), f.angle(-0.001, 2), f.angle(360, 1), f.angle(12.345, 2), f.angle(-90, 0)];
  });
  assert(JSON.stringify(angles) === JSON.stringify(['0.00', '0.00', '0.0', '12.35', '270']), `angle() gives ${JSON.stringify(angles)}`);
  const zero = await page.locator('p.muted', { hasText: 'Reference heading' }).textContent();
  assert(!/360\.00°/.test(zero), `reference line reads "${zero}"`);
  await shots(page, 'gauss-detail');

  // A refused analysis: its message once, without the kind in front.
  const rows = ['t,mx,my'];
  for (let i = 0; i < 60; i++) rows.push(`${i},${10 * i},${20 * i}`);
  const line = await api('/logs?file_name=line-detail.csv', { method: 'POST', headers: { 'content-type': 'text/csv' }, body: `${rows.join('\n')}\n` });
  assert(line.status === 201, `line upload answered ${line.status}`);
  let refused;
  while ((refused = await api(`/logs/${line.body.log.id}/analysis`)).status === 202 && Date.now() < deadline) await new Promise((r) => setTimeout(r, 100));
  assert(refused.status === 422, `the line log answered ${refused.status}`);
  const [kind, ...rest] = refused.body.detail.split(': ');
  const message = rest.join(': ');
  await page.goto(`${ctx.base}/logs/${line.body.log.id}`);
  const alert = page.locator('.analysis [role="alert"]');
  await alert.waitFor();
  const detail = await alert.locator('.problem-detail').textContent();
  assert(detail === message, `the refusal reads "${detail}", expected "${message}"`);
  const body = await page.locator('main').textContent();
  assert(!body.includes(`${kind}:`), `the internal kind "${kind}:" is shown`);
  assert(body.split(message).length === 2, 'the refusal message is shown more than once');
  await shots(page, 'refused-detail');
  for (const logId of [id, line.body.log.id]) assert((await api(`/logs/${logId}`, { method: 'DELETE' })).status === 204, `could not delete log ${logId}`);
});

test('PhoneLayoutAt390', async (page) => {
  assert(ctx.ids.original && ctx.ids.hard1, 'needs the Table 1 uploads of the first tests');
  await page.setViewportSize(PHONE);
  const others = Object.entries(ctx.ids).filter(([name]) => name !== 'original').map(([, id]) => id);
  const pages = [['logs', '/'], ['upload', '/upload'], ['detail', `/logs/${ctx.ids.hard1}`],
    ['compare', `/compare?baseline=${ctx.ids.original}&logs=${others.join(',')}`], ['reprocess', '/reprocess'],
    ['report', `/logs/${ctx.ids.hard1}/report`]];
  for (const [name, url] of pages) {
    await page.goto(`${ctx.base}${url}`);
    await page.locator('[data-testid="access-state"]').waitFor();
    if (name === 'detail' || name === 'compare') await page.locator('.chart .main-svg').first().waitFor();
    if (name === 'logs') await page.locator('table.data tbody tr').first().waitFor();
    if (name === 'report') await page.locator('[data-testid="report-card"]').waitFor();
    await page.waitForTimeout(300);
    // Nothing wider than the screen: the page never scrolls sideways.
    const width = await page.evaluate(() => document.documentElement.scrollWidth);
    assert(width <= PHONE.width, `${name}: the page is ${width} px wide at ${PHONE.width} px`);
    // Every nav link and the access state lie inside the dark header band, on screen.
    const header = await page.locator('header.top').boundingBox();
    for (const item of await page.locator('header.top a[data-nav], [data-testid="access-state"]').all()) {
      const box = await item.boundingBox();
      assert(box.x >= 0 && box.x + box.width <= PHONE.width && box.y >= header.y && box.y + box.height <= header.y + header.height,
        `${name}: "${await item.textContent()}" lies outside the header (${JSON.stringify(box)} in ${JSON.stringify(header)})`);
    }
    // Wide tables scroll inside their box instead of being clipped.
    for (const table of await page.locator('main table.data').all()) {
      const fits = await table.evaluate((t) => {
        const box = t.closest('.table-box');
        const r = t.getBoundingClientRect();
        return r.right <= window.innerWidth + 0.5 || (box && getComputedStyle(box).overflowX === 'auto');
      });
      assert(fits, `${name}: a table is clipped without a scroll box`);
    }
    // Charts fit the screen, and no mode bar covers a chart title.
    for (const chart of await page.locator('.chart').all()) {
      const box = await chart.boundingBox();
      if (!box) continue;
      assert(box.x >= 0 && box.x + box.width <= PHONE.width + 0.5, `${name}: a chart is ${box.width} px wide`);
      const title = await chart.locator('.gtitle').boundingBox();
      await chart.hover();
      const bar = await chart.locator('.modebar').boundingBox();
      if (title && bar) {
        const overlap = title.x < bar.x + bar.width && bar.x < title.x + title.width && title.y < bar.y + bar.height && bar.y < title.y + title.height;
        assert(!overlap, `${name}: the mode bar ${JSON.stringify(bar)} covers the title ${JSON.stringify(title)}`);
      }
    }
    await shot(page, `phone-${name}`);
  }
  // The comparison's classification column is reachable by scrolling its box.
  await page.goto(`${ctx.base}/compare?baseline=${ctx.ids.original}&logs=${ctx.ids.hard1}`);
  const cell = page.locator(`[data-testid="comparison"] tr[data-log-id="${ctx.ids.hard1}"] td.classification`);
  await cell.waitFor();
  await cell.scrollIntoViewIfNeeded();
  const box = await cell.boundingBox();
  assert(box.x >= 0 && box.x + box.width <= PHONE.width, `the classification cell stays off screen: ${JSON.stringify(box)}`);
  // Charts follow a change of width (Plotly's responsive mode).
  await page.locator('[data-testid="compare-scatter"] .main-svg').first().waitFor();
  const narrow = await page.locator('[data-testid="compare-scatter"] .main-svg').first().evaluate((svg) => svg.getBoundingClientRect().width);
  await page.setViewportSize(VIEWPORT);
  await page.waitForTimeout(600);
  const wide = await page.locator('[data-testid="compare-scatter"] .main-svg').first().evaluate((svg) => svg.getBoundingClientRect().width);
  assert(wide > narrow * 2, `the chart did not grow with the window: ${narrow} → ${wide} px`);
});

test('LogsListShowsOutcomesAndReprocessNamesFailures', async (page) => {
  const original = TABLE1.find((c) => c.name === 'original');
  const rows = ['t,mx,my'];
  for (let i = 0; i < 60; i++) rows.push(`${i},${10 * i},${20 * i}`);
  const uploads = [['outcome-good.csv', caseCsv(original, { seed: 41 })], ['outcome-line.csv', `${rows.join('\n')}\n`]];
  const ids = [];
  for (const [name, body] of uploads) {
    const created = await api(`/logs?file_name=${name}&session_id=outcomes`, { method: 'POST', headers: { 'content-type': 'text/csv' }, body });
    assert(created.status === 201, `${name}: upload answered ${created.status}`);
    ids.push(created.body.log.id);
  }
  const deadline = Date.now() + ANALYSIS_TIMEOUT_MS;
  const settled = async (id) => {
    let r;
    while ((r = await api(`/logs/${id}/analysis`)).status === 202 && Date.now() < deadline) await new Promise((res) => setTimeout(res, 100));
    return r;
  };
  const [good, bad] = [await settled(ids[0]), await settled(ids[1])];
  assert(good.status === 200 && bad.status === 422, `analyses answered ${good.status} and ${bad.status}`);
  const message = bad.body.detail.split(': ').slice(1).join(': ');

  await page.goto(`${ctx.base}/?session_id=outcomes&sort=id&order=asc`);
  await page.locator('table.data tbody tr').first().waitFor();
  const goodRow = page.locator(`tr[data-log-id="${ids[0]}"]`);
  assert(await goodRow.locator('td.outcome').textContent() === 'analysed', 'the good log is not shown as analysed');
  const rms = await goodRow.locator('td.rms-after').textContent();
  assert(rms === good.body.deviation.after.stats.absolute_rms_deg.toFixed(2), `RMS after shows "${rms}", API ${good.body.deviation.after.stats.absolute_rms_deg}`);
  assert(Number(await goodRow.locator('td.warnings-count').textContent()) === good.body.warnings.length, 'warnings count differs from the API');
  const badRow = page.locator(`tr[data-log-id="${ids[1]}"]`);
  assert(await badRow.locator('td.outcome').textContent() === 'refused', 'the line log is not shown as refused');
  assert(await badRow.locator('td.outcome').getAttribute('title') === message, 'the refused cell does not carry the reason');
  await shots(page, 'logs-outcomes');
  // The status filter keeps only the refused row.
  await page.getByLabel('Analysis status', { exact: true }).selectOption('refused');
  await page.getByRole('button', { name: 'Apply', exact: true }).click();
  await page.waitForURL(/status=refused/);
  await page.locator(`tr[data-log-id="${ids[0]}"]`).waitFor({ state: 'detached' });
  const shownIds = await page.locator('table.data tbody tr').evaluateAll((trs) => trs.map((tr) => Number(tr.dataset.logId)));
  assert(JSON.stringify(shownIds) === JSON.stringify([ids[1]]), `status=refused shows logs ${shownIds}`);

  await page.goto(`${ctx.base}/reprocess`);
  await page.getByLabel('Session', { exact: true }).fill('outcomes');
  await page.getByRole('button', { name: 'Start reprocessing' }).click();
  await page.waitForURL(/\/reprocess\?job=\d+/);
  const state = page.locator('[data-testid="job-state"]');
  await state.filter({ hasText: /^(succeeded|failed)/ }).waitFor({ timeout: ANALYSIS_TIMEOUT_MS });
  assert(await state.textContent() === 'succeeded: 2 of 2 logs, 1 failed', `job ended "${await state.textContent()}"`);
  const failed = page.locator(`[data-testid="failed-logs"] li[data-log-id="${ids[1]}"]`);
  await failed.waitFor();
  assert(await failed.textContent() === `#${ids[1]} outcome-line.csv: ${message}`, `failed entry reads "${await failed.textContent()}"`);
  assert(await page.locator('[data-testid="failed-logs"] li').count() === 1, 'more than the one refused log is listed');
  await shots(page, 'reprocess-failures');
  for (const id of ids) assert((await api(`/logs/${id}`, { method: 'DELETE' })).status === 204, `could not delete log ${id}`);
});

// Uploads a CSV through the API; returns the new log's id.
async function uploadCsv(params, body) {
  const created = await api(`/logs?${new URLSearchParams(params)}`, { method: 'POST', headers: { 'content-type': 'text/csv' }, body });
  assert(created.status === 201, `${params.file_name}: upload answered ${created.status}: ${JSON.stringify(created.body)}`);
  return created.body.log.id;
}

// Polls the analysis of a log until it is no longer queued; returns the last answer.
async function settledAnalysis(id) {
  const deadline = Date.now() + ANALYSIS_TIMEOUT_MS;
  let r;
  while ((r = await api(`/logs/${id}/analysis`)).status === 202 && Date.now() < deadline) await new Promise((res) => setTimeout(res, 100));
  return r;
}

test('MetadataIsEditedOnTheLogPage', async (page) => {
  const original = TABLE1.find((c) => c.name === 'original');
  const id = await uploadCsv({ file_name: 'edit-me.csv', case_label: 'original', device_id: 'dev-a' }, caseCsv(original, { seed: 51 }));
  await page.goto(`${ctx.base}/logs/${id}`);
  await page.getByRole('button', { name: 'Edit metadata' }).click();
  const form = page.getByRole('form', { name: 'Edit metadata' });
  assert(await form.getByLabel('Device', { exact: true }).inputValue() === 'dev-a', 'the editor does not start from the stored device');
  // Cancel changes nothing.
  await form.getByLabel('Case label', { exact: true }).fill('cancelled');
  await form.getByRole('button', { name: 'Cancel' }).click();
  assert((await api(`/logs/${id}`)).body.log.case_label === 'original', 'cancel changed the stored case label');
  await page.getByRole('button', { name: 'Edit metadata' }).click();
  await form.getByLabel('Case label', { exact: true }).fill('hard1');
  await form.getByLabel('File name', { exact: true }).fill('renamed.csv');
  await form.getByLabel('Tags (comma separated)', { exact: true }).fill('yard, after repair');
  await form.getByRole('button', { name: 'Save metadata' }).click();
  await page.locator('.log-title', { hasText: 'renamed.csv' }).waitFor();
  const stored = (await api(`/logs/${id}`)).body.log;
  assert(stored.case_label === 'hard1' && stored.file_name === 'renamed.csv' && stored.device_id === 'dev-a',
    `stored metadata after the edit: ${JSON.stringify(stored)}`);
  assert(JSON.stringify(stored.tags) === JSON.stringify(['after repair', 'yard']) || JSON.stringify(stored.tags) === JSON.stringify(['yard', 'after repair']),
    `stored tags ${JSON.stringify(stored.tags)}`);
  const shown = await page.locator('dl.meta').textContent();
  assert(shown.includes('hard1') && shown.includes('yard'), `the page does not show the saved metadata: ${shown}`);
  await shots(page, 'metadata-edited');
  assert((await api(`/logs/${id}`, { method: 'DELETE' })).status === 204, 'could not delete the log');
});

test('OutliersAreMarkedOnTheScatter', async (page) => {
  const original = TABLE1.find((c) => c.name === 'original');
  // Every 60th sample is pushed out to 1.5 times its distance from the centre:
  // twelve gross outliers that the robust fit must give zero weight.
  const lines = caseCsv(original, { seed: 61 }).trimEnd().split('\n');
  const spiked = [];
  for (let i = 1; i < lines.length; i += 60) {
    const [t, mx, my, ref] = lines[i].split(',');
    const x = original.cx + 1.5 * (Number(mx) - original.cx), y = original.cy + 1.5 * (Number(my) - original.cy);
    lines[i] = [t, x.toFixed(2), y.toFixed(2), ref].join(',');
    spiked.push(i);
  }
  const id = await uploadCsv({ file_name: 'outliers.csv' }, `${lines.join('\n')}\n`);
  const result = await settledAnalysis(id);
  assert(result.status === 200, `analysis answered ${result.status}: ${JSON.stringify(result.body).slice(0, 300)}`);
  const count = result.body.fit.outlier_count;
  assert(count === spiked.length, `the fit gave ${count} outliers, ${spiked.length} were planted`);
  await page.goto(`${ctx.base}/logs/${id}`);
  await page.locator('[data-testid="scatter"] .main-svg').first().waitFor();
  const shownCount = await page.locator('[data-testid="fit-figures"] tr[data-field="outliers"] td').textContent();
  assert(Number(shownCount) === count, `the figures show ${shownCount} outliers`);
  const legend = await page.locator('[data-testid="scatter"] .legendtext').allTextContents();
  const entry = legend.find((t) => t.startsWith('outliers, not fitted'));
  assert(entry, `no outlier trace in the legend: ${legend.join(' | ')}`);
  const withSeries = await api(`/logs/${id}/analysis?include=series`);
  const drawn = withSeries.body.series.outlier.filter(Boolean).length;
  assert(entry === `outliers, not fitted (${drawn} drawn)`, `legend "${entry}", series flags ${drawn}`);
  await shots(page, 'outliers');
  assert((await api(`/logs/${id}`, { method: 'DELETE' })).status === 204, 'could not delete the log');
});

test('ReprocessPreviewsTheMatchAndSendsParameters', async (page) => {
  const original = TABLE1.find((c) => c.name === 'original');
  const ids = [];
  for (const seed of [71, 72, 73]) ids.push(await uploadCsv({ file_name: `preview-${seed}.csv`, session_id: 'preview' }, caseCsv(original, { seed })));
  await page.goto(`${ctx.base}/reprocess`);
  const preview = page.locator('[data-testid="reprocess-preview"]');
  await page.getByLabel('Session', { exact: true }).fill('preview');
  await preview.filter({ hasText: /^3 stored logs match/ }).waitFor();
  await page.getByLabel('Session', { exact: true }).fill('no-such-session');
  await preview.filter({ hasText: /^0 stored logs match/ }).waitFor();
  await page.getByLabel('Session', { exact: true }).fill('preview');
  await preview.filter({ hasText: /^3 stored logs match/ }).waitFor();
  await page.getByLabel('Reference heading', { exact: true }).selectOption('uniform_rotation');
  const posted = page.waitForRequest((r) => r.method() === 'POST' && r.url().endsWith('/api/v1/reprocess'));
  await page.getByRole('button', { name: 'Start reprocessing' }).click();
  const body = (await posted).postDataJSON();
  assert(JSON.stringify(body) === JSON.stringify({ filter: { session_id: 'preview' }, parameters: { reference_mode: 'uniform_rotation' } }),
    `the page posted ${JSON.stringify(body)}`);
  await page.waitForURL(/\/reprocess\?job=\d+/);
  const state = page.locator('[data-testid="job-state"]');
  await state.filter({ hasText: /^(succeeded|failed)/ }).waitFor({ timeout: ANALYSIS_TIMEOUT_MS });
  assert(await state.textContent() === 'succeeded: 3 of 3 logs', `job ended "${await state.textContent()}"`);
  await shots(page, 'reprocess-preview');
  for (const id of ids) assert((await api(`/logs/${id}`, { method: 'DELETE' })).status === 204, `could not delete log ${id}`);
});

test('UploadGivesEachFileItsOwnCaseLabel', async (page) => {
  const original = TABLE1.find((c) => c.name === 'original');
  await page.goto(`${ctx.base}/upload`);
  const files = [['per-file-a.csv', 81], ['per-file-b.csv', 82], ['per-file-c.csv', 83]];
  await page.setInputFiles('#upload-files', files.map(([name, seed]) => ({ name, mimeType: 'text/csv', buffer: Buffer.from(caseCsv(original, { seed })) })));
  await page.getByLabel('Case label of per-file-a.csv').fill('hard1');
  await page.getByLabel('Case label of per-file-b.csv').fill('soft2');
  await page.getByLabel('Case label', { exact: true }).fill('original');
  await page.getByLabel('Session', { exact: true }).fill('per-file');
  await page.getByRole('button', { name: 'Upload', exact: true }).click();
  const labels = {};
  for (const [name] of files) {
    const { logId } = await uploadState(page, name, ['analysed', 'analysis failed', 'refused', 'queued']);
    labels[name] = (await api(`/logs/${logId}`)).body.log.case_label;
  }
  assert(labels['per-file-a.csv'] === 'hard1' && labels['per-file-b.csv'] === 'soft2' && labels['per-file-c.csv'] === 'original',
    `stored case labels ${JSON.stringify(labels)}`);
  await shot(page, 'upload-per-file');
  const list = await api('/logs?session_id=per-file');
  for (const log of list.body.items) assert((await api(`/logs/${log.id}`, { method: 'DELETE' })).status === 204, `could not delete log ${log.id}`);
});

test('FleetAndDevicePagesShowTheHistoryWithTheChange', async (page) => {
  const original = TABLE1.find((c) => c.name === 'original');
  // A hard-iron shift of 2 % of the field from the fourth swing on.
  const shift = 0.02 * (original.rx + original.ry) / 2;
  const ids = [];
  for (let i = 0; i < 5; i++) {
    const vehicle = i < 3 ? original : { ...original, cx: original.cx + 0.6 * shift, cy: original.cy + 0.8 * shift };
    ids.push(await uploadCsv({ file_name: `van-${i}.csv`, device_id: 'web-van', case_label: 'annual' }, caseCsv(vehicle, { seed: 90 + i })));
  }
  for (const id of ids) assert((await settledAnalysis(id)).status === 200, `log ${id} was not analysed`);
  const history = await api('/devices/web-van/history');
  assert(history.status === 200, `history answered ${history.status}`);
  const flaggedIds = history.body.items.filter((s) => s.change?.changed).map((s) => s.log_id);
  assert(JSON.stringify(flaggedIds) === JSON.stringify([ids[3]]), `the API flags ${JSON.stringify(flaggedIds)}, expected [${ids[3]}]`);

  await page.goto(`${ctx.base}/devices`);
  const row = page.locator('tr[data-device="web-van"]');
  await row.waitFor();
  assert(await row.locator('td.due-state').textContent() === 'no', `web-van due state "${await row.locator('td.due-state').textContent()}"`);
  await shots(page, 'fleet');
  await row.getByRole('link', { name: 'web-van' }).click();
  await page.waitForURL('**/devices/web-van');
  await page.locator('[data-testid="centre-track"] .main-svg').first().waitFor();
  assert(await page.locator('table[aria-label="Swings of the device"] tbody tr').count() === 5, 'the swings table is not 5 rows');
  const changedRow = page.locator(`tr[data-log-id="${ids[3]}"]`);
  assert(await changedRow.getAttribute('class') === 'changed', 'the step swing is not marked changed');
  assert(await changedRow.locator('td.change').textContent() === `hard iron (against #${ids[2]})`,
    `change cell "${await changedRow.locator('td.change').textContent()}"`);
  for (const testid of ['centre-track', 'rms-over-time', 'smith-over-time']) {
    const legend = await page.locator(`[data-testid="${testid}"] .legendtext`).allTextContents();
    assert(legend.includes('calibration changed'), `${testid} does not mark the change: ${legend.join(' | ')}`);
  }
  assert(await markerCount(page, 'centre-track') === 5, `centre track draws ${await markerCount(page, 'centre-track')} swings`);
  await shots(page, 'device-history');
  for (const id of ids) assert((await api(`/logs/${id}`, { method: 'DELETE' })).status === 204, `could not delete log ${id}`);
});

test('UploadReadsAMappedFileAndShowsHowItWasRead', async (page) => {
  const original = TABLE1.find((c) => c.name === 'original');
  // The same swing with a logger's own column names, which no alias covers.
  const lines = caseCsv(original, { seed: 95 }).trimEnd().split('\n');
  lines[0] = 'time_ms,field_a,field_b,ref_deg';
  const body = lines.map((line, i) => {
    if (i === 0) return line;
    const [t, ...rest] = line.split(',');
    return [(Number(t) * 1000).toFixed(0), ...rest].join(',');
  }).join('\n');
  await page.goto(`${ctx.base}/upload`);
  await page.setInputFiles('#upload-files', [{ name: 'mapped.csv', mimeType: 'text/csv', buffer: Buffer.from(`${body}\n`) }]);
  await page.locator('li >> text=First lines').click();
  const preview = await page.locator('[data-testid="file-preview"]').textContent();
  assert(preview.split('\n')[0] === 'time_ms,field_a,field_b,ref_deg' && preview.split('\n').length === 5, `preview shows "${preview}"`);
  await page.getByLabel('Column mapping', { exact: true }).fill('t:time_ms,mx:field_a,my:field_b,heading_ref:ref_deg');
  await page.getByLabel('Time unit', { exact: true }).selectOption('ms');
  await page.getByLabel('Field unit', { exact: true }).selectOption('counts');
  await page.getByLabel('Reference heading', { exact: true }).selectOption('column');
  await page.getByRole('button', { name: 'Upload', exact: true }).click();
  const { state, item, logId } = await uploadState(page, 'mapped.csv', ['analysed', 'analysis failed', 'refused']);
  assert(state === 'analysed', `the mapped upload ended "${state}": ${await item.textContent()}`);
  const readAs = await item.locator('.read-as').textContent();
  assert(readAs.includes('mx←field_a') && readAs.includes('time in ms'), `read-as line "${readAs}"`);
  const log = (await api(`/logs/${logId}`)).body.log;
  assert(log.unit === 'counts', `stored unit "${log.unit}"`);
  const result = await settledAnalysis(logId);
  const e = result.body.ellipse;
  assertNear(e.cx, original.cx, 0.01 * original.rx, 'cx of the mapped file');
  const mode = result.body.parameters?.reference_mode ?? result.body.reference?.mode;
  assert(mode === 'column', `the upload's reference choice reached the analysis as "${mode}"`);
  await shot(page, 'upload-mapped');
  assert((await api(`/logs/${logId}`, { method: 'DELETE' })).status === 204, 'could not delete the log');
});

test('OpenApiLintsCleanUnderRedoclyRecommendedRules', async () => {
  // The document the running server serves, linted as fleet tooling would
  // (pinned @redocly/cli, its recommended rules): no errors and no warnings.
  const served = await api('/openapi.json');
  assert(served.status === 200, `openapi.json answered ${served.status}`);
  const dir = mkdtempSync(path.join(tmpdir(), 'swinglab-openapi-'));
  const file = path.join(dir, 'openapi.json');
  writeFileSync(file, JSON.stringify(served.body, null, 2));
  const redocly = path.join(path.dirname(new URL(import.meta.url).pathname), 'node_modules', '.bin', 'redocly');
  const env = { ...process.env, REDOCLY_TELEMETRY: 'off', REDOCLY_SUPPRESS_UPDATE_NOTICE: 'true' };
  let stdout = '';
  try {
    ({ stdout } = await promisify(execFile)(redocly, ['lint', file, '--format=json'], { env, maxBuffer: 16 << 20 }));
  } catch (error) {
    stdout = error.stdout ?? '';  // a non-zero exit still prints the report
  } finally {
    rmSync(dir, { recursive: true, force: true });
  }
  const report = JSON.parse(stdout);
  const found = report.problems.map((p) => `${p.severity} ${p.ruleId}: ${p.message}`);
  assert(report.totals.errors === 0 && report.totals.warnings === 0, `redocly lint: ${found.join(' | ')}`);
});

// ---- the contract: every answer against the served OpenAPI document --------

// A validator of the served document's schemas: components/schemas become
// $defs of one schema (so their "#/components/schemas/X" references resolve),
// strict mode on, so a keyword ajv does not know is an error too.
function contractValidator(doc) {
  const rewrite = (value) => JSON.parse(JSON.stringify(value).replaceAll('"#/components/schemas/', '"swinglab-api#/$defs/'));
  const ajv = new Ajv2020({ strict: true, allErrors: true, allowUnionTypes: true });
  addFormats(ajv);
  ajv.addFormat('int64', { type: 'number', validate: (n) => Number.isSafeInteger(n) });
  ajv.addFormat('binary', true);
  ajv.addSchema({ $id: 'swinglab-api', $defs: rewrite(doc.components.schemas) });
  const compiled = new Map();
  return (schema) => {
    const key = JSON.stringify(schema);
    if (!compiled.has(key)) compiled.set(key, ajv.compile(rewrite(schema)));
    return compiled.get(key);
  };
}

// Sends one request and checks the answer against the document: the status is
// one the operation lists, the content type one it lists for that status, and a
// JSON body valid against that status' schema. Returns {status, body, headers}.
async function contract(seen, doc, validator, method, pattern, pathname, init = {}) {
  const operation = doc.paths[pattern]?.[method.toLowerCase()];
  assert(operation, `the document has no ${method} ${pattern}`);
  seen.add(`${method} ${pattern}`);
  const url = pathname.startsWith('/api/') || pathname.startsWith('/healthz') || pathname.startsWith('/metrics') || pathname.startsWith('/docs/')
    ? `${ctx.base}${pathname}` : `${ctx.base}/api/v1${pathname}`;
  const r = await fetch(url, { method, ...init });  // init.method (a 405 probe) wins
  const text = await r.text();
  const what = `${method} ${pathname} -> ${r.status}`;
  const response = operation.responses[String(r.status)];
  assert(response, `${what}: status not documented (documented: ${Object.keys(operation.responses).join(', ')}): ${text.slice(0, 300)}`);
  const type = (r.headers.get('content-type') ?? '').split(';')[0].trim();
  if (!response.content) {
    assert(text === '', `${what}: documented without a body, answered ${text.length} bytes`);
    return { status: r.status, body: null, headers: r.headers };
  }
  assert(response.content[type], `${what}: content type "${type}" not documented (${Object.keys(response.content).join(', ')})`);
  let body = text;
  if (type.endsWith('json')) {
    body = JSON.parse(text);
    const validate = validator(response.content[type].schema);
    if (!validate(body)) {
      throw new AssertionError(`${what}: body does not match its schema: ${validate.errors.slice(0, 5).map((e) => `${e.instancePath || '/'} ${e.message} ${JSON.stringify(e.params)}`).join('; ')}`);
    }
  }
  return { status: r.status, body, headers: r.headers };
}

test('ContractEveryRouteAnswersItsSchema', async () => {
  const served = await api('/openapi.json');
  assert(served.status === 200, `openapi.json answered ${served.status}`);
  const doc = served.body;
  const validator = contractValidator(doc);
  const seen = new Set();
  const call = (method, pattern, pathname, init) => contract(seen, doc, validator, method, pattern, pathname, init);
  const expect = async (want, method, pattern, pathname, init) => {
    const r = await call(method, pattern, pathname, init);
    assert(r.status === want, `${method} ${pathname} answered ${r.status}, expected ${want}: ${JSON.stringify(r.body).slice(0, 300)}`);
    return r;
  };
  const json = (method, body) => ({ method, headers: { 'content-type': 'application/json' }, body: JSON.stringify(body) });
  const settle = async (id) => {
    const deadline = Date.now() + ANALYSIS_TIMEOUT_MS;
    let r;
    while ((r = await call('GET', '/api/v1/logs/{id}/analysis', `/logs/${id}/analysis`)).status === 202 && Date.now() < deadline) {
      await new Promise((res) => setTimeout(res, 100));
    }
    return r;
  };

  // The schemas are strict: a missing required field, a wrong type or an
  // unknown field of a closed object fails.
  const logSchema = validator({ $ref: '#/components/schemas/Log' });
  const [log] = (await api('/logs?limit=1')).body.items ?? [];
  if (log) {
    const { analysis, ...bare } = log;
    assert(logSchema(bare), `a listed log is not a Log: ${JSON.stringify(logSchema.errors)}`);
    const { id, ...noId } = bare;
    assert(!logSchema(noId) && !logSchema({ ...bare, id: String(id) }) && !logSchema({ ...bare, extra: 1 }),
      'the Log schema accepts a missing id, a string id or an unknown field');
  }

  await expect(200, 'GET', '/healthz', '/healthz');
  await expect(200, 'GET', '/metrics', '/metrics');
  await expect(200, 'GET', '/api/v1/openapi.json', '/openapi.json');
  await expect(200, 'GET', '/docs/problems', '/docs/problems');

  // Upload: multipart and raw, a duplicate, refusals.
  const original = TABLE1.find((c) => c.name === 'original');
  const hard1 = TABLE1.find((c) => c.name === 'hard1');
  const form = new FormData();
  form.append('file', new Blob([caseCsv(original, { seed: 301 })], { type: 'text/csv' }), 'contract-original.csv');
  for (const [k, v] of [['case_label', 'original'], ['session_id', 'contract'], ['device_id', 'contract-dev'], ['unit', 'uT'], ['tags', 'contract']]) form.append(k, v);
  const created = await expect(201, 'POST', '/api/v1/logs', '/logs', { method: 'POST', body: form });
  const baseId = created.body.log.id;
  const raw = (body) => ({ method: 'POST', headers: { 'content-type': 'text/csv' }, body });
  const hardBody = caseCsv(hard1, { seed: 302 });
  const hardId = (await expect(201, 'POST', '/api/v1/logs', `/logs?${new URLSearchParams({ file_name: 'contract-hard1.csv', case_label: 'hard1', session_id: 'contract', device_id: 'contract-dev', unit: 'uT' })}`, raw(hardBody))).body.log.id;
  const duplicate = await expect(200, 'POST', '/api/v1/logs', '/logs?file_name=again.csv', raw(hardBody));
  assert(duplicate.body.duplicate === true && duplicate.body.log.id === hardId, 'the duplicate upload names another log');
  await expect(422, 'POST', '/api/v1/logs', '/logs?file_name=bad.csv', raw(badCsv()));
  await expect(400, 'POST', '/api/v1/logs', '/logs?session=x&no_such=1', raw(hardBody));
  // No unit: stored, analysed, and the result says the unit is unknown.
  const rows = ['t,mx,my'];
  for (let i = 0; i < 60; i++) rows.push(`${i},${10 * i},${20 * i}`);
  const lineId = (await expect(201, 'POST', '/api/v1/logs', '/logs?file_name=contract-line.csv&session_id=contract-refused', raw(`${rows.join('\n')}\n`))).body.log.id;
  const tumbleId = (await expect(201, 'POST', '/api/v1/logs', '/logs?file_name=contract-tumble.csv&unit=uT', raw(tumbleCsv()))).body.log.id;

  // Analysis: 200 with and without the series, 304 on the tag, 422 refused.
  const result = await settle(baseId);
  assert(result.status === 200 && result.body.series === undefined, `analysis answered ${result.status} with series ${typeof result.body?.series}`);
  const withSeries = await expect(200, 'GET', '/api/v1/logs/{id}/analysis', `/logs/${baseId}/analysis?include=series`);
  assert(withSeries.body.series.index.length > 0, 'include=series gave no series');
  await expect(304, 'GET', '/api/v1/logs/{id}/analysis', `/logs/${baseId}/analysis`, { headers: { 'if-none-match': result.headers.get('etag') } });
  assert((await settle(hardId)).status === 200, 'the hard-iron log was not analysed');
  assert((await settle(lineId)).status === 422, 'the line log was not refused');
  // A log that names no unit: the result leaves unit out and says so in a warning.
  const noUnitId = (await expect(201, 'POST', '/api/v1/logs', '/logs?file_name=contract-no-unit.csv', raw(caseCsv(original, { seed: 304 })))).body.log.id;
  const noUnit = await settle(noUnitId);
  assert(noUnit.status === 200 && !('unit' in noUnit.body) && noUnit.body.warnings.some((w) => w.code === 'unit_unknown'),
    `a log without a unit: unit ${JSON.stringify(noUnit.body.unit)}, warnings ${JSON.stringify(noUnit.body.warnings?.map((w) => w.code))}`);
  await expect(404, 'GET', '/api/v1/logs/{id}/analysis', '/logs/999999/analysis');
  await expect(400, 'GET', '/api/v1/logs/{id}/analysis', `/logs/${baseId}/analysis?include=everything`);
  await expect(202, 'POST', '/api/v1/logs/{id}/analysis', `/logs/${baseId}/analysis`, json('POST', { parameters: { reference_mode: 'column' } }));
  await expect(400, 'POST', '/api/v1/logs/{id}/analysis', `/logs/${baseId}/analysis`, json('POST', { parameters: { reference_mode: 'sideways' } }));
  assert((await settle(baseId)).status === 200, 'the reprocessed log was not analysed again');

  // Logs: list, one, metadata, samples, raw, calibration.
  const list = await expect(200, 'GET', '/api/v1/logs', '/logs?session_id=contract&sort=id&order=asc&limit=10');
  assert(list.body.items.length === 2 && list.body.items[0].analysis.status === 'ok', `the contract session lists ${JSON.stringify(list.body.items.map((i) => i.analysis))}`);
  await expect(400, 'GET', '/api/v1/logs', '/logs?from=2026-13-01');
  await expect(400, 'GET', '/api/v1/logs', '/logs?limit=0');
  await expect(200, 'GET', '/api/v1/logs/{id}', `/logs/${baseId}`);
  await expect(404, 'GET', '/api/v1/logs/{id}', '/logs/999999');
  await expect(200, 'PATCH', '/api/v1/logs/{id}', `/logs/${hardId}`, json('PATCH', { notes: 'contract', tags: ['contract', 'magnet'] }));
  await expect(400, 'PATCH', '/api/v1/logs/{id}', `/logs/${hardId}`, json('PATCH', { colour: 'red' }));
  await expect(422, 'PATCH', '/api/v1/logs/{id}', `/logs/${hardId}`, json('PATCH', { unit: 'furlongs' }));
  await expect(404, 'PATCH', '/api/v1/logs/{id}', '/logs/999999', json('PATCH', { notes: 'x' }));
  await expect(200, 'GET', '/api/v1/logs/{id}/samples', `/logs/${baseId}/samples?max_points=50`);
  await expect(200, 'GET', '/api/v1/logs/{id}/samples', `/logs/${baseId}/samples?format=csv&max_points=5`);
  await expect(400, 'GET', '/api/v1/logs/{id}/samples', `/logs/${baseId}/samples?max_points=1`);
  await expect(404, 'GET', '/api/v1/logs/{id}/samples', '/logs/999999/samples');
  await expect(200, 'GET', '/api/v1/logs/{id}/raw', `/logs/${baseId}/raw`);
  await expect(404, 'GET', '/api/v1/logs/{id}/raw', '/logs/999999/raw');
  await expect(200, 'GET', '/api/v1/logs/{id}/calibration', `/logs/${tumbleId}/calibration`);
  await expect(200, 'GET', '/api/v1/logs/{id}/calibration', `/logs/${tumbleId}/calibration?format=px4`);
  await expect(422, 'GET', '/api/v1/logs/{id}/calibration', `/logs/${baseId}/calibration`);
  await expect(400, 'GET', '/api/v1/logs/{id}/calibration', `/logs/${tumbleId}/calibration?format=xml`);

  // Comparisons.
  await expect(200, 'POST', '/api/v1/comparisons', '/comparisons', json('POST', { baseline: baseId, logs: [hardId, lineId] }));
  await expect(400, 'POST', '/api/v1/comparisons', '/comparisons', json('POST', { baseline: baseId }));
  await expect(404, 'POST', '/api/v1/comparisons', '/comparisons', json('POST', { baseline: 999999, logs: [hardId] }));
  await expect(422, 'POST', '/api/v1/comparisons', '/comparisons', json('POST', { baseline: lineId, logs: [hardId] }));
  await expect(200, 'GET', '/api/v1/sessions/{id}/comparison', '/sessions/contract/comparison');
  await expect(409, 'GET', '/api/v1/sessions/{id}/comparison', '/sessions/contract-refused/comparison');
  await expect(404, 'GET', '/api/v1/sessions/{id}/comparison', '/sessions/no-such-session/comparison');

  // Jobs and reprocessing.
  const batch = await expect(202, 'POST', '/api/v1/reprocess', '/reprocess', json('POST', { filter: { session_id: 'contract' } }));
  await expect(400, 'POST', '/api/v1/reprocess', '/reprocess', json('POST', { filter: { from: 'yesterday' } }));
  const deadline = Date.now() + ANALYSIS_TIMEOUT_MS;
  let job;
  while (!['succeeded', 'failed'].includes((job = await expect(200, 'GET', '/api/v1/jobs/{id}', `/jobs/${batch.body.job.id}`)).body.state) && Date.now() < deadline) {
    await new Promise((res) => setTimeout(res, 100));
  }
  assert(job.body.state === 'succeeded', `the batch ended ${job.body.state}`);
  await expect(404, 'GET', '/api/v1/jobs/{id}', '/jobs/999999');
  await expect(200, 'GET', '/api/v1/jobs', '/jobs?limit=5');
  await expect(200, 'GET', '/api/v1/jobs', '/jobs?state=failed');
  await expect(400, 'GET', '/api/v1/jobs', '/jobs?state=sleeping');

  // Devices.
  await expect(200, 'GET', '/api/v1/devices', '/devices');
  await expect(200, 'GET', '/api/v1/devices', '/devices?due=true&limit=5');
  await expect(400, 'GET', '/api/v1/devices', '/devices?due=maybe');
  const history = await expect(200, 'GET', '/api/v1/devices/{id}/history', '/devices/contract-dev/history');
  assert(history.body.items.length === 2 && history.body.items[1].change !== null, 'the contract device history has no change');
  await expect(200, 'GET', '/api/v1/devices/{id}/history', '/devices/contract-dev/history?from=2000-01-01&case_label=hard1');
  await expect(400, 'GET', '/api/v1/devices/{id}/history', '/devices/contract-dev/history?to=yesterday');
  await expect(404, 'GET', '/api/v1/devices/{id}/history', '/devices/no-such-device/history');

  // A method the path does not take: the 405 of its operations.
  const put = await expect(405, 'GET', '/api/v1/logs/{id}', `/logs/${baseId}`, { method: 'PUT' });
  assert(put.headers.get('allow'), '405 without Allow');

  for (const id of [baseId, hardId, lineId, tumbleId, noUnitId]) await expect(204, 'DELETE', '/api/v1/logs/{id}', `/logs/${id}`);
  await expect(404, 'DELETE', '/api/v1/logs/{id}', `/logs/${baseId}`);

  // Every operation of the document was called.
  const missing = Object.entries(doc.paths).flatMap(([p, ops]) => Object.keys(ops).map((m) => `${m.toUpperCase()} ${p}`)).filter((op) => !seen.has(op));
  assert(missing.length === 0, `operations never called: ${missing.join(', ')}`);
});

test('ThreeAxisLogShowsSamplesEllipsoidAndCoverageGaps', async (page) => {
  const created = await api('/logs?file_name=tumble.csv&unit=uT', { method: 'POST', headers: { 'content-type': 'text/csv' }, body: tumbleCsv() });
  // 200: the contract test may have stored the same bytes already (deduplicated).
  assert(created.status === 201 || created.status === 200, `upload answered ${created.status}`);
  const id = created.body.log.id;
  await page.goto(`${ctx.base}/logs/${id}`);
  const chart = page.locator('[data-testid="samples-3d"]');
  await chart.locator('.main-svg').first().waitFor();
  await page.locator('[data-testid="coverage-3d"]').filter({ hasText: /cells hold samples/ }).waitFor();
  await chart.scrollIntoViewIfNeeded();
  await shots(page, 'three-axis');
  const traces = await chart.evaluate((node) => node.data.map((t) => ({ type: t.type, name: t.name, x: t.x, y: t.y, z: t.z })));
  assert(JSON.stringify(traces.map((t) => t.type)) === JSON.stringify(['scatter3d', 'surface', 'scatter3d']),
    `traces ${traces.map((t) => `${t.type} ${t.name}`).join(' | ')}`);
  assert(traces[0].x.length === TUMBLE.samples, `${traces[0].x.length} samples drawn`);
  const cal = (await api(`/logs/${id}/calibration`)).body.calibration;
  // The fit against the simulated truth, then the drawn surface against the fit:
  // every grid point maps back onto the sphere of the field's radius.
  for (let k = 0; k < 3; k++) assertNear(cal.hard_iron[k], TUMBLE.h[k], 0.02 * TUMBLE.radius, `hard iron ${k}`);
  const S = cal.soft_iron, h = cal.hard_iron;
  for (let i = 0; i < traces[1].x.length; i += 5) {
    for (let j = 0; j < traces[1].x[i].length; j += 7) {
      const d = [traces[1].x[i][j] - h[0], traces[1].y[i][j] - h[1], traces[1].z[i][j] - h[2]];
      const c = S.map((row) => row[0] * d[0] + row[1] * d[1] + row[2] * d[2]);
      assertNear(Math.hypot(...c), cal.field_magnitude, 1e-6 * cal.field_magnitude, `surface point ${i},${j}`);
    }
  }
  // The bottom of the sphere was never visited: its cells are the gaps, all below the centre.
  const gaps = traces[2];
  assert(gaps.name === 'not visited' && gaps.z.length >= 8, `${gaps.z.length} gaps named "${gaps.name}"`);
  assert(gaps.z.every((z) => z < h[2]), `a gap above the centre: ${gaps.z.map((z) => z.toFixed(1)).join(', ')}`);
  const caption = await page.locator('[data-testid="coverage-3d"]').textContent();
  assert(/still to visit: -z\./.test(caption), `caption "${caption}"`);
  assert((await api(`/logs/${id}`, { method: 'DELETE' })).status === 204, 'could not delete the tumble');
});

test('SignInWithTokenUploadReprocessSignOut', async (page) => {
  // A second server that needs a token for every write.
  const secret = 'swinglab-web-test-token';
  const guarded = await startServer(path.join(work, 'guarded.db'), ['--token', secret]);
  const base = guarded.base;
  try {
    await page.goto(`${base}/upload`);
    const access = page.locator('[data-testid="access-state"]');
    await access.filter({ hasText: /^read only$/ }).waitFor();
    assert(await page.locator('#access').getAttribute('data-write') === 'false', 'header claims write access before sign-in');

    // An upload without a token is refused with 401, and the refusal opens the sign-in dialog.
    const original = TABLE1.find((c) => c.name === 'original');
    await page.setInputFiles('#upload-files', [{ name: 'guarded.csv', mimeType: 'text/csv', buffer: Buffer.from(caseCsv(original, { seed: 5 })) }]);
    await page.getByRole('button', { name: 'Upload', exact: true }).click();
    const dialog = page.locator('dialog#signin');
    await dialog.waitFor();
    assert(/401/.test(await page.locator('#signin-message').textContent()), 'the dialog does not say the server answered 401');
    const refused = page.locator('li.upload').filter({ has: page.locator('.file-name', { hasText: 'guarded.csv' }) });
    assert(await refused.locator('.state').textContent() === 'refused', 'the unauthenticated upload is not shown as refused');
    await shots(page, 'signin-dialog');

    // A wrong token keeps the dialog open with a message and stores nothing.
    await page.getByLabel('Access token').fill('not-the-token');
    await dialog.getByRole('button', { name: 'Sign in' }).click();
    await page.locator('#signin-message', { hasText: 'does not accept this token' }).waitFor();
    assert(await dialog.evaluate((d) => d.open), 'the dialog closed for a wrong token');
    assert(await page.evaluate(() => sessionStorage.getItem('swinglab.token')) === null, 'a wrong token was stored');

    await page.getByLabel('Access token').fill(secret);
    await dialog.getByRole('button', { name: 'Sign in' }).click();
    await access.filter({ hasText: /^signed in: may write$/ }).waitFor();
    assert(!(await dialog.evaluate((d) => d.open)), 'the dialog stayed open after a good token');
    assert(await page.evaluate(() => sessionStorage.getItem('swinglab.token')) === secret, 'the token is not kept in sessionStorage');
    assert(await page.locator('#access').getAttribute('data-write') === 'true', 'header does not show write access');

    // Signed in: the upload is stored and analysed, then a reprocess job runs.
    await page.setInputFiles('#upload-files', [{ name: 'guarded.csv', mimeType: 'text/csv', buffer: Buffer.from(caseCsv(original, { seed: 5 })) }]);
    await page.getByRole('button', { name: 'Upload', exact: true }).click();
    const item = page.locator('li.upload').filter({ has: page.locator('.file-name', { hasText: 'guarded.csv' }) }).last();
    await item.locator('.state').filter({ hasText: /^(analysed|analysis failed|refused)$/ }).waitFor({ timeout: ANALYSIS_TIMEOUT_MS });
    assert(await item.locator('.state').textContent() === 'analysed', `signed-in upload ended "${await item.locator('.state').textContent()}"`);
    await shots(page, 'signin-upload');

    await page.goto(`${base}/reprocess`);
    await access.filter({ hasText: /^signed in: may write$/ }).waitFor();
    await page.getByRole('button', { name: 'Start reprocessing' }).click();
    await page.waitForURL(/\/reprocess\?job=\d+/);
    const state = page.locator('[data-testid="job-state"]');
    await state.filter({ hasText: /^(succeeded|failed)/ }).waitFor({ timeout: ANALYSIS_TIMEOUT_MS });
    assert(/^succeeded: 1 of 1 logs$/.test(await state.textContent()), `job ended "${await state.textContent()}"`);
    await shots(page, 'signin-reprocess');

    // Signing out forgets the token; the next write is refused and asks again.
    await page.getByRole('button', { name: 'Sign out' }).click();
    await access.filter({ hasText: /^read only$/ }).waitFor();
    assert(await page.evaluate(() => sessionStorage.getItem('swinglab.token')) === null, 'the token survived sign-out');
    await page.getByRole('button', { name: 'Start reprocessing' }).click();
    await dialog.waitFor();
    await dialog.getByRole('button', { name: 'Cancel' }).click();
    assert(!(await dialog.evaluate((d) => d.open)), 'Cancel did not close the dialog');
  } finally {
    await stopServer(guarded);
  }
});

// Reads the ellipse of an analysis result (the API's DTO).
function ellipseOf(body) {
  const e = body.ellipse ?? body.fit?.ellipse ?? body.analysis?.ellipse;
  const c = e.center ?? [e.cx, e.cy];
  return { cx: Array.isArray(c) ? c[0] : c.x, cy: Array.isArray(c) ? c[1] : c.y, rx: e.rx, ry: e.ry, phi: e.phi_rad };
}

// ---- main -----------------------------------------------------------------

const work = mkdtempSync(path.join(tmpdir(), 'swinglab-web-'));
let passed = 0, failed = 0;
let server, browser;
try {
  server = await startServer(path.join(work, 'test.db'));
  ctx.base = server.base;
  browser = await chromium.launchPersistentContext(path.join(work, 'profile'), {
    executablePath: CHROMIUM,
    headless: true,
    viewport: VIEWPORT,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
  for (const t of tests) {
    if (opts.filter && !t.name.includes(opts.filter)) continue;
    const page = await browser.newPage();
    const pageErrors = [];
    page.on('pageerror', (error) => pageErrors.push(error.message));
    page.on('console', (m) => { if (m.type() === 'error') pageErrors.push(`console: ${m.text()}`); });
    const started = Date.now();
    try {
      await t.fn(page);
      const unexpected = pageErrors.filter((m) => !/status of 4\d\d/.test(m));
      assert(unexpected.length === 0, `errors in the page: ${unexpected.join(' | ')}`);
      passed++;
      console.log(`ok ${t.name} (${Date.now() - started} ms)`);
    } catch (error) {
      failed++;
      console.log(`FAIL ${t.name}: ${error.message}`);
      await page.screenshot({ path: path.join(shotsDir, `failed-${t.name}.png`), fullPage: true }).catch(() => {});
    }
    await page.close();
  }
} catch (error) {
  failed++;
  console.log(`FAIL setup: ${error.stack || error.message}`);
  if (server) console.log(server.log());
} finally {
  if (browser) await browser.close().catch(() => {});
  if (server) await stopServer(server);
  rmSync(work, { recursive: true, force: true });
}
console.log(`screenshots in ${shotsDir}`);
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
