// Shows an RFC 9457 problem exactly as the server wrote it, with the located
// errors (line/column) of a refused file.

import { el, notice } from '../dom.js';

// Returns an alert element for the problem {title, status, detail, errors[]}.
export function problemView(problem) {
  const p = problem ?? {};
  const errors = Array.isArray(p.errors) ? p.errors : [];
  const where = (e) => {
    const parts = [];
    if (e.line) parts.push(`line ${e.line}`);
    if (e.column) parts.push(`column ${e.column}`);
    if (e.column_name) parts.push(`“${e.column_name}”`);
    return parts.join(', ');
  };
  return notice('error',
    el('strong', { class: 'problem-title', text: `${p.title || 'Error'}${p.status ? ` (${p.status})` : ''}` }),
    p.detail ? el('div', { class: 'problem-detail', text: p.detail }) : null,
    errors.length
      ? el('ul', { class: 'problem-errors' }, errors.map((e) => el('li', {},
        where(e) ? el('span', { class: 'problem-where', text: `${where(e)}: ` }) : null,
        el('span', { text: e.message ?? e.detail ?? '' }))))
      : null);
}
