// Client-side router: the server answers every page route with index.html, and
// this module renders the view for location.pathname (bookmarkable URLs).

import { renderLogs } from './pages/logs.js';
import { renderUpload } from './pages/upload.js';
import { renderDetail } from './pages/detail.js';
import { renderCompare } from './pages/compare.js';
import { renderReprocess } from './pages/reprocess.js';
import { renderReport } from './pages/report.js';
import { renderDevice, renderDevices } from './pages/devices.js';
import { el, replace } from './dom.js';
import { initSignIn, onAccessChange } from './signin.js';

const ROUTES = [
  [/^\/(?:logs\/?)?$/, 'logs', () => renderLogs],
  [/^\/upload\/?$/, 'upload', () => renderUpload],
  [/^\/logs\/(\d+)\/?$/, 'logs', (m) => (main, g) => renderDetail(main, Number(m[1]), g)],
  [/^\/logs\/(\d+)\/report\/?$/, 'logs', (m) => (main, g) => renderReport(main, Number(m[1]), g)],
  [/^\/compare\/?$/, 'compare', () => renderCompare],
  [/^\/reprocess\/?$/, 'reprocess', () => renderReprocess],
  [/^\/devices\/?$/, 'devices', () => renderDevices],
  [/^\/devices\/([^/]+)\/?$/, 'devices', (m) => (main, g) => renderDevice(main, m[1], g)],
];

// Each render bumps the generation, so late answers of a previous page are dropped.
let generation = 0;
export const isCurrent = (g) => g === generation;

// Sets the page title (shown in tabs and bookmarks).
export function setTitle(text) {
  document.title = text ? `${text} · swinglab` : 'swinglab';
}

// Navigates inside the app without a reload; `replace` keeps history short for filter edits.
export function navigate(url, { replace: replaceEntry = false } = {}) {
  if (replaceEntry) history.replaceState(null, '', url);
  else history.pushState(null, '', url);
  render();
}

function render() {
  const main = document.getElementById('main');
  const g = ++generation;
  const path = location.pathname;
  for (const [pattern, nav, make] of ROUTES) {
    const match = path.match(pattern);
    if (!match) continue;
    for (const a of document.querySelectorAll('[data-nav]')) {
      if (a.dataset.nav === nav) a.setAttribute('aria-current', 'page');
      else a.removeAttribute('aria-current');
    }
    replace(main);
    make(match)(main, g);
    return;
  }
  setTitle('Not found');
  replace(main, el('h1', { text: 'Page not found' }), el('p', {}, 'No page at ', el('code', { text: path }), '. ', el('a', { href: '/', 'data-link': true, text: 'Back to the logs' })));
}

// In-app links: plain left clicks on a[data-link] stay in the page.
document.addEventListener('click', (event) => {
  const a = event.target.closest('a[data-link]');
  if (!a || event.defaultPrevented || event.button !== 0 || event.metaKey || event.ctrlKey || event.shiftKey || event.altKey) return;
  event.preventDefault();
  navigate(a.getAttribute('href'));
});
window.addEventListener('popstate', render);

// After a sign-in or sign-out the page is drawn again with the new access.
initSignIn();
onAccessChange(render);

// Plotly loads as a deferred classic script; module scripts run after it, but wait to be safe.
if (window.Plotly) render();
else window.addEventListener('load', render, { once: true });

// Asks for confirmation in the page's own <dialog> (keyboard friendly, no
// browser popup). Resolves true when the user confirms.
export function confirmDialog(text, confirmLabel = 'Delete') {
  const dialog = document.getElementById('confirm');
  document.getElementById('confirm-text').textContent = text;
  document.getElementById('confirm-ok').textContent = confirmLabel;
  return new Promise((resolve) => {
    dialog.addEventListener('close', () => resolve(dialog.returnValue === 'ok'), { once: true });
    dialog.returnValue = '';
    dialog.showModal();
  });
}
