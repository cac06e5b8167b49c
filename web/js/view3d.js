// The three-axis view: raw samples, the fitted ellipsoid and the parts of the
// sphere of directions no sample visited (as PJRC MotionCal shows them), from
// GET /logs/{id}/samples and GET /logs/{id}/calibration.

// Grid of the drawn ellipsoid surface: 24 x 48 quads look smooth at laptop size.
const SURFACE_ROWS = 24;
const SURFACE_COLUMNS = 48;

// The inverse of a 3x3 matrix (rows), by the adjugate; null when singular.
// The soft-iron matrices drawn here are well conditioned (the fit refuses
// degenerate ones), so this small closed form is enough for display.
export function inverse3(m) {
  const [[a, b, c], [d, e, f], [g, h, i]] = m;
  const det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g);
  if (!Number.isFinite(det) || det === 0) return null;
  return [
    [(e * i - f * h) / det, (c * h - b * i) / det, (b * f - c * e) / det],
    [(f * g - d * i) / det, (a * i - c * g) / det, (c * d - a * f) / det],
    [(d * h - e * g) / det, (b * g - a * h) / det, (a * e - b * d) / det],
  ];
}

// Raw-frame point of a unit direction u: corrected = S (raw - h) lies on the
// sphere of radius R, so raw = h + S^-1 (R u).
function rawPoint(cal, sInv, u) {
  const r = cal.field_magnitude;
  return [0, 1, 2].map((k) => cal.hard_iron[k] + r * (sInv[k][0] * u[0] + sInv[k][1] * u[1] + sInv[k][2] * u[2]));
}

// {x, y, z} grids (rows of columns) of the fitted ellipsoid in the raw frame.
export function ellipsoidSurface(cal) {
  const sInv = inverse3(cal.soft_iron);
  if (!sInv) return null;
  const grid = { x: [], y: [], z: [] };
  for (let i = 0; i <= SURFACE_ROWS; i++) {
    const polar = (Math.PI * i) / SURFACE_ROWS;
    const row = { x: [], y: [], z: [] };
    for (let j = 0; j <= SURFACE_COLUMNS; j++) {
      const azimuth = (2 * Math.PI * j) / SURFACE_COLUMNS;
      const p = rawPoint(cal, sInv, [Math.sin(polar) * Math.cos(azimuth), Math.sin(polar) * Math.sin(azimuth), Math.cos(polar)]);
      row.x.push(p[0]); row.y.push(p[1]); row.z.push(p[2]);
    }
    grid.x.push(row.x); grid.y.push(row.y); grid.z.push(row.z);
  }
  return grid;
}

// The centres of the coverage cells that hold no sample, drawn on the fitted
// ellipsoid. The cells are the server's equal-area partition of the corrected
// directions: `bands` bands of equal height in z (band b from z = -1 + 2b/bands),
// times `sectors` longitude sectors of atan2(y, x) + pi (analysis/ellipsoid_fit).
export function coverageGaps(cal, coverage) {
  const sInv = inverse3(cal.soft_iron);
  const counts = coverage.samples_per_cell || [];
  const bands = coverage.bands, sectors = coverage.sectors;
  const gaps = { x: [], y: [], z: [] };
  if (!sInv || !bands || !sectors || counts.length !== bands * sectors) return gaps;
  for (let b = 0; b < bands; b++) {
    const z = -1 + (2 * b + 1) / bands;
    const ring = Math.sqrt(Math.max(0, 1 - z * z));
    for (let s = 0; s < sectors; s++) {
      if (counts[b * sectors + s] > 0) continue;
      const longitude = ((s + 0.5) * 2 * Math.PI) / sectors - Math.PI;
      const p = rawPoint(cal, sInv, [ring * Math.cos(longitude), ring * Math.sin(longitude), z]);
      gaps.x.push(p[0]); gaps.y.push(p[1]); gaps.z.push(p[2]);
    }
  }
  return gaps;
}
