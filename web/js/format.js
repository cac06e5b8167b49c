// Number and date formatting shared by the pages.

// Returns `value` with `digits` decimals, or an en dash for a missing value.
export function num(value, digits = 1) {
  if (value === null || value === undefined || Number.isNaN(Number(value))) return '–';
  const text = Number(value).toFixed(digits);
  // A tiny negative value rounds to "-0.00": show it as zero.
  return /^-0\.?0*$/.test(text) ? text.slice(1) : text;
}

// Returns "value ± sigma" or just the value when no uncertainty is known.
export function withSigma(value, sigma, digits = 1) {
  if (sigma === null || sigma === undefined) return num(value, digits);
  return `${num(value, digits)} ± ${num(sigma, digits)}`;
}

// Returns a signed change ("+12.3") for comparison tables.
export function signed(value, digits = 1) {
  if (value === null || value === undefined || Number.isNaN(Number(value))) return '–';
  const v = Number(value);
  return `${v >= 0 ? '+' : '−'}${Math.abs(v).toFixed(digits)}`;
}

// Returns a short local date-time for an ISO string or epoch seconds; '' when unknown.
export function dateTime(value) {
  if (value === null || value === undefined || value === '') return '';
  const d = typeof value === 'number' ? new Date(value * 1000) : new Date(value);
  if (Number.isNaN(d.getTime())) return String(value);
  return d.toISOString().replace('T', ' ').slice(0, 19) + ' UTC';
}

// Returns a byte count as "12.3 kB".
export function bytes(n) {
  if (n === null || n === undefined) return '';
  if (n < 1024) return `${n} B`;
  if (n < 1024 * 1024) return `${(n / 1024).toFixed(1)} kB`;
  return `${(n / 1024 / 1024).toFixed(1)} MB`;
}

export const RAD_TO_DEG = 180 / Math.PI;
