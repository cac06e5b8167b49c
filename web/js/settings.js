// Settings of the UI kept in localStorage (they outlive the tab, unlike the token).

const TOLERANCE_KEY = 'swinglab.tolerance_deg';
// The seed paper's target: compensated heading within ±1°.
export const DEFAULT_TOLERANCE_DEG = 1;

// The pass/fail tolerance of the deviation card, in degrees (> 0).
export function getTolerance() {
  let v = NaN;
  try { v = Number(localStorage.getItem(TOLERANCE_KEY)); } catch { /* storage disabled */ }
  return v > 0 ? v : DEFAULT_TOLERANCE_DEG;
}

export function setTolerance(value) {
  try { localStorage.setItem(TOLERANCE_KEY, String(value)); } catch { /* storage disabled: not remembered */ }
}
