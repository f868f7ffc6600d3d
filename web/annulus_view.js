// The partition in the annulus: the two circles (outer radius 1, inner e^(-2 pi L*)), each
// agent's sector shaded in its colour from its bar counter-clockwise to the next, the bars as
// radial lines, and points (centroids, agents) mapped by the server's tau (POST .../points).
//
//   const a = new AnnulusView(canvas);  await a.show(regionId, plan);  a.showFrame(regionId, frame);
//   a.destroy();

import {api} from './api.js';
import {agentColor, drawMarker} from './draw.js';
import {WorldView} from './world_view.js';

export class AnnulusView {
  constructor(canvas) {
    this.inner = null;
    this.sectors = [];  // {from, to, color}
    this.markers = [];  // {p, shape, color, label}
    this.busy = false;
    this.view = new WorldView(canvas, (ctx, v) => this.draw(ctx, v), {scaleBar: false});
    this.view.fit([-1.05, -1.05, 1.05, 1.05]);
  }

  destroy() {
    this.view.destroy();
  }

  async innerRadius(regionId) {
    if (this.inner === null || this.regionId !== regionId) {
      this.inner = (await api('GET', `/v1/regions/${regionId}/map`)).innerRadius;
      this.regionId = regionId;
    }
    return this.inner;
  }

  async toAnnulus(regionId, points) {
    if (!points.length) return [];
    const r = await api('POST', `/v1/regions/${regionId}/points`, {direction: 'TO_ANNULUS', points});
    return r.points;
  }

  sectorsOf(bars, colorOf) {
    return bars.map((b, k) => ({from: b.angle, to: bars[(k + 1) % bars.length].angle, color: colorOf(b)}));
  }

  async show(regionId, plan) {
    await this.innerRadius(regionId);
    const mapped = await this.toAnnulus(regionId, [...plan.centroids, ...plan.positions]);
    const n = plan.centroids.length;
    this.sectors = this.sectorsOf(plan.bars || [], (b) => agentColor(b.agent));
    this.markers = mapped.map(
        (p, i) => i < n ? {p, shape: 'cross', color: agentColor(i)} :
                          {p, shape: 'dot', color: agentColor(i - n), label: String(i - n)});
    this.view.invalidate();
  }

  // A live frame: at most one mapping request in flight, newer frames wait for the next turn.
  async showFrame(regionId, frame, colorOf) {
    if (this.busy) return;
    this.busy = true;
    try {
      await this.innerRadius(regionId);
      const active = frame.agents.filter((a) => a.mode !== 'AGENT_LOST');
      const mapped = await this.toAnnulus(regionId, active.flatMap((a) => [a.position, a.target]));
      this.sectors = this.sectorsOf(frame.bars || [], (b) => colorOf(b.agentId));
      this.markers = active.flatMap(
          (a, i) =>
              [{p: mapped[2 * i], shape: 'dot', color: colorOf(a.id), label: a.id},
               {p: mapped[2 * i + 1], shape: 'cross', color: colorOf(a.id)}]);
      this.view.invalidate();
    } finally {
      this.busy = false;
    }
  }

  draw(ctx, view) {
    if (this.inner === null) return;
    const [cx, cy] = view.toScreen({x: 0, y: 0});
    const r1 = view.scale, r0 = view.scale * this.inner;
    ctx.save();
    for (const s of this.sectors) {
      let to = s.to;
      while (to <= s.from) to += 2 * Math.PI;
      ctx.beginPath();
      // Screen y points down: angles are negated.
      ctx.arc(cx, cy, r1, -s.from, -to, true);
      ctx.arc(cx, cy, r0, -to, -s.from, false);
      ctx.closePath();
      ctx.globalAlpha = 0.25;
      ctx.fillStyle = s.color;
      ctx.fill();
      ctx.globalAlpha = 1;
    }
    ctx.strokeStyle = '#000';
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    ctx.arc(cx, cy, r1, 0, 2 * Math.PI);
    ctx.stroke();
    ctx.fillStyle = '#555';
    ctx.beginPath();
    ctx.arc(cx, cy, r0, 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
    ctx.lineWidth = 2.5;
    for (const s of this.sectors) {
      ctx.beginPath();
      ctx.moveTo(cx + r0 * Math.cos(s.from), cy - r0 * Math.sin(s.from));
      ctx.lineTo(cx + r1 * Math.cos(s.from), cy - r1 * Math.sin(s.from));
      ctx.stroke();
    }
    ctx.restore();
    for (const m of this.markers) drawMarker(ctx, view, m.p, {shape: m.shape, color: m.color, size: 5, label: m.label});
  }
}
