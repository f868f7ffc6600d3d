// A canvas that shows world metres: it fits a box, pans with a drag, zooms with the wheel (about
// the pointer) and draws a scale bar, and a north arrow where the caller says where north is
// (`north`, radians from the world's +x). Drawing is the caller's, in world coordinates through
// `toScreen`, and runs at most once per animation frame after `invalidate()`; `onMove(p)` hears
// the pointer's world position while it hovers.
//
//   const view = new WorldView(canvas, (ctx, view) => { ... view.toScreen(p) ... });
//   view.fit([xmin, ymin, xmax, ymax]);  view.invalidate();  ...  view.destroy();

import {held} from './held.js';

export class WorldView {
  // scaleBar: false for views that are not in metres (the annulus). background(ctx, view): what
  // changes only with the view or by invalidateBackground() (the region, the density), drawn
  // into a cached layer so that a live frame costs one copy of it.
  constructor(canvas, draw, {scaleBar = true, background = null} = {}) {
    this.canvas = canvas;
    this.showScaleBar = scaleBar;
    this.background = background;
    this.layer = null;  // {canvas, key}
    this.layerVersion = 0;
    this.ctx = canvas.getContext('2d');
    this.draw = draw;
    this.scale = 1;  // pixels (CSS) per metre
    this.cx = 0;     // world point at the canvas centre
    this.cy = 0;
    this.pending = false;
    this.lastDrawMs = 0;
    this.onDrawn = null;  // (drawMs) after each draw
    this.onMove = null;   // (world point) while the pointer hovers, not while it drags
    this.north = null;    // radians from +x: a north arrow in the top right corner
    this.bounds = null;
    this.attachInput();
    this.resizeObserver = new ResizeObserver(() => this.invalidate());
    this.resizeObserver.observe(canvas);
    this.destroyed = false;
    ++held.views;
  }

  // Shows `bounds` whole, centred; applied when the canvas has a size (one not yet laid out or
  // hidden has none).
  fit(bounds) {
    this.bounds = bounds;
    this.fitPending = true;
    this.applyFit();
    this.invalidate();
  }

  applyFit() {
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (!this.fitPending || !w || !h) return;
    this.fitPending = false;
    const [x0, y0, x1, y1] = this.bounds;
    this.scale = 0.9 * Math.min(w / Math.max(x1 - x0, 1e-9), h / Math.max(y1 - y0, 1e-9));
    this.cx = (x0 + x1) / 2;
    this.cy = (y0 + y1) / 2;
  }

  // World metres to CSS pixels (y up in the world, down on the screen).
  toScreen(p) {
    return [
      this.canvas.clientWidth / 2 + (p.x - this.cx) * this.scale,
      this.canvas.clientHeight / 2 - (p.y - this.cy) * this.scale
    ];
  }
  toWorld(sx, sy) {
    return {
      x: this.cx + (sx - this.canvas.clientWidth / 2) / this.scale,
      y: this.cy - (sy - this.canvas.clientHeight / 2) / this.scale
    };
  }

  invalidateBackground() {
    ++this.layerVersion;
    this.invalidate();
  }

  invalidate() {
    if (this.pending || this.destroyed) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.render();
    });
  }

  render() {
    const t0 = performance.now();
    const dpr = window.devicePixelRatio || 1;
    const w = this.canvas.clientWidth, h = this.canvas.clientHeight;
    if (this.canvas.width !== Math.round(w * dpr) || this.canvas.height !== Math.round(h * dpr)) {
      this.canvas.width = Math.round(w * dpr);
      this.canvas.height = Math.round(h * dpr);
    }
    this.applyFit();
    const ctx = this.ctx;
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    if (this.background) {
      const key = [this.scale, this.cx, this.cy, w, h, dpr, this.layerVersion].join();
      if (!this.layer || this.layer.key !== key) {
        const layer = this.layer ? this.layer.canvas : document.createElement('canvas');
        layer.width = this.canvas.width;
        layer.height = this.canvas.height;
        const lctx = layer.getContext('2d');
        lctx.setTransform(dpr, 0, 0, dpr, 0, 0);
        lctx.clearRect(0, 0, w, h);
        this.background(lctx, this);
        this.layer = {canvas: layer, key};
      }
      ctx.drawImage(this.layer.canvas, 0, 0, w, h);
    }
    this.draw(ctx, this);
    if (this.showScaleBar) this.drawScaleBar(ctx, w, h);
    if (this.north !== null) this.drawNorth(ctx, w);
    this.lastDrawMs = performance.now() - t0;
    if (this.onDrawn) this.onDrawn(this.lastDrawMs);
  }

  // A bar of 1, 2 or 5 times a power of ten metres, about a fifth of the width.
  drawScaleBar(ctx, w, h) {
    const target = w / 5 / this.scale;
    const p = Math.pow(10, Math.floor(Math.log10(target)));
    const metres = [5, 2, 1].map((m) => m * p).find((m) => m <= target) || p;
    const px = metres * this.scale;
    const x = 12, y = h - 14;
    ctx.save();
    ctx.strokeStyle = '#000';
    ctx.fillStyle = '#000';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x, y - 5);
    ctx.lineTo(x, y);
    ctx.lineTo(x + px, y);
    ctx.lineTo(x + px, y - 5);
    ctx.stroke();
    ctx.font = '12px sans-serif';
    ctx.fillText(metres >= 1000 ? `${metres / 1000} km` : `${metres} m`, x + 4, y - 6);
    ctx.restore();
    this.scaleBar = {metres, pixels: px};
  }

  // An arrow pointing north (screen y is down), "N" at its head.
  drawNorth(ctx, w) {
    const x = w - 26, y = 34, len = 18;
    const dx = Math.cos(this.north), dy = -Math.sin(this.north);
    ctx.save();
    ctx.strokeStyle = '#000';
    ctx.fillStyle = '#000';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(x - dx * len, y - dy * len);
    ctx.lineTo(x + dx * len, y + dy * len);
    ctx.stroke();
    ctx.beginPath();  // the head
    ctx.moveTo(x + dx * len, y + dy * len);
    ctx.lineTo(x + dx * (len - 7) - dy * 5, y + dy * (len - 7) + dx * 5);
    ctx.lineTo(x + dx * (len - 7) + dy * 5, y + dy * (len - 7) - dx * 5);
    ctx.closePath();
    ctx.fill();
    ctx.font = 'bold 12px sans-serif';
    ctx.textAlign = 'center';
    ctx.textBaseline = 'middle';
    ctx.fillText('N', x + dx * (len + 9), y + dy * (len + 9));
    ctx.restore();
    this.northArrow = {x, y, dx, dy};
  }

  attachInput() {
    let drag = null;
    this.canvas.addEventListener('pointerdown', (e) => {
      drag = {x: e.clientX, y: e.clientY, cx: this.cx, cy: this.cy, moved: false};
      this.canvas.setPointerCapture(e.pointerId);
    });
    this.canvas.addEventListener('pointermove', (e) => {
      if (!drag) {
        if (this.onMove) {
          const r = this.canvas.getBoundingClientRect();
          this.onMove(this.toWorld(e.clientX - r.left, e.clientY - r.top));
        }
        return;
      }
      const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
      if (Math.abs(dx) + Math.abs(dy) > 3) drag.moved = true;
      this.cx = drag.cx - dx / this.scale;
      this.cy = drag.cy + dy / this.scale;
      this.invalidate();
    });
    this.canvas.addEventListener('pointerup', (e) => {
      const wasClick = drag && !drag.moved;
      drag = null;
      if (wasClick && this.onClick) {
        const r = this.canvas.getBoundingClientRect();
        this.onClick(this.toWorld(e.clientX - r.left, e.clientY - r.top), e);
      }
    });
    this.canvas.addEventListener('wheel', (e) => {
      e.preventDefault();
      const r = this.canvas.getBoundingClientRect();
      const sx = e.clientX - r.left, sy = e.clientY - r.top;
      const before = this.toWorld(sx, sy);
      this.scale *= Math.exp(-e.deltaY * 0.0015);
      const after = this.toWorld(sx, sy);
      this.cx += before.x - after.x;
      this.cy += before.y - after.y;
      this.invalidate();
    }, {passive: false});
    this.canvas.addEventListener('dblclick', () => {
      if (this.bounds) this.fit(this.bounds);
    });
  }

  // Stops observing the canvas and drawing; the page that made the view calls it when it goes.
  destroy() {
    if (this.destroyed) return;
    this.destroyed = true;
    this.resizeObserver.disconnect();
    --held.views;
  }
}
