// Test logs generated in the test: the six cases of the seed paper's Table 1 as
// CSV (t,mx,my,heading_ref), and a CSV with a malformed number at line 5.

// Table 1 as printed (raw sensor scale, phi in rad); rx lies along phi.
export const TABLE1 = [
  { name: 'original', cx: -287.8, cy: -310.8, rx: 6497.2, ry: 6427.7, phi: 0.7 },
  { name: 'hard1', cx: 480.8, cy: 5734.0, rx: 6491.1, ry: 6436.9, phi: -0.2 },
  { name: 'hard2', cx: 4665.3, cy: -1940.8, rx: 6494.4, ry: 6434.3, phi: 0.6 },
  { name: 'soft1', cx: -261.7, cy: -72.1, rx: 7140.4, ry: 7083.2, phi: 0.9 },
  { name: 'soft2', cx: -104.0, cy: 558.5, rx: 6550.9, ry: 6218.3, phi: 0.3 },
  { name: 'combined', cx: -627.8, cy: 5847.4, rx: 7196.0, ry: 7246.8, phi: 0.8 },
];

// One turn in 720 samples at 10 Hz: a 72 s swing, every 10-degree sector holds 20 samples.
const SAMPLES = 720;
const RATE_HZ = 10;
// Noise of 0.2 % of the radius, like a good magnetometer on a turntable.
const NOISE_FRACTION = 0.002;

// Deterministic uniform numbers in [-1, 1) (a 32-bit LCG), so every run uploads the same bytes.
function lcg(seed) {
  let s = seed >>> 0;
  return () => {
    s = (Math.imul(s, 1664525) + 1013904223) >>> 0;
    return s / 2 ** 31 - 1;
  };
}

// The case as CSV: heading psi turns clockwise from north; the level field in
// sensor axes (x forward, y right) is (cos psi, -sin psi), mapped by
// S = R(phi) diag(rx, ry) R(-phi) and shifted by the centre, so the noise-free
// points lie exactly on the row's ellipse.
// `scale` multiplies the field (1/30000 turns the raw scale into a gauss-sized
// field of radius ~0.2); scaled values keep 7 significant digits.
export function caseCsv(c, { seed = 1, scale = 1 } = {}) {
  const field = (v) => (scale === 1 ? v.toFixed(2) : (v * scale).toPrecision(7));
  const rand = lcg(seed + c.name.length * 7919);
  const cos = Math.cos(c.phi), sin = Math.sin(c.phi);
  const noise = NOISE_FRACTION * (c.rx + c.ry) / 2;
  const lines = ['t,mx,my,heading_ref'];
  for (let i = 0; i < SAMPLES; i++) {
    const psiDeg = (360 * i) / SAMPLES;
    const psi = (psiDeg * Math.PI) / 180;
    const ux = Math.cos(psi), uy = -Math.sin(psi);
    const u = cos * ux + sin * uy, v = -sin * ux + cos * uy;
    const x = c.cx + cos * c.rx * u - sin * c.ry * v + noise * rand();
    const y = c.cy + sin * c.rx * u + cos * c.ry * v + noise * rand();
    lines.push(`${(i / RATE_HZ).toFixed(2)},${field(x)},${field(y)},${psiDeg.toFixed(3)}`);
  }
  return `${lines.join('\n')}\n`;
}

// A small valid-looking CSV whose line 5 has "1.2.3" as its my value.
export function badCsv() {
  const rows = ['t,mx,my,heading_ref', '0.0,100.0,0.0,0.0', '0.1,0.0,-100.0,90.0', '0.2,-100.0,0.0,180.0',
    '0.3,0.0,1.2.3,270.0', '0.4,100.0,0.0,360.0', '0.5,70.0,-70.0,45.0'];
  return `${rows.join('\n')}\n`;
}

// A hand-held tumble of a three-axis magnetometer: directions from a Fibonacci
// sphere with z above `zFloor` (so the bottom of the sphere is never visited),
// on an ellipsoid with hard iron `h` and per-axis scale `scale` (soft iron),
// field `radius`. Columns t, mx, my, mz.
export const TUMBLE = { h: [12, -6, 4], scale: [1.1, 0.95, 1.0], radius: 48, zFloor: -0.55, samples: 900 };
export function tumbleCsv({ h, scale, radius, zFloor, samples } = TUMBLE, seed = 5) {
  const rand = lcg(seed);
  const golden = Math.PI * (3 - Math.sqrt(5));
  const lines = ['t,mx,my,mz'];
  for (let i = 0; i < samples; i++) {
    const z = 1 - ((1 - zFloor) * (i + 0.5)) / samples;
    const ring = Math.sqrt(1 - z * z);
    const u = [ring * Math.cos(golden * i), ring * Math.sin(golden * i), z];
    const p = u.map((v, k) => h[k] + scale[k] * radius * v + 0.05 * rand());
    lines.push(`${(i / 20).toFixed(2)},${p.map((v) => v.toFixed(3)).join(',')}`);
  }
  return `${lines.join('\n')}\n`;
}
