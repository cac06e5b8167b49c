// Shows an RFC 9457 problem exactly as the server wrote it, with the located
// errors (line/column) of a refused file.

import { el, notice } from '../dom.js';

// A refused analysis or a failed job names the analysis' error kind first
// ("collinear: all points lie on a line"); the reader gets the message alone.
// Only those problems are stripped, so a parser's detail stays exactly as written.
const KIND_PREFIX = /^[a-z]+(?:_[a-z]+)*: (?=\S)/;
export function plainMessage(text, analysisKind = false) {
  const s = String(text ?? '');
  return analysisKind ? s.replace(KIND_PREFIX, '') : s;
}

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
  // kind_prefix: set by the pages for a failed job's error, which has the same form.
  const analysisKind = /analysis-refused$/.test(String(p.type ?? '')) || p.kind_prefix === true;
  const detail = plainMessage(p.detail, analysisKind);
  const title = `${p.title || 'Error'}${p.status ? ` (${p.status})` : ''}`;
  // A detail that only repeats the single located error is shown once, with its place.
  const repeated = errors.length === 1 && plainMessage(errors[0].message ?? errors[0].detail, analysisKind) === detail;
  return notice('error',
    el('strong', { class: 'problem-title', text: title }),
    detail && !repeated && detail !== p.title ? el('div', { class: 'problem-detail', text: detail }) : null,
    errors.length
      ? el('ul', { class: 'problem-errors' }, errors.map((e) => el('li', {},
        where(e) ? el('span', { class: 'problem-where', text: `${where(e)}: ` }) : null,
        el('span', { text: plainMessage(e.message ?? e.detail, analysisKind) }))))
      : null);
}
