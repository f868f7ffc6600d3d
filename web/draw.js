// What the pages draw in world metres: the region's rings (from Region.geojson, local metres: the
// fence, then every obstacle; an open site has the fence only),
// a density as a colour map masked to the region, polylines, agents and markers. Colours are
// chosen to read in greyscale too: the density map's lightness grows with the density, rings and
// bars are black, agents carry their id as text and a shape per role.
//
//   const rings = regionRings(region);  drawRegion(ctx, view, rings);

export function regionRings(region) {
  let g = JSON.parse(region.geojson);
  if (g.type === 'FeatureCollection') g = g.features[0];
  if (g.type === 'Feature') g = g.geometry;
  const ring = (c) => (c || []).map(([x, y]) => ({x, y}));
  return {outer: ring(g.coordinates[0]), holes: g.coordinates.slice(1).map(ring)};
}

export function boundsOf(points, margin = 0.05) {
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (const p of points) {
    x0 = Math.min(x0, p.x);
    y0 = Math.min(y0, p.y);
    x1 = Math.max(x1, p.x);
    y1 = Math.max(y1, p.y);
  }
  const m = margin * Math.max(x1 - x0, y1 - y0);
  return [x0 - m, y0 - m, x1 + m, y1 + m];
}

// Adds the points as one open line to the current path.
function tracePoints(ctx, view, points) {
  points.forEach((p, i) => {
    const [sx, sy] = view.toScreen(p);
    if (i === 0)
      ctx.moveTo(sx, sy);
    else
      ctx.lineTo(sx, sy);
  });
}

function pathRing(ctx, view, ring) {
  tracePoints(ctx, view, ring);
  ctx.closePath();
}

// The fence filled white (or left for the density image below it), the obstacles dark grey.
export function drawRegion(ctx, view, rings, {fill = true} = {}) {
  ctx.save();
  if (fill) {
    ctx.beginPath();
    pathRing(ctx, view, rings.outer);
    ctx.fillStyle = '#fff';
    ctx.fill();
  }
  ctx.beginPath();
  for (const hole of rings.holes) pathRing(ctx, view, hole);
  ctx.fillStyle = '#555';
  ctx.fill();
  ctx.lineWidth = 1.5;
  ctx.strokeStyle = '#000';
  ctx.beginPath();
  pathRing(ctx, view, rings.outer);
  for (const hole of rings.holes) pathRing(ctx, view, hole);
  ctx.stroke();
  ctx.restore();
}

export function drawPolyline(ctx, view, points, {color = '#000', width = 2, dash = null} = {}) {
  if (!points || points.length < 2) return;
  ctx.save();
  ctx.strokeStyle = color;
  ctx.lineWidth = width;
  if (dash) ctx.setLineDash(dash);
  ctx.beginPath();
  tracePoints(ctx, view, points);
  ctx.stroke();
  ctx.restore();
}

// A bar's world pieces: its polyline, then, on a site with several obstacles, the pieces it goes
// on with past each one it meets (Bar.more_pieces).
export function barPieces(bar) {
  const pieces = [bar.polyline || []];
  for (const piece of bar.morePieces || []) pieces.push(piece.points || []);
  return pieces.filter((p) => p.length >= 2);
}

function inRing(p, ring) {
  let inside = false;
  for (let i = 0, j = ring.length - 1; i < ring.length; j = i++) {
    const a = ring[i], b = ring[j];
    if ((a.y > p.y) !== (b.y > p.y) && p.x < ((b.x - a.x) * (p.y - a.y)) / (b.y - a.y) + a.x) inside = !inside;
  }
  return inside;
}
export function inRegion(p, rings) {
  return inRing(p, rings.outer) && !rings.holes.some((hole) => inRing(p, hole));
}

// Okabe-Ito's colour-blind safe set, then more; agents past it repeat colours, their ids differ.
const kPalette = [
  '#0072B2', '#E69F00', '#009E73', '#CC79A7', '#D55E00', '#56B4E9', '#F0E442', '#000000', '#8c564b', '#7f7f7f',
  '#bcbd22', '#17becf'
];
export function agentColor(i) {
  return kPalette[i % kPalette.length];
}

// Viridis' end points and middle: lightness rises monotonically, so greyscale keeps the order.
const kStops = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
export function colormap(t) {
  const s = Math.max(0, Math.min(1, t)) * (kStops.length - 1);
  const i = Math.min(Math.floor(s), kStops.length - 2), f = s - i;
  return kStops[i].map((c, k) => Math.round(c + f * (kStops[i + 1][k] - c)));
}

// A function (x, y) -> density of a DensitySpec in the JSON mapping (world metres).
export function densityFunction(spec) {
  if (!spec || spec.uniform) return () => 1;
  if (spec.gaussianMixture) {
    const m = spec.gaussianMixture;
    const comps = (m.components || []).map((c) => {
      const [a, b, , d] = c.covariance;
      const det = a * d - b * b;
      return {
        w: c.weight ?? 1,
        mx: c.mean?.x ?? 0,
        my: c.mean?.y ?? 0,
        ia: d / det,
        ib: -b / det,
        id: a / det,
        k: 1 / (2 * Math.PI * Math.sqrt(det))
      };
    });
    const floor = m.floor || 0;
    return (x, y) => {
      let v = floor;
      for (const c of comps) {
        const dx = x - c.mx, dy = y - c.my;
        v += c.w * c.k * Math.exp(-0.5 * (c.ia * dx * dx + 2 * c.ib * dx * dy + c.id * dy * dy));
      }
      return v;
    };
  }
  if (spec.raster) {
    const r = spec.raster;
    const [x0, y0, x1, y1] = r.bounds;
    return (x, y) => {
      const i = Math.min(r.width - 1, Math.max(0, Math.floor(((x - x0) / (x1 - x0)) * r.width)));
      const j = Math.min(r.height - 1, Math.max(0, Math.floor(((y - y0) / (y1 - y0)) * r.height)));
      return r.values[j * r.width + i];
    };
  }
  return () => 1;
}

// The density over the region as an image of `res` pixels across its bounds (outside: clear).
// Returns {image, bounds} to draw with drawDensity.
export function densityImage(spec, rings, res = 240) {
  const bounds = boundsOf(rings.outer, 0);
  const [x0, y0, x1, y1] = bounds;
  const w = res, h = Math.max(1, Math.round((res * (y1 - y0)) / (x1 - x0)));
  const f = densityFunction(spec);
  const values = new Float64Array(w * h).fill(NaN);
  let lo = Infinity, hi = -Infinity;
  for (let j = 0; j < h; ++j) {
    for (let i = 0; i < w; ++i) {
      const p = {x: x0 + ((i + 0.5) / w) * (x1 - x0), y: y1 - ((j + 0.5) / h) * (y1 - y0)};
      if (!inRegion(p, rings)) continue;
      const v = f(p.x, p.y);
      values[j * w + i] = v;
      lo = Math.min(lo, v);
      hi = Math.max(hi, v);
    }
  }
  const canvas = document.createElement('canvas');
  canvas.width = w;
  canvas.height = h;
  const ctx = canvas.getContext('2d');
  const img = ctx.createImageData(w, h);
  for (let k = 0; k < w * h; ++k) {
    if (Number.isNaN(values[k])) continue;
    // Lightened towards white so the bars and agents on top stay visible.
    const c = colormap(hi > lo ? (values[k] - lo) / (hi - lo) : 0.5);
    img.data[4 * k] = 0.55 * c[0] + 0.45 * 255;
    img.data[4 * k + 1] = 0.55 * c[1] + 0.45 * 255;
    img.data[4 * k + 2] = 0.55 * c[2] + 0.45 * 255;
    img.data[4 * k + 3] = 255;
  }
  ctx.putImageData(img, 0, 0);
  return {image: canvas, bounds, lo, hi};
}

export function drawDensity(ctx, view, density) {
  if (!density) return;
  const [x0, y0, x1, y1] = density.bounds;
  const [sx0, sy0] = view.toScreen({x: x0, y: y1});
  const [sx1, sy1] = view.toScreen({x: x1, y: y0});
  ctx.save();
  ctx.imageSmoothingEnabled = true;
  ctx.drawImage(density.image, sx0, sy0, sx1 - sx0, sy1 - sy0);
  ctx.restore();
}

// shape: 'dot' (setpoint), 'square' (reported), 'cross' (target), 'lost' (an X).
export function drawMarker(ctx, view, p, {shape = 'dot', color = '#000', size = 6, label = null} = {}) {
  if (!p) return;
  const [sx, sy] = view.toScreen(p);
  ctx.save();
  ctx.strokeStyle = color;
  ctx.fillStyle = color;
  ctx.lineWidth = 2;
  ctx.beginPath();
  if (shape === 'dot') {
    ctx.arc(sx, sy, size, 0, 2 * Math.PI);
    ctx.fill();
    ctx.strokeStyle = '#fff';
    ctx.lineWidth = 1.5;
    ctx.stroke();
  } else if (shape === 'square') {
    ctx.rect(sx - size, sy - size, 2 * size, 2 * size);
    ctx.stroke();
  } else if (shape === 'cross') {
    ctx.moveTo(sx - size, sy);
    ctx.lineTo(sx + size, sy);
    ctx.moveTo(sx, sy - size);
    ctx.lineTo(sx, sy + size);
    ctx.stroke();
  } else if (shape === 'lost') {
    ctx.strokeStyle = '#000';
    ctx.lineWidth = 3;
    ctx.moveTo(sx - size, sy - size);
    ctx.lineTo(sx + size, sy + size);
    ctx.moveTo(sx - size, sy + size);
    ctx.lineTo(sx + size, sy - size);
    ctx.stroke();
  }
  if (label) {
    ctx.font = '11px sans-serif';
    ctx.fillStyle = '#000';
    ctx.fillText(label, sx + size + 2, sy - size);
  }
  ctx.restore();
}

// Labels beside their points without overlapping one another: each label takes the first of eight
// places round its point whose box is clear of the labels placed before it and of every marker
// (the first place when none is). items: [{sx, sy, text}] in screen pixels. Returns the boxes
// drawn, [{text, x, y, w, h}].
export function placeLabels(ctx, items, {size = 6} = {}) {
  ctx.save();
  ctx.font = '11px sans-serif';
  ctx.fillStyle = '#000';
  const h = 11;
  const overlaps = (a, b) => a.x < b.x + b.w && b.x < a.x + a.w && a.y < b.y + b.h && b.y < a.y + a.h;
  const markers = items.filter((i) => Number.isFinite(i.sx))
                      .map((i) => ({x: i.sx - size, y: i.sy - size, w: 2 * size, h: 2 * size}));
  const placed = [];
  for (const {sx, sy, text} of items) {
    if (!Number.isFinite(sx) || !text) continue;
    const w = ctx.measureText(text).width;
    const places = [
      [size + 2, -size - h], [size + 2, size], [-size - 2 - w, -size - h], [-size - 2 - w, size],
      [-w / 2, -size - h - 2], [-w / 2, size + 2], [size + 2, -h / 2], [-size - 2 - w, -h / 2]
    ];
    let box = null;
    for (const [ox, oy] of places) {
      const b = {x: sx + ox, y: sy + oy, w, h};
      if (!placed.some((o) => overlaps(o, b)) && !markers.some((m) => overlaps(m, b))) {
        box = b;
        break;
      }
    }
    if (!box) box = {x: sx + places[0][0], y: sy + places[0][1], w, h};
    ctx.fillText(text, box.x, box.y + h - 2);
    placed.push({text, ...box});
  }
  ctx.restore();
  return placed;
}
