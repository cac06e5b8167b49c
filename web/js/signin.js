// Sign-in: the header's access state (whether this tab may change the archive)
// with Sign in / Sign out, and the token dialog, opened from the header or by
// any request the server refuses with 401/403 for its token.

import { API } from './api.js';
import { clearToken, currentToken, onTokenRefused, setToken } from './auth.js';
import { el, replace } from './dom.js';

// Requests that change nothing and show what a token grants: a list read, and a
// PATCH of log 0 with an empty body, which the server checks for the write
// token before it answers 404 (there is no log 0), so nothing is ever written.
async function probe(tokenValue) {
  const headers = { Accept: 'application/json, application/problem+json' };
  if (tokenValue) headers.Authorization = `Bearer ${tokenValue}`;
  const status = async (method, path, body) => {
    try {
      const r = await fetch(API + path, { method, headers: body ? { ...headers, 'Content-Type': 'application/json' } : headers, body });
      return r.status;
    } catch {
      return 0;
    }
  };
  const [read, write] = await Promise.all([status('GET', '/logs?limit=1'), status('PATCH', '/logs/0', '{}')]);
  const granted = (s) => s !== 0 && s !== 401 && s !== 403;
  return { read: granted(read), write: granted(write), reached: read !== 0 };
}

// What the header shows: {read, write, tokenNeeded}.
let access = null;
let openedByRefusal = false;
const listeners = new Set();
// Calls fn() after a sign-in or sign-out (pages re-render with the new access).
export const onAccessChange = (fn) => listeners.add(fn);

async function refresh() {
  const mine = await probe(currentToken());
  const anonymous = currentToken() ? await probe('') : mine;
  access = { ...mine, tokenNeeded: !anonymous.write };
  drawHeader();
  return access;
}

function drawHeader() {
  const box = document.getElementById('access');
  if (!box || !access) return;
  const signedIn = Boolean(currentToken());
  let text;
  if (!access.reached) text = 'server unreachable';
  else if (!access.tokenNeeded) text = 'may write (no token needed)';
  else if (signedIn) text = access.write ? 'signed in: may write' : 'signed in: read only';
  else text = access.read ? 'read only' : 'signed out';
  const button = signedIn
    ? el('button', { type: 'button', class: 'small secondary', text: 'Sign out', onclick: signOut })
    : access.tokenNeeded ? el('button', { type: 'button', class: 'small secondary', text: 'Sign in', onclick: () => openDialog() }) : null;
  box.dataset.write = access.write ? 'true' : 'false';
  replace(box, el('span', { class: 'access-state', 'data-testid': 'access-state', text }), button);
}

function dialogParts() {
  return {
    dialog: document.getElementById('signin'),
    input: document.getElementById('signin-token'),
    message: document.getElementById('signin-message'),
    form: document.getElementById('signin-form'),
  };
}

// Opens the token dialog; `reason` (a refused request's problem) says why.
export function openDialog(reason) {
  const { dialog, input, message } = dialogParts();
  if (dialog.open) return;
  message.textContent = reason
    ? `The server refused the request (${reason.status}): ${reason.detail || reason.title || ''} Sign in with a token that allows it.`
    : 'Give the token the server was started with (swinglab serve --token). It is kept for this tab only.';
  message.classList.toggle('notice-error', Boolean(reason));
  input.value = '';
  dialog.showModal();
  input.focus();
}

function changed() {
  for (const fn of listeners) fn();
}

async function signOut() {
  clearToken();
  await refresh();
  changed();
}

export function initSignIn() {
  const { dialog, input, message, form } = dialogParts();
  form.addEventListener('submit', async (event) => {
    const button = event.submitter;
    if (!button || button.value !== 'signin') return;
    event.preventDefault();
    const candidate = input.value.trim();
    if (!candidate) {
      message.textContent = 'Enter a token.';
      message.classList.add('notice-error');
      return;
    }
    button.disabled = true;
    const [mine, anonymous] = await Promise.all([probe(candidate), probe('')]);
    button.disabled = false;
    // A token that grants nothing more than no token is a wrong token.
    if ((mine.write && !anonymous.write) || (mine.read && !anonymous.read)) {
      setToken(candidate);
      dialog.close('signed-in');
      access = { ...mine, tokenNeeded: !anonymous.write };
      drawHeader();
      changed();
      return;
    }
    message.textContent = mine.reached ? 'The server does not accept this token.' : 'The server cannot be reached.';
    message.classList.add('notice-error');
    input.select();
  });
  dialog.addEventListener('close', () => { openedByRefusal = false; });
  onTokenRefused((status, problem) => {
    if (openedByRefusal) return;
    openedByRefusal = true;
    openDialog(problem);
    refresh();
  });
  refresh();
}
