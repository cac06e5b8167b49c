// Charts drawn with Plotly (plotly.js-strict-dist-min, loaded as window.Plotly) and
// the outlines they draw: the fitted ellipse, the compensated circle, the A–E curve.

import { RAD_TO_DEG } from './format.js';

// Colours of the cases in overlaid plots (colour-blind friendly Okabe–Ito set).
export const CASE_COLOURS = ['#0072B2', '#D55E00', '#009E73', '#CC79A7', '#E69F00', '#56B4E9', '#000000', '#F0E442'];

// Points on an outline: enough that the polygon looks smooth at laptop size.
const OUTLINE_POINTS = 181;

const PLOT_CONFIG = { responsive: true, displaylogo: false, scrollZoom: true };
// Below this chart width the full mode bar would cover a centred title: the
// title moves left, the bar keeps only zoom, pan, reset and download.
const NARROW_CHART_PX = 600;
const NARROW_MODEBAR_REMOVE = ['select2d', 'lasso2d', 'zoomIn2d', 'zoomOut2d', 'autoScale2d', 'toggleSpikelines',
  'hoverClosestCartesian', 'hoverCompareCartesian'];
// Room above the plot for the title (left) and the mode bar (right).
const TOP_MARGIN_PX = 56;

// Plotly renders a subset of HTML in titles, axis titles, legend entries and
// hover labels (<a href>, <b>, <br>, entities), so user text there (a unit, a
// file name, a case label) could become a link. plotText turns text into
// Plotly's markup that shows exactly that text: &, <, > and quotes become
// entities, numeric for the quotes because Plotly decodes only a few named ones.
const PLOT_ENTITIES = { '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&#34;', "'": '&#39;' };
export function plotText(text) {
  return String(text ?? '').replace(/[&<>"']/g, (c) => PLOT_ENTITIES[c]);
}

// Every chart is drawn here: the layout's texts and the trace names arrive as
// plain text and are escaped once, so no caller can pass markup by mistake.
function plot(node, traces, layout) {
  const named = traces.map((t) => (t.name === undefined ? t : { ...t, name: plotText(t.name) }));
  const narrow = node.clientWidth > 0 && node.clientWidth < NARROW_CHART_PX;
  // The title sits top left and the mode bar top right, on their own band above the plot.
  const titled = { ...layout, title: { text: plotText(layout.title), x: 0.01, xanchor: 'left', y: 0.99, yanchor: 'top', font: { size: narrow ? 13 : 16 } },
    margin: { ...(layout.margin ?? {}), t: TOP_MARGIN_PX } };
  for (const axis of ['xaxis', 'yaxis']) {
    if (layout[axis]) titled[axis] = { ...layout[axis], title: { text: plotText(layout[axis].title) } };
  }
  const config = narrow ? { ...PLOT_CONFIG, modeBarButtonsToRemove: NARROW_MODEBAR_REMOVE } : PLOT_CONFIG;
  return window.Plotly.newPlot(node, named, titled, config);
}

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

// Draws an mx–my scatter with equal axis scale; title, unit and trace names are
// plain text. Returns Plotly's promise.
export function drawScatter(node, traces, { title, unit }) {
  const axisTitle = (name) => (unit ? `${name} (${unit})` : name);
  const layout = {
    title,
    xaxis: { title: axisTitle('mx'), zeroline: true },
    // scaleanchor keeps one unit the same length on both axes, so a circle looks round.
    yaxis: { title: axisTitle('my'), scaleanchor: 'x', scaleratio: 1, zeroline: true },
    legend: { orientation: 'h', y: -0.2, itemsizing: 'constant' },
    margin: { l: 70, r: 20, t: 40, b: 40 },
    hovermode: 'closest',
  };
  return plot(node, traces, layout);
}

// Draws heading error against heading (deg, 0..360); title and trace names are
// plain text. Returns Plotly's promise.
export function drawHeadingError(node, traces, { title }) {
  const layout = {
    title,
    xaxis: { title: 'compass heading (deg)', range: [0, 360], dtick: 45 },
    yaxis: { title: 'heading error (deg)', zeroline: true },
    legend: { orientation: 'h', y: -0.25, itemsizing: 'constant' },
    margin: { l: 60, r: 20, t: 40, b: 40 },
    hovermode: 'closest',
  };
  return plot(node, traces, layout);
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
    title: 'Coverage: samples per sector',
    xaxis: { title: 'angle around the centre (deg)', range: [0, 360], dtick: 45 },
    yaxis: { title: 'samples' },
    margin: { l: 60, r: 20, t: 40, b: 40 },
  };
  return plot(node, [trace], layout);
}

// Draws three-axis traces (scatter3d, surface) in one scene with equal scale
// on the three axes, so a sphere looks round. Returns Plotly's promise.
export function draw3d(node, traces, { title, unit }) {
  const axis = (name) => ({ title: { text: plotText(unit ? `${name} (${unit})` : name) } });
  const layout = {
    title,
    scene: { xaxis: axis('mx'), yaxis: axis('my'), zaxis: axis('mz'), aspectmode: 'data' },
    legend: { orientation: 'h', y: -0.05, itemsizing: 'constant' },
    margin: { l: 0, r: 0, t: 40, b: 0 },
  };
  return plot(node, traces, layout);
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

// Draws figures against time (x: ISO timestamps, drawn as dates); title, axis
// title and trace names are plain text. Returns Plotly's promise.
export function drawOverTime(node, traces, { title, yTitle }) {
  const layout = {
    title,
    xaxis: { title: 'swing (upload time)', type: 'date' },
    yaxis: { title: yTitle, zeroline: true },
    legend: { orientation: 'h', y: -0.25, itemsizing: 'constant' },
    margin: { l: 60, r: 20, t: 40, b: 40 },
    hovermode: 'closest',
  };
  return plot(node, traces, layout);
}
