// Small canvas charts for live figures: a line over the last seconds (imbalance, frame rate) and
// one bar per agent (workloads, with the equal share marked). Both redraw on the caller's frame.
//
//   const chart = new LineChart(canvas, {seconds: 30, label: 'imbalance'});  chart.push(t, v);

function prepare(canvas) {
  const dpr = window.devicePixelRatio || 1;
  const w = canvas.clientWidth, h = canvas.clientHeight;
  if (canvas.width !== Math.round(w * dpr)) canvas.width = Math.round(w * dpr);
  if (canvas.height !== Math.round(h * dpr)) canvas.height = Math.round(h * dpr);
  const ctx = canvas.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, h);
  ctx.font = '11px sans-serif';
  return {ctx, w, h};
}

export class LineChart {
  constructor(canvas, {seconds = 30, label = '', format = (v) => v.toFixed(3)} = {}) {
    Object.assign(this, {canvas, seconds, label, format, points: []});
  }
  push(t, v) {
    this.points.push([t, v]);
    while (this.points.length && this.points[0][0] < t - this.seconds) this.points.shift();
  }
  draw() {
    const {ctx, w, h} = prepare(this.canvas);
    const pts = this.points;
    ctx.fillStyle = '#000';
    const last = pts.length ? pts[pts.length - 1] : null;
    ctx.fillText(`${this.label}${last ? ': ' + this.format(last[1]) : ''}`, 4, 12);
    if (pts.length < 2) return;
    const t1 = last[0], t0 = t1 - this.seconds;
    let hi = 0;
    for (const [, v] of pts) hi = Math.max(hi, v);
    hi = hi > 0 ? hi * 1.1 : 1;
    ctx.strokeStyle = '#999';
    ctx.beginPath();
    ctx.moveTo(0, h - 1);
    ctx.lineTo(w, h - 1);
    ctx.stroke();
    ctx.strokeStyle = '#0072B2';
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    pts.forEach(([t, v], i) => {
      const x = ((t - t0) / this.seconds) * w, y = h - 2 - (v / hi) * (h - 18);
      if (i === 0)
        ctx.moveTo(x, y);
      else
        ctx.lineTo(x, y);
    });
    ctx.stroke();
    ctx.fillStyle = '#555';
    ctx.fillText(this.format(hi), w - 48, 12);
  }
}

// values[i] with labels[i] and colours[i]; a dashed line at the mean (the equal share).
export function drawBars(canvas, values, labels, colors) {
  const {ctx, w, h} = prepare(canvas);
  if (!values.length) return;
  const hi = Math.max(...values) * 1.1 || 1;
  const bw = w / values.length;
  values.forEach((v, i) => {
    const bh = (v / hi) * (h - 16);
    ctx.fillStyle = colors[i];
    ctx.fillRect(i * bw + 1, h - 12 - bh, Math.max(1, bw - 2), bh);
    ctx.strokeStyle = '#000';
    ctx.lineWidth = 0.5;
    ctx.strokeRect(i * bw + 1, h - 12 - bh, Math.max(1, bw - 2), bh);
    if (bw > 18) {
      ctx.fillStyle = '#000';
      ctx.fillText(labels[i], i * bw + 2, h - 1, bw - 2);
    }
  });
  const mean = values.reduce((a, b) => a + b, 0) / values.length;
  const y = h - 12 - (mean / hi) * (h - 16);
  ctx.strokeStyle = '#000';
  ctx.setLineDash([4, 3]);
  ctx.beginPath();
  ctx.moveTo(0, y);
  ctx.lineTo(w, y);
  ctx.stroke();
  ctx.setLineDash([]);
}
