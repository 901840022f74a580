// The page's drawings on <canvas>: the worm (outlines computed by the server from the library's
// postures; the elastic body in the world frame with its track), the kymograph and stacked traces
// of the ventral potentials, and the sweep heat map.
// Nothing here computes a model quantity: it only maps numbers the API returned to pixels.

const BG = "rgb(246, 244, 238)";
const BODY = "rgb(196, 142, 110)";
const EDGE = "rgb(120, 78, 54)";
const HEAD = "rgb(90, 50, 30)";
/** The track the elastic body's centre leaves (a colour nothing else on the canvas uses). */
export const TRACK = [40, 110, 200];

/** Viridis-like colour for u in [0, 1] as [r, g, b]: the anchors of `undulate sweep plot`. */
export function rgb(u) {
  const A = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
  if (!Number.isFinite(u)) u = 0;
  u = Math.min(1, Math.max(0, u));
  const x = u * 4;
  const i = Math.min(3, Math.floor(x));
  const f = x - i;
  return A[i].map((a, k) => Math.round(a + (A[i + 1][k] - a) * f));
}

/** The same colour as a CSS string. */
export function colour(u) {
  const c = rgb(u);
  return `rgb(${c[0]}, ${c[1]}, ${c[2]})`;
}

/** A view that fits every frame's outline (equal scales, a margin). */
export function fitView(d, w, h) {
  const [x0, x1, y0, y1] = d.bounds;
  const m = 0.06 * Math.max(x1 - x0, y1 - y0, 1e-9);
  const sx = (w - 20) / (x1 - x0 + 2 * m);
  const sy = (h - 40) / (y1 - y0 + 2 * m);
  const s = Math.min(sx, sy);
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  return { s, px: (x) => w / 2 + (x - cx) * s, py: (y) => h / 2 + 10 - (y - cy) * s };
}

/** Frame `i` of the worm. */
export function drawWorm(canvas, d, view, i) {
  const ctx = canvas.getContext("2d");
  const { width: w, height: h } = canvas;
  ctx.fillStyle = BG;
  ctx.fillRect(0, 0, w, h);
  if (!d || d.outlines.length === 0) return;
  if (d.world && d.track.length > 1) {
    // In the world frame: the path of the body's centre up to this frame, under the body.
    ctx.beginPath();
    ctx.moveTo(view.px(d.track[0][0]), view.py(d.track[0][1]));
    for (let k = 1; k <= Math.min(i, d.track.length - 1); k++) {
      ctx.lineTo(view.px(d.track[k][0]), view.py(d.track[k][1]));
    }
    ctx.strokeStyle = `rgb(${TRACK.join(", ")})`;
    ctx.lineWidth = 3;
    ctx.lineJoin = "round";
    ctx.stroke();
  }
  const o = d.outlines[i];
  ctx.beginPath();
  ctx.moveTo(view.px(o[0]), view.py(o[1]));
  for (let k = 2; k < o.length; k += 2) ctx.lineTo(view.px(o[k]), view.py(o[k + 1]));
  ctx.closePath();
  ctx.fillStyle = BODY;
  ctx.fill();
  ctx.strokeStyle = EDGE;
  ctx.lineWidth = 1.5;
  ctx.stroke();
  const [hx, hy] = d.heads[i];
  ctx.beginPath();
  ctx.arc(view.px(hx), view.py(hy), Math.max(2, 0.42 * d.body_width * view.s), 0, 2 * Math.PI);
  ctx.fillStyle = HEAD;
  ctx.fill();
  ctx.fillStyle = "black";
  ctx.font = "16px sans-serif";
  ctx.fillText(`t = ${d.t[i].toFixed(1)}`, 8, 20);
  const bar = 0.25 * view.s;
  ctx.fillRect(10, h - 13, bar, 2);
  ctx.font = "12px sans-serif";
  ctx.fillText("L/4", 14 + bar, h - 8);
  if (d.world) ctx.fillText("world frame: the body crawls, its centre leaves the blue track", 8, 36);
}

function range(rows) {
  let lo = Infinity, hi = -Infinity;
  for (const r of rows) for (const v of r) { if (v < lo) lo = v; if (v > hi) hi = v; }
  if (!(hi > lo)) { lo -= 0.5; hi += 0.5; }
  return [lo, hi];
}

/** The kymograph (time across, ventral neuron down, colour = v), with a cursor at frame `i`.
 *  One pixel per frame and neuron, drawn once per result into an offscreen canvas and scaled. */
export function drawKymograph(canvas, d, i) {
  const ctx = canvas.getContext("2d");
  const { width: w, height: h } = canvas;
  const v = d.ventral.v;
  const n = v.length, m = d.t.length;
  if (n === 0 || m === 0) return;
  if (!d._kymo) {
    const off = document.createElement("canvas");
    off.width = m; off.height = n;
    const octx = off.getContext("2d");
    const img = octx.createImageData(m, n);
    const [lo, hi] = range(v);
    for (let k = 0; k < n; k++) {
      for (let j = 0; j < m; j++) {
        const c = rgb((v[k][j] - lo) / (hi - lo));
        const p = 4 * (k * m + j);
        img.data[p] = c[0]; img.data[p + 1] = c[1]; img.data[p + 2] = c[2]; img.data[p + 3] = 255;
      }
    }
    octx.putImageData(img, 0, 0);
    d._kymo = off;
  }
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(d._kymo, 0, 0, w, h);
  const x = (i / Math.max(1, m - 1)) * w;
  ctx.strokeStyle = "white";
  ctx.lineWidth = 1;
  ctx.beginPath(); ctx.moveTo(x, 0); ctx.lineTo(x, h); ctx.stroke();
}

/** Stacked traces of the ventral potentials, head at top, with a cursor at frame `i`. */
export function drawTraces(canvas, d, i) {
  const ctx = canvas.getContext("2d");
  const { width: w, height: h } = canvas;
  ctx.fillStyle = "white";
  ctx.fillRect(0, 0, w, h);
  const v = d.ventral.v, n = v.length, m = d.t.length;
  if (n === 0 || m < 2) return;
  const [lo, hi] = range(v);
  const left = 34, lane = (h - 10) / n;
  ctx.font = "10px sans-serif";
  for (let k = 0; k < n; k++) {
    const base = 5 + lane * (k + 1);
    ctx.fillStyle = "#444";
    ctx.fillText(d.ventral.names[k], 2, base - lane / 3);
    ctx.strokeStyle = colour(k / Math.max(1, n - 1));
    ctx.lineWidth = 1.2;
    ctx.beginPath();
    for (let j = 0; j < m; j++) {
      const x = left + (j / (m - 1)) * (w - left - 4);
      const y = base - ((v[k][j] - lo) / (hi - lo)) * lane * 1.6;
      if (j === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y);
    }
    ctx.stroke();
  }
  const x = left + (i / (m - 1)) * (w - left - 4);
  ctx.strokeStyle = "rgba(0,0,0,0.4)";
  ctx.beginPath(); ctx.moveTo(x, 0); ctx.lineTo(x, h); ctx.stroke();
}

/** The sweep heat map (or strip, for one axis): the mean of each cell's values, as `sweep
 *  plot` averages them (booleans as the fraction true). Returns a function from a canvas point
 *  to the cell under it (or null). */
export function drawHeatmap(canvas, sweep) {
  const ctx = canvas.getContext("2d");
  const { width: w, height: h } = canvas;
  ctx.fillStyle = "white";
  ctx.fillRect(0, 0, w, h);
  // Ascending on both axes (largest y at the top), as `sweep plot` draws them.
  const asc = (v) => [...v].sort((a, b) => a - b);
  const xs = asc(sweep.x_values), ys = sweep.y_values.length ? asc(sweep.y_values) : [null];
  const left = 56, bottom = 34, top = 8, right = 8;
  const cw = (w - left - right) / xs.length, ch = (h - top - bottom) / ys.length;
  const acc = new Map();
  for (const c of sweep.cells) {
    const key = `${c.x}|${c.y}`;
    const a = acc.get(key) || { sum: 0, n: 0, cell: c };
    const v = typeof c.value === "boolean" ? (c.value ? 1 : 0) : c.value;
    if (typeof v === "number" && Number.isFinite(v)) { a.sum += v; a.n += 1; }
    acc.set(key, a);
  }
  let lo = Infinity, hi = -Infinity;
  for (const a of acc.values()) if (a.n) { const m = a.sum / a.n; lo = Math.min(lo, m); hi = Math.max(hi, m); }
  if (!(hi > lo)) { lo -= 0.5; hi += 0.5; }
  const cellAt = [];
  xs.forEach((x, i) => ys.forEach((y, j) => {
    const a = acc.get(`${x}|${y}`);
    const px = left + i * cw, py = top + (ys.length - 1 - j) * ch;
    ctx.fillStyle = !a ? "#eee" : a.n ? colour((a.sum / a.n - lo) / (hi - lo)) : "#bbb";
    ctx.fillRect(px, py, cw - 1, ch - 1);
    if (a) cellAt.push({ px, py, cell: a.cell });
  }));
  ctx.fillStyle = "black";
  ctx.font = "11px sans-serif";
  const fmt = (v) => (v === null ? "" : +Number(v).toPrecision(3));
  const every = Math.ceil(xs.length / 8);
  xs.forEach((x, i) => { if (i % every === 0) ctx.fillText(fmt(x), left + i * cw + 2, h - bottom + 14); });
  const everyY = Math.ceil(ys.length / 8);
  ys.forEach((y, j) => { if (j % everyY === 0) ctx.fillText(fmt(y), 2, top + (ys.length - 1 - j) * ch + ch / 2 + 4); });
  ctx.fillText(`${sweep.keys[0]}   (${sweep.metric}: ${+lo.toPrecision(3)} .. ${+hi.toPrecision(3)})`, left, h - 4);
  return (x, y) => {
    for (const c of cellAt) if (x >= c.px && x < c.px + cw && y >= c.py && y < c.py + ch) return c.cell;
    return null;
  };
}
