// Charts drawn with Plotly (plotly.js-basic-dist-min, loaded as window.Plotly) and
// the outlines they draw: the fitted ellipse, the compensated circle, the A–E curve.

import { RAD_TO_DEG } from './format.js';

// Colours of the cases in overlaid plots (colour-blind friendly Okabe–Ito set).
export const CASE_COLOURS = ['#0072B2', '#D55E00', '#009E73', '#CC79A7', '#E69F00', '#56B4E9', '#000000', '#F0E442'];

// Points on an outline: enough that the polygon looks smooth at laptop size.
const OUTLINE_POINTS = 181;

const PLOT_CONFIG = { responsive: true, displaylogo: false, scrollZoom: true };

// Returns {x[], y[]} on the ellipse {cx, cy, rx, ry, phi} (phi in rad, counter-clockwise from +x).
export function ellipseOutline(e, n = OUTLINE_POINTS) {
  const x = [], y = [];
  const c = Math.cos(e.phi ?? 0), s = Math.sin(e.phi ?? 0);
  for (let i = 0; i < n; i++) {
    const t = (2 * Math.PI * i) / (n - 1);
    const u = e.rx * Math.cos(t), v = e.ry * Math.sin(t);
    x.push(e.cx + c * u - s * v);
    y.push(e.cy + s * u + c * v);
  }
  return { x, y };
}

// The A–E deviation model delta(psi) = A + B sin psi + C cos psi + D sin 2psi + E cos 2psi, in degrees.
export function smithCurve(k, n = OUTLINE_POINTS) {
  const x = [], y = [];
  for (let i = 0; i < n; i++) {
    const h = (360 * i) / (n - 1), r = h / RAD_TO_DEG;
    x.push(h);
    y.push((k.A ?? 0) + (k.B ?? 0) * Math.sin(r) + (k.C ?? 0) * Math.cos(r) + (k.D ?? 0) * Math.sin(2 * r) + (k.E ?? 0) * Math.cos(2 * r));
  }
  return { x, y };
}

// Draws an mx–my scatter with equal axis scale. Returns Plotly's promise.
export function drawScatter(node, traces, { title, unit }) {
  const axisTitle = (name) => ({ text: unit ? `${name} (${unit})` : name });
  const layout = {
    title: { text: title },
    xaxis: { title: axisTitle('mx'), zeroline: true },
    // scaleanchor keeps one unit the same length on both axes, so a circle looks round.
    yaxis: { title: axisTitle('my'), scaleanchor: 'x', scaleratio: 1, zeroline: true },
    legend: { orientation: 'h', y: -0.2, itemsizing: 'constant' },
    margin: { l: 70, r: 20, t: 40, b: 40 },
    hovermode: 'closest',
  };
  return window.Plotly.newPlot(node, traces, layout, PLOT_CONFIG);
}

// Draws heading error against heading (deg, 0..360). Returns Plotly's promise.
export function drawHeadingError(node, traces, { title }) {
  const layout = {
    title: { text: title },
    xaxis: { title: { text: 'compass heading (deg)' }, range: [0, 360], dtick: 45 },
    yaxis: { title: { text: 'heading error (deg)' }, zeroline: true },
    legend: { orientation: 'h', y: -0.25, itemsizing: 'constant' },
    margin: { l: 60, r: 20, t: 40, b: 40 },
    hovermode: 'closest',
  };
  return window.Plotly.newPlot(node, traces, layout, PLOT_CONFIG);
}

// Draws the samples per 10° sector of the turn as bars. Returns Plotly's promise.
export function drawCoverage(node, sectors) {
  const width = 360 / sectors.length;
  const trace = {
    type: 'bar', name: 'samples',
    x: sectors.map((_, k) => k * width + width / 2), y: sectors,
    width: width * 0.9,
    marker: { color: sectors.map((n) => (n > 0 ? '#0072B2' : '#D55E00')) },
    hovertemplate: '%{x}°: %{y} samples<extra></extra>',
  };
  const layout = {
    title: { text: 'Coverage: samples per sector' },
    xaxis: { title: { text: 'angle around the centre (deg)' }, range: [0, 360], dtick: 45 },
    yaxis: { title: { text: 'samples' } },
    margin: { l: 60, r: 20, t: 40, b: 40 },
  };
  return window.Plotly.newPlot(node, [trace], layout, PLOT_CONFIG);
}

// A chart container with an accessible name.
export function chartBox(label, testid) {
  const div = document.createElement('div');
  div.className = 'chart';
  div.setAttribute('role', 'img');
  div.setAttribute('aria-label', label);
  if (testid) div.dataset.testid = testid;
  return div;
}
