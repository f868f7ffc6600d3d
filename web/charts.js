// Small canvas charts for live figures: a line over the last seconds (imbalance, frame rate) and
// one bar per agent (workloads, with the equal share marked), each with its axes: time in seconds
// before now, values from 0 to the top in their unit. Both redraw on the caller's frame.
//
//   const chart = new LineChart(canvas, {seconds: 30, label: 'imbalance', unit: ''});  chart.push(t, v);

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
  constructor(canvas, {seconds = 30, label = '', unit = '', format = (v) => v.toFixed(3)} = {}) {
    Object.assign(this, {canvas, seconds, label, unit, format, points: []});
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
    const unit = this.unit ? ` ${this.unit}` : '';
    ctx.fillText(`${this.label}${last ? ': ' + this.format(last[1]) + unit : ''}`, 4, 12);
    // The time axis: seconds before now.
    ctx.fillStyle = '#555';
    ctx.fillText(`-${this.seconds} s`, 2, h - 4);
    ctx.fillText('now', w - 22, h - 4);
    this.axes = {time: [`-${this.seconds} s`, 'now'], unit: this.unit};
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
    ctx.fillText(`${this.format(hi)}${unit}`, w - 64, 12);
    ctx.fillText('0', w - 10, h - 14);
    this.axes.top = hi;
  }
}

// values[i] with labels[i] and colours[i]; a dashed line at the mean (the equal share), the top
// value in `unit` on the axis.
export function drawBars(canvas, values, labels, colors, {unit = ''} = {}) {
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
  ctx.fillStyle = '#555';
  ctx.fillText(`${hi.toPrecision(3)}${unit ? ' ' + unit : ''}`, 2, 10);
  ctx.fillText('equal share', w - 64, Math.max(10, y - 3));
}
