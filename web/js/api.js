// Client of the swinglab REST API (/api/v1). Every call resolves to
// {ok: true, status, data} or {ok: false, status, problem}; it never throws for an
// HTTP error, so pages can show the server's RFC 9457 problem exactly as written.

import { authHeaders, isTokenRefusal, tokenRefused } from './auth.js';

export const API = '/api/v1';

const ACCEPT = 'application/json, application/problem+json';

// A refusal for the token opens the sign-in dialog (signin.js listens).
function refused(status, problem) {
  if (isTokenRefusal(status, problem)) tokenRefused(status, problem);
  return { ok: false, status, problem };
}

// Turns a failed response body into a problem object {title, status, detail, ...}.
// A body that is not problem JSON keeps its text as the detail.
function toProblem(status, text, statusText) {
  if (text) {
    try {
      const parsed = JSON.parse(text);
      if (parsed && typeof parsed === 'object') return { status, ...parsed };
    } catch { /* not JSON: fall through and keep the raw text */ }
  }
  return { status, title: statusText || `HTTP ${status}`, detail: text || '' };
}

// Sends one request; `body` objects are sent as JSON. Returns the result object
// described above (network failures become status 0 with a problem).
export async function request(method, path, body) {
  const init = { method, headers: { Accept: ACCEPT, ...authHeaders() } };
  if (body !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  let response;
  try {
    response = await fetch(API + path, init);
  } catch (error) {
    return { ok: false, status: 0, problem: { status: 0, title: 'Network error', detail: String(error.message || error) } };
  }
  const text = await response.text();
  if (!response.ok) return refused(response.status, toProblem(response.status, text, response.statusText));
  let data = null;
  if (text) {
    try { data = JSON.parse(text); } catch { data = text; }
  }
  return { ok: true, status: response.status, data };
}

export const get = (path) => request('GET', path);
export const post = (path, body) => request('POST', path, body);
export const del = (path) => request('DELETE', path);
export const patch = (path, body) => request('PATCH', path, body);

// Builds "?a=1&b=2" from an object, leaving out empty values.
export function query(params) {
  const search = new URLSearchParams();
  for (const [key, value] of Object.entries(params)) {
    if (value === undefined || value === null || value === '') continue;
    search.set(key, String(value));
  }
  const s = search.toString();
  return s ? `?${s}` : '';
}

// Uploads one file as multipart/form-data with the metadata fields, reporting
// upload progress (0..1) through onProgress. Resolves like request().
export function uploadFile(file, metadata, onProgress) {
  return new Promise((resolve) => {
    const form = new FormData();
    for (const [key, value] of Object.entries(metadata)) {
      if (value !== undefined && value !== null && value !== '') form.append(key, value);
    }
    form.append('file', file, file.name);
    const xhr = new XMLHttpRequest();
    xhr.open('POST', `${API}/logs`);
    xhr.setRequestHeader('Accept', ACCEPT);
    for (const [name, value] of Object.entries(authHeaders())) xhr.setRequestHeader(name, value);
    xhr.upload.addEventListener('progress', (event) => {
      if (event.lengthComputable) onProgress(event.loaded / event.total);
    });
    xhr.addEventListener('load', () => {
      const text = xhr.responseText;
      // An answer, even a refusal, means every byte was sent.
      onProgress(1);
      if (xhr.status >= 200 && xhr.status < 300) {
        let data = null;
        try { data = JSON.parse(text); } catch { data = text; }
        resolve({ ok: true, status: xhr.status, data });
      } else {
        resolve(refused(xhr.status, toProblem(xhr.status, text, xhr.statusText)));
      }
    });
    xhr.addEventListener('error', () => resolve({ ok: false, status: 0, problem: { status: 0, title: 'Network error', detail: 'The upload could not reach the server.' } }));
    xhr.send(form);
  });
}

// Returns a promise that resolves after `ms` milliseconds (for polling).
export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
