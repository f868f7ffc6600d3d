// A live session: the region and obstacle, the density as a colour map, the bars, and for each
// agent its setpoint (dot), last reported position (square), target (cross, joined to its setpoint
// by a dashed line of its colour) and trail; lost agents crossed out; labels placed clear of one
// another. A site uploaded in longitude/latitude has a north arrow and the cursor's longitude and
// latitude. Beside it: workloads and imbalance as live charts, frame rate and latency, the agents'
// table (with each one's control: running, paused, stopped), the annulus view on demand, and
// pause, resume, emergency stop, join, leave, density and gains controls. The frames come from the
// session's event stream, which reconnects by itself.
//
//   await showLive(main, 'ses_...', scope);  ...  scope.close();
//
// window.covplanLive exposes what was drawn (tick, agents' screen positions, bar pieces) and the frame-time
// figures, for the browser tests and the benchmark.

import {AnnulusView} from './annulus_view.js';
import {api, openEvents} from './api.js';
import {drawBars, LineChart} from './charts.js';
import {el, field, fmt, toast} from './dom.js';
import {agentColor, barPieces, boundsOf, densityImage, drawDensity, drawMarker, drawPolyline, drawRegion, inRegion, placeLabels, regionRings} from './draw.js';
import {listAll} from './regions_page.js';
import {WorldView} from './world_view.js';

const kTrailSeconds = 10;
const kTrailStepMs = 200;
// The table and the charts are text and layout, dearer than the canvas: 4 times a second.
const kPanelStepMs = 250;

export async function showLive(main, id, scope) {
  const session = await api('GET', `/v1/sessions/${id}`);
  const region = await api('GET', `/v1/regions/${session.spec.regionId}`);
  if (scope.closed) return;  // left while loading: open nothing
  const rings = regionRings(region);
  const st = {
    session,
    frame: null,
    fresh: false,
    density: null,
    revision: null,
    colors: new Map(),
    trails: new Map(),
    panelDue: false,
    panelAt: -Infinity,
    placing: false,
    joinAt: null,
    components: [],
    stopped: false,
  };
  const colorOf = (agentId) => {
    if (!st.colors.has(agentId)) st.colors.set(agentId, agentColor(st.colors.size));
    return st.colors.get(agentId);
  };

  // What the tests and the benchmark read.
  const stats = {
    frames: 0,
    draws: 0,
    drawMs: [],
    rafGapsMs: [],
    latencyMs: [],
    state: 'connecting',
    drawn: null,
    reconnects: 0,
    reset() {
      this.drawMs = [];
      this.rafGapsMs = [];
      this.latencyMs = [];
      this.draws = 0;
      this.frames = 0;
    }
  };
  window.covplanLive = stats;

  const badge = el('span', {className: 'badge', 'data-test': 'stream-state'}, 'connecting');
  const rateText = el('span', {'data-test': 'fps'}, '–');
  const latencyText = el('span', {'data-test': 'latency'}, '–');
  const tickText = el('span', {'data-test': 'tick'}, '–');
  const canvas = el('canvas', {className: 'world live', 'data-test': 'live-world'});
  const workloads = el('canvas', {className: 'bars', 'data-test': 'workloads'});
  const imbalanceCanvas = el('canvas', {className: 'chart', 'data-test': 'imbalance'});
  const fpsCanvas = el('canvas', {className: 'chart', 'data-test': 'fps-chart'});
  const annulusCanvas = el('canvas', {className: 'annulus', 'data-test': 'live-annulus', hidden: true});
  const showAnnulus = el('input', {type: 'checkbox', 'data-test': 'show-annulus'});
  const tbody = el('tbody', {'data-test': 'agents'});
  // The imbalance is relative ((largest - smallest workload) / mean): no unit.
  const imbalance = new LineChart(imbalanceCanvas, {label: 'imbalance', format: (v) => v.toFixed(4)});
  const fps = new LineChart(fpsCanvas, {label: 'frame rate', unit: 'frames/s', format: (v) => v.toFixed(1)});
  const annulus = scope.own(new AnnulusView(annulusCanvas));
  showAnnulus.addEventListener('change', () => {
    annulusCanvas.hidden = !showAnnulus.checked;
    annulus.view.invalidate();
  });

  // Controls: every one is a PATCH of the session, as any client would send it.
  const update = async (body, what) => {
    try {
      await api('PATCH', `/v1/sessions/${id}`, body);
      toast(`${what}: done`, 'info');
    } catch (e) {
      toast(e);
    }
  };
  // Pause holds every setpoint (braking within the session's limits), an emergency stop holds at
  // once, resume lets them go on; per agent from its row.
  const pauseButton = el('button', {'data-test': 'pause', onclick: () => update({pause: {}}, 'pause')}, 'Pause');
  const resumeButton = el('button', {'data-test': 'resume', onclick: () => update({resume: {}}, 'resume')}, 'Resume');
  const stopButton = el('button', {
    className: 'danger',
    'data-test': 'emergency-stop',
    onclick: () => update({pause: {emergency: true}}, 'emergency stop')
  },
                        'Emergency stop');
  const joinId = el('input', {type: 'text', placeholder: 'new agent id', 'data-test': 'join-id'});
  const placeButton =
      el('button', {
        'data-test': 'join-place',
        onclick: () => {
          st.placing = true;
          toast('Click inside the region where the agent starts', 'info');
        }
      },
         'place…');
  const joinButton =
      el('button', {
        'data-test': 'join',
        onclick: () => {
          if (!joinId.value) {
            toast('join: the agent needs an id');
            return;
          }
          const join = {id: joinId.value};
          if (st.joinAt) join.position = st.joinAt;
          st.joinAt = null;
          update({join}, `join ${joinId.value}`);
        }
      },
         'Join');
  const kPsi =
      el('input', {type: 'number', step: 0.1, 'data-test': 'k-psi', value: session.spec.parameters?.kPsi ?? ''});
  const kP = el('input', {type: 'number', step: 0.1, 'data-test': 'k-p', value: session.spec.parameters?.kP ?? ''});
  const gainsButton =
      el('button', {
        'data-test': 'gains',
        onclick: () => {
          const gains = {};
          if (kPsi.value !== '') gains.kPsi = Number(kPsi.value);
          if (kP.value !== '') gains.kP = Number(kP.value);
          update({gains}, 'gains');
        }
      },
         'Set gains');
  const densityKind =
      el('select', {'data-test': 'density-kind'}, el('option', {value: 'uniform'}, 'uniform'),
         el('option', {value: 'drawn'}, 'drawn: click the region'), el('option', {value: 'stored'}, 'stored'));
  const stored = el('select', {'data-test': 'density-id'});
  listAll('/v1/densities', 'densities')
      .then((ds) => stored.replaceChildren(...ds.map((d) => el('option', {value: d.id}, d.id))))
      .catch(toast);
  const sigma = el('input', {type: 'number', min: 0.1, step: 0.5, value: 8, 'data-test': 'sigma'});
  const densityButton =
      el('button', {
        'data-test': 'density',
        onclick: () => {
          if (densityKind.value === 'stored') return update({densityId: stored.value}, 'density');
          if (densityKind.value === 'drawn') {
            if (!st.components.length) {
              toast('density: click the region to add Gaussian components first');
              return;
            }
            const components = st.components.map(
                (c) => ({weight: 1, mean: {x: c.x, y: c.y}, covariance: [c.s * c.s, 0, 0, c.s * c.s]}));
            st.components = [];
            return update({density: {gaussianMixture: {floor: 1e-4, components}}}, 'density');
          }
          return update({density: {uniform: {}}}, 'density');
        }
      },
         'Set density');
  const deleteButton =
      el('button', {
        className: 'danger',
        onclick: async () => {
          if (!confirm(`Delete ${id}?`)) return;
          try {
            await api('DELETE', `/v1/sessions/${id}`);
            location.hash = '#/sessions';
          } catch (e) {
            toast(e);
          }
        }
      },
         'Delete session');

  // What the session's density is now, in words, beside the selector (which says what to send).
  const densityNow = el('span', {className: 'figures', 'data-test': 'density-now'}, '');
  const describeDensity = (s, model) => {
    if (s.densityId) return `live: stored ${s.densityId}`;
    if (model?.gaussianMixture) {
      const n = (model.gaussianMixture.components || []).length;
      return `live: Gaussian mixture, ${n} component${n === 1 ? '' : 's'}, floor ${fmt(model.gaussianMixture.floor || 0)}/m²`;
    }
    if (model?.raster) return `live: raster ${model.raster.width} x ${model.raster.height}`;
    return 'live: uniform';
  };
  const loadDensity = async () => {
    const s = st.session.spec;
    let model = s.density;
    if (s.densityId) model = (await api('GET', `/v1/densities/${s.densityId}`)).density;
    densityNow.textContent = describeDensity(s, model);
    // The selector starts from what is live (a stored density selected, a drawn one as drawn);
    // later it is the user's, whatever the session's changes.
    if (st.densitySelected) {
      // as the user left it
    } else if (s.densityId) {
      densityKind.value = 'stored';
      stored.value = s.densityId;
    } else if (model?.gaussianMixture) {
      densityKind.value = 'drawn';
    } else {
      densityKind.value = 'uniform';
    }
    st.densitySelected = true;
    st.density = densityImage(model || {uniform: {}}, rings);
    stats.densityRevision = Number(st.session.revision);
    view.invalidateBackground();
  };

  const view = scope.own(new WorldView(canvas, (ctx, v) => drawLive(ctx, v), {
    background: (ctx, v) => {
      drawRegion(ctx, v, rings);
      drawDensity(ctx, v, st.density);
      drawRegion(ctx, v, rings, {fill: false});
    }
  }));
  view.onClick = (p) => {
    if (!inRegion(p, rings)) return;
    if (st.placing) {
      st.placing = false;
      st.joinAt = p;
      toast(`${joinId.value || 'the new agent'} starts at (${fmt(p.x, 1)}, ${fmt(p.y, 1)}): press Join`, 'info');
    } else if (densityKind.value === 'drawn') {
      st.components.push({x: p.x, y: p.y, s: Number(sigma.value) || 8});
      toast(`${st.components.length} component(s): press Set density`, 'info');
    }
  };
  view.onDrawn = (ms) => {
    stats.drawMs.push(ms);
    ++stats.draws;
  };
  window.covplanLiveView = view;  // for the browser tests: world to screen

  // A site given in longitude/latitude: north, and the cursor in degrees (the server's own
  // conversion, one request in flight at a time; the newest position wins).
  const cursorText = el('span', {'data-test': 'cursor'}, '–');
  const lonLat = region.frame && region.frame.crs === 'EPSG:4326';
  if (lonLat) view.north = Math.PI / 2 - ((region.frame.rotationDeg || 0) * Math.PI) / 180;
  let cursorBusy = false, cursorNext = null;
  const showCursor = async (p) => {
    cursorNext = p;
    if (cursorBusy) return;
    cursorBusy = true;
    try {
      while (cursorNext && !scope.closed) {
        const at = cursorNext;
        cursorNext = null;
        const metres = `${fmt(at.x, 2)}, ${fmt(at.y, 2)} m`;
        if (!lonLat) {
          cursorText.textContent = metres;
          continue;
        }
        const r = await api('POST', `/v1/regions/${region.id}/points`, {direction: 'TO_INPUT', points: [at]});
        const q = r.points[0];
        cursorText.textContent = `${metres} · ${q.y.toFixed(7)}° ${q.y >= 0 ? 'N' : 'S'}, ` +
            `${Math.abs(q.x).toFixed(7)}° ${q.x >= 0 ? 'E' : 'W'}`;
        cursorText.dataset.lon = q.x;
        cursorText.dataset.lat = q.y;
      }
    } catch (e) {
      cursorText.textContent = '–';
    } finally {
      cursorBusy = false;
    }
  };
  view.onMove = showCursor;

  // Each agent's sector shaded in its colour: the triangles of a map of the session's free space
  // (its largest robot radius) by the angle of their image in the annulus, between the agent's bar
  // and the next. A coarse map (4,000 vertices at most) is enough for a tint under the exact bars,
  // and costs a seventh of a 20,000-vertex one. One Path2D per sector in world coordinates, made
  // again at most twice a second when a bar has turned by more than 0.01 rad, painted into a
  // layer of its own that each frame copies.
  const shading = {mesh: null, angles: null, key: null, paths: [], layer: null, layerKey: null, madeAt: -Infinity};
  const radius = Math.max(Number(session.spec.robotRadius) || 0, ...(session.spec.agents || []).map((a) => Number(a.robotRadius) || 0));
  {
    const vertices = Math.min(Number(session.spec.targetVertices) || 4000, 4000);
    const query = [`target_vertices=${vertices}`, radius > 0 ? `robot_radius=${radius}` : ''].filter(Boolean).join('&');
    api('GET', `/v1/regions/${region.id}/mesh?${query}`)
        .then((mesh) => {
          const t = mesh.triangles || [], a = mesh.annulus || [];
          shading.angles = new Float64Array(t.length / 3);
          for (let k = 0; k < t.length / 3; ++k) {
            let x = 0, y = 0;
            for (let j = 0; j < 3; ++j) {
              x += a[2 * t[3 * k + j]];
              y += a[2 * t[3 * k + j] + 1];
            }
            shading.angles[k] = Math.atan2(y, x);
          }
          shading.mesh = mesh;
          view.invalidate();
        })
        .catch(() => {});
  }
  function shadeSectors(ctx, v, bars) {
    const mesh = shading.mesh;
    if (!mesh || !bars.length) return 0;
    const key = bars.map((b) => `${b.agentId}:${Math.round(b.angle * 100)}`).join();
    const now = performance.now();
    if (key !== shading.key && (now - shading.madeAt >= 500 || shading.paths.length !== bars.length)) {
      shading.key = key;
      shading.madeAt = now;
      const n = bars.length, w = mesh.world, t = mesh.triangles;
      const turn = (x) => ((x % (2 * Math.PI)) + 2 * Math.PI) % (2 * Math.PI);
      // The sectors by their bars' angles, turned to start at 0: a triangle's sector is the last
      // bar at or before its angle (binary search), the last sector wrapping round past 2 pi.
      const base = bars[0].angle;
      const starts = bars.map((b) => turn(b.angle - base));
      const sectors = bars.map((b) => ({agentId: b.agentId, path: new Path2D()}));
      for (let k = 0; k < shading.angles.length; ++k) {
        const a = turn(shading.angles[k] - base);
        let lo = 0, hi = n - 1;
        while (lo < hi) {
          const mid = (lo + hi + 1) >> 1;
          if (starts[mid] <= a) lo = mid; else hi = mid - 1;
        }
        const p = sectors[lo].path, i = 2 * t[3 * k], j = 2 * t[3 * k + 1], m = 2 * t[3 * k + 2];
        p.moveTo(w[i], w[i + 1]);
        p.lineTo(w[j], w[j + 1]);
        p.lineTo(w[m], w[m + 1]);
        p.closePath();
      }
      shading.paths = sectors;
    }
    const dpr = window.devicePixelRatio || 1;
    const cw = ctx.canvas.width, ch = ctx.canvas.height;
    const [ox, oy] = v.toScreen({x: 0, y: 0});
    const layerKey = [shading.key, cw, ch, v.scale, ox, oy, ...shading.paths.map((s) => colorOf(s.agentId))].join();
    if (layerKey !== shading.layerKey) {
      shading.layerKey = layerKey;
      if (!shading.layer) shading.layer = document.createElement('canvas');
      const layer = shading.layer;
      layer.width = cw;
      layer.height = ch;
      const lctx = layer.getContext('2d');
      lctx.setTransform(dpr * v.scale, 0, 0, -dpr * v.scale, dpr * ox, dpr * oy);
      lctx.globalAlpha = 0.22;
      for (const s of shading.paths) {
        lctx.fillStyle = colorOf(s.agentId);
        lctx.fill(s.path);
      }
    }
    ctx.save();
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.drawImage(shading.layer, 0, 0);
    ctx.restore();
    return shading.paths.length;
  }

  function drawLive(ctx, v) {
    const f = st.frame;
    if (!f) return;
    const shaded = shadeSectors(ctx, v, f.bars || []);
    let barPiecesDrawn = 0;
    for (const bar of f.bars || []) {
      for (const piece of barPieces(bar)) {
        drawPolyline(ctx, v, piece, {color: '#000', width: 2.5});
        ++barPiecesDrawn;
      }
    }
    for (const [agentId, trail] of st.trails) {
      drawPolyline(ctx, v, trail.map((t) => t.p), {color: colorOf(agentId), width: 1.5});
    }
    const drawn = [];
    for (const a of f.agents || []) {
      const c = colorOf(a.id);
      // A lost agent has no setpoint: it is marked where it last reported, if it ever did.
      const at = a.mode === 'AGENT_LOST' ? a.reported : a.position;
      if (a.mode === 'AGENT_LOST') {
        drawMarker(ctx, v, at, {shape: 'lost', size: 6, label: `${a.id} lost`});
      } else {
        // The target joined to its robot's setpoint, dashed, in the robot's colour.
        if (a.target && at) {
          ctx.save();
          ctx.setLineDash([4, 4]);
          drawPolyline(ctx, v, [at, a.target], {color: c, width: 1});
          ctx.restore();
        }
        drawMarker(ctx, v, a.target, {shape: 'cross', color: c, size: 6});
        if (a.reported) drawMarker(ctx, v, a.reported, {shape: 'square', color: c, size: 5});
        drawMarker(ctx, v, at, {shape: 'dot', color: c, size: 5});
      }
      const [sx, sy] = at ? v.toScreen(at) : [NaN, NaN];
      const control = a.control && a.control !== 'CONTROL_RUNNING' ? ` (${a.control.replace('CONTROL_', '').toLowerCase()})` : '';
      const label = a.mode === 'AGENT_LOST' ? `${a.id} lost` : `${a.id}${control}`;
      drawn.push({id: a.id, x: at ? at.x : null, y: at ? at.y : null, sx, sy, mode: a.mode, label, control: a.control});
    }
    const labels = placeLabels(ctx, drawn.map((d) => ({sx: d.sx, sy: d.sy, text: d.label})));
    stats.drawn = {tick: Number(f.tick), agents: drawn, barPieces: barPiecesDrawn, labels, shaded};
  }

  // The agents' table: one row per agent, kept and refilled.
  const rows = new Map();
  const cells = ['mode', 'control', 'x', 'y', 'reported', 'target', 'workload', 'setpoint', 'battery'];
  function updateTable(f) {
    const seen = new Set();
    for (const a of f.agents || []) {
      seen.add(a.id);
      let row = rows.get(a.id);
      if (!row) {
        const swatch = el('span', {className: 'swatch'});
        swatch.style.background = colorOf(a.id);
        row = {tr: el('tr', {'data-agent': a.id}), td: {}};
        row.tr.append(el('td', {}, swatch, a.id));
        for (const k of cells) {
          row.td[k] = el('td', {className: 'num', 'data-cell': k});
          row.tr.append(row.td[k]);
        }
        // Pause or resume this agent alone, as its control is now.
        row.pause = el('button', {
          'data-test': 'agent-pause',
          onclick: () => {
            const paused = row.tr.dataset.control && row.tr.dataset.control !== 'CONTROL_RUNNING';
            update(paused ? {resume: {agentIds: [a.id]}} : {pause: {agentIds: [a.id]}},
                   `${paused ? 'resume' : 'pause'} ${a.id}`);
          }
        },
                       'pause');
        row.tr.append(el(
            'td', {}, row.pause,
            el('button', {'data-test': 'leave', onclick: () => update({leave: a.id}, `leave ${a.id}`)}, 'leave')));
        rows.set(a.id, row);
        tbody.append(row.tr);
      }
      row.td.mode.textContent = a.mode === 'AGENT_LOST' ? 'lost' : 'active';
      const control = a.control || 'CONTROL_RUNNING';
      row.tr.dataset.control = control;
      row.td.control.textContent = control.replace('CONTROL_', '').toLowerCase();
      row.pause.textContent = control === 'CONTROL_RUNNING' ? 'pause' : 'resume';
      row.td.battery.textContent = a.battery !== undefined ? `${Math.round(100 * a.battery)} %` : '–';
      row.td.battery.title = [a.operatingMode, a.error].filter(Boolean).join(' · ');
      row.tr.classList.toggle('lost', a.mode === 'AGENT_LOST');
      row.td.x.textContent = a.position ? a.position.x.toFixed(3) : '–';
      row.td.y.textContent = a.position ? a.position.y.toFixed(3) : '–';
      row.td.reported.textContent = a.reported ? `${a.reported.x.toFixed(2)}, ${a.reported.y.toFixed(2)}` : '–';
      row.td.target.textContent = a.target ? `${a.target.x.toFixed(2)}, ${a.target.y.toFixed(2)}` : '–';
      const lost = a.mode === 'AGENT_LOST';
      row.td.workload.textContent = lost ? '–' : fmt(a.workload);
      row.td.setpoint.textContent = lost ? '–' : (a.setpointMode || '').replace('SETPOINT_', '').toLowerCase();
    }
    for (const [agentId, row] of rows) {
      if (!seen.has(agentId)) {
        row.tr.remove();
        rows.delete(agentId);
        st.trails.delete(agentId);
      }
    }
    tbody.dataset.tick = f.tick;
  }

  // One animation loop: it measures the gaps between animation frames (a gap much longer than
  // the display's interval is a dropped frame) and draws when a frame came in since the last.
  let lastRaf = null;
  let lastFps = {t: performance.now(), frames: 0};
  const loop = (now) => {
    if (st.stopped) return;
    // Armed first: a frame the page cannot draw is an error on the console, not a frozen page.
    requestAnimationFrame(loop);
    if (lastRaf !== null) stats.rafGapsMs.push(now - lastRaf);
    lastRaf = now;
    if (stats.rafGapsMs.length > 20000) stats.rafGapsMs.splice(0, 10000);
    if (stats.drawMs.length > 20000) stats.drawMs.splice(0, 10000);
    let drew = false;
    if (st.fresh) {
      st.fresh = false;
      view.render();
      st.panelDue = true;
      drew = true;
    }
    // On an animation frame of its own (at 20 Hz two of three have no draw), so that the canvas
    // and the panel together never overrun one.
    if (!drew && st.panelDue && now - st.panelAt >= kPanelStepMs) {
      st.panelDue = false;
      st.panelAt = now;
      const f = st.frame;
      updateTable(f);
      const active = (f.agents || []).filter((a) => a.mode !== 'AGENT_LOST');
      drawBars(workloads, active.map((a) => a.workload), active.map((a) => a.id), active.map((a) => colorOf(a.id)),
               {unit: 'work units'});
      imbalance.draw();
      fps.draw();
      tickText.textContent = f.tick;
      if (showAnnulus.checked) annulus.showFrame(st.session.spec.regionId, f, colorOf).catch(() => {});
    }
    if (now - lastFps.t >= 1000) {
      const rate = ((stats.frames - lastFps.frames) * 1000) / (now - lastFps.t);
      lastFps = {t: now, frames: stats.frames};
      rateText.textContent = rate.toFixed(1);
      fps.push(now / 1000, rate);
      const recent = stats.latencyMs.slice(-40).sort((a, b) => a - b);
      if (recent.length) latencyText.textContent = `${recent[Math.floor(recent.length / 2)].toFixed(1)} ms`;
    }
  };
  requestAnimationFrame(loop);

  const onFrame = (f) => {
    ++stats.frames;
    if (f.time) stats.latencyMs.push(Date.now() - Date.parse(f.time));
    if (stats.latencyMs.length > 20000) stats.latencyMs.splice(0, 10000);
    const now = performance.now();
    for (const a of f.agents || []) {
      if (a.mode === 'AGENT_LOST') {
        st.trails.delete(a.id);
        continue;
      }
      let trail = st.trails.get(a.id);
      if (!trail) st.trails.set(a.id, trail = []);
      // A point every 0.2 s at most: 50 per trail, whatever the frame rate.
      if (trail.length > 1 && now - trail[trail.length - 2].t < kTrailStepMs)
        trail[trail.length - 1] = {t: now, p: a.position};
      else
        trail.push({t: now, p: a.position});
      while (trail.length && trail[0].t < now - kTrailSeconds * 1000) trail.shift();
    }
    imbalance.push(now / 1000, f.imbalance || 0);
    if (st.revision !== null && f.revision !== st.revision) {
      // The definition changed (a density, a join, a leave): read it again for the density.
      api('GET', `/v1/sessions/${id}`)
          .then((s) => {
            st.session = s;
            return loadDensity();
          })
          .catch(toast);
    }
    st.revision = f.revision;
    st.frame = f;
    st.fresh = true;
  };
  scope.own(() => {
    st.stopped = true;
  });
  const stream = openEvents(`/v1/sessions/${id}/events`, {
    onFrame,
    onState: (state, detail) => {
      if (state === 'reconnecting' && stats.state !== 'reconnecting') ++stats.reconnects;
      stats.state = state;
      badge.textContent = state === 'open' ? 'live' : state;
      badge.title = detail;
      badge.className = `badge ${state}`;
    },
  });
  scope.own(() => stream.close());

  main.replaceChildren(
      el('h1', {}, 'Session ', el('code', {}, id), ' ', badge),
      el('p', {className: 'figures'}, 'tick ', tickText, ' · ', rateText, ' frames/s · latency ', latencyText,
         ' · region ', el('a', {href: `#/regions/${region.id}`}, region.id), ' · cursor ', cursorText),
      el('div', {className: 'row'}, canvas,
         el('div', {className: 'side'}, el('h3', {}, 'Workloads'), workloads, imbalanceCanvas, fpsCanvas,
            el('label', {}, showAnnulus, ' annulus view'), annulusCanvas)),
      el('p', {className: 'legend'},
         'dot: setpoint · square: reported position · cross: target (its sector\'s centroid), dashed to its setpoint · ' +
             'line: the last 10 s · X: lost. Drag to pan, wheel to zoom, double-click to fit.'),
      el('div', {className: 'controls'}, pauseButton, resumeButton, stopButton),
      el('div', {className: 'controls'}, field('Join', joinId), placeButton, joinButton, field('k_psi', kPsi),
         field('k_p', kP), gainsButton, field('Density', densityKind), field('Stored', stored), field('σ, m', sigma),
         densityButton, densityNow, deleteButton),
      el('table', {className: 'list small'},
         el('thead', {}, el('tr', {}, ...['agent', ...cells, ''].map((h) => el('th', {}, h)))), tbody));
  view.fit(boundsOf(rings.outer));
  await loadDensity();
}
