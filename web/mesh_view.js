// A region's conformal map as two pictures side by side: its mesh in the world and the same
// triangles in the annulus, each triangle coloured by |mu| (dark: conformal). Narrow parts'
// triangles (swept, not mapped conformally) are drawn grey.
//
//   const m = new MeshView(worldCanvas, annulusCanvas, await api('GET', `/v1/regions/${id}/mesh`));
//   m.destroy();

import {colormap} from './draw.js';
import {WorldView} from './world_view.js';

export class MeshView {
  constructor(worldCanvas, annulusCanvas, mesh) {
    this.mesh = mesh;
    const mu = mesh.mu || [];
    const main = mesh.mainFaces ?? mu.length;
    // The colour scale's top: the largest |mu| of the conformal part, at least 0.05 so that a
    // nearly exact map does not look distorted.
    let top = 0.05;
    for (let f = 0; f < main; ++f) top = Math.max(top, Math.min(mu[f], 1));
    this.top = top;
    this.colors = mu.map((m, f) => {
      if (f >= main) return '#bbb';
      const c = colormap(Math.min(m, top) / top);
      return `rgb(${c[0]},${c[1]},${c[2]})`;
    });
    this.world = new WorldView(worldCanvas, (ctx, v) => this.drawMesh(ctx, v, mesh.world));
    this.annulus = new WorldView(annulusCanvas, (ctx, v) => {
      this.drawMesh(ctx, v, mesh.annulus);
      ctx.fillStyle = '#000';
      ctx.font = '12px sans-serif';
      ctx.fillText(`|mu| 0 to ${top.toFixed(3)}  ·  inner radius ${(mesh.innerRadius || 0).toFixed(4)}`, 8, 16);
    }, {scaleBar: false});
    this.world.fit(bounds(mesh.world));
    this.annulus.fit([-1.05, -1.05, 1.05, 1.05]);
  }

  destroy() {
    this.world.destroy();
    this.annulus.destroy();
  }

  drawMesh(ctx, view, xy) {
    const t = this.mesh.triangles || [];
    const s = new Float64Array(xy.length);
    for (let v = 0; v < xy.length; v += 2) {
      const [sx, sy] = view.toScreen({x: xy[v], y: xy[v + 1]});
      s[v] = sx;
      s[v + 1] = sy;
    }
    ctx.lineWidth = 0.25;
    for (let f = 0; f < t.length / 3; ++f) {
      const a = 2 * t[3 * f], b = 2 * t[3 * f + 1], c = 2 * t[3 * f + 2];
      ctx.beginPath();
      ctx.moveTo(s[a], s[a + 1]);
      ctx.lineTo(s[b], s[b + 1]);
      ctx.lineTo(s[c], s[c + 1]);
      ctx.closePath();
      ctx.fillStyle = this.colors[f];
      ctx.strokeStyle = this.colors[f];
      ctx.fill();
      ctx.stroke();  // closes the hairline gaps antialiasing leaves between neighbours
    }
  }
}

function bounds(xy) {
  let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
  for (let v = 0; v < xy.length; v += 2) {
    x0 = Math.min(x0, xy[v]);
    x1 = Math.max(x1, xy[v]);
    y0 = Math.min(y0, xy[v + 1]);
    y1 = Math.max(y1, xy[v + 1]);
  }
  return [x0, y0, x1, y1];
}
