// Number and date formatting shared by the pages.

// Returns `value` with `digits` decimals, or an en dash for a missing value.
export function num(value, digits = 1) {
  if (value === null || value === undefined || Number.isNaN(Number(value))) return '–';
  const text = Number(value).toFixed(digits);
  // A tiny negative value rounds to "-0.00": show it as zero.
  return /^-0\.?0*$/.test(text) ? text.slice(1) : text;
}

// Significant digits of a field value relative to the field's size (the fitted
// radius): five, as the seed paper's Table 1 prints 6497.2 for a radius of
// thousands, so a gauss-scale log (radius 0.2) reads 0.20000, not 0.2.
const FIELD_SIGNIFICANT_DIGITS = 5;
// No more decimals than a double carries meaningfully for display.
const MAX_DECIMALS = 10;

// Decimals that show `scale` (e.g. the radius) with five significant digits.
export function fieldDigits(scale) {
  const s = Math.abs(Number(scale));
  if (!Number.isFinite(s) || s === 0) return 1;
  return Math.min(MAX_DECIMALS, Math.max(0, FIELD_SIGNIFICANT_DIGITS - 1 - Math.floor(Math.log10(s))));
}

// Decimals that show an uncertainty with two significant digits.
function sigmaDigits(sigma) {
  const s = Math.abs(Number(sigma));
  if (!Number.isFinite(s) || s === 0) return 0;
  return Math.min(MAX_DECIMALS, Math.max(0, 1 - Math.floor(Math.log10(s))));
}

// Returns "value ± sigma" or just the value when no uncertainty is known. The
// value gets `digits` decimals, or more when the uncertainty (two significant
// digits) needs them, so a small sigma never reads "± 0.0".
export function withSigma(value, sigma, digits = 1) {
  if (sigma === null || sigma === undefined) return num(value, digits);
  const d = Math.max(digits, sigmaDigits(sigma));
  return `${num(value, d)} ± ${num(sigma, d)}`;
}

// Returns a direction in degrees in [0, 360) with `digits` decimals: 359.999 reads 0.00, not 360.00.
export function angle(value, digits = 1) {
  if (value === null || value === undefined || !Number.isFinite(Number(value))) return '–';
  const wrapped = ((Number(value) % 360) + 360) % 360;
  const text = num(wrapped, digits);
  return Number(text) >= 360 ? num(0, digits) : text;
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
