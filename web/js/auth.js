// The bearer token of a server started with --token: kept in sessionStorage (it
// lives as long as the tab and is never written to disk by the page), sent by
// api.js as "Authorization: Bearer" on every request.

const STORAGE_KEY = 'swinglab.token';

// Returns the stored token, or '' when signed out.
export function token() {
  try { return sessionStorage.getItem(STORAGE_KEY) ?? ''; } catch { return ''; }
}

export function setToken(value) {
  try { sessionStorage.setItem(STORAGE_KEY, value); } catch { /* storage disabled: the token lasts for this page only */ }
  memory = value;
}

export function clearToken() {
  try { sessionStorage.removeItem(STORAGE_KEY); } catch { /* nothing stored */ }
  memory = '';
}

// Fallback when sessionStorage is unavailable (private modes that refuse it).
let memory = '';
export const currentToken = () => token() || memory;

// The headers every request adds: {} when signed out.
export function authHeaders() {
  const t = currentToken();
  return t ? { Authorization: `Bearer ${t}` } : {};
}

// A refusal for want of a token (401) or for a token that does not grant the
// request (403); a cross-site 403 (type ending #cross-site) is not about the token.
export function isTokenRefusal(status, problem) {
  if (status === 401) return true;
  return status === 403 && !String(problem?.type ?? '').includes('cross-site');
}

const listeners = new Set();
// Calls fn(status, problem) whenever a request is refused for its token.
export function onTokenRefused(fn) {
  listeners.add(fn);
  return () => listeners.delete(fn);
}
export function tokenRefused(status, problem) {
  for (const fn of listeners) fn(status, problem);
}
