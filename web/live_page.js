// A live session: the region and obstacle, the density as a colour map, the bars, and for each
// agent its setpoint (dot), last reported position (square), target (cross) and trail; lost
// agents crossed out. Beside it: workloads and imbalance as live charts, frame rate and latency,
// the agents' table, the annulus view on demand, and join, leave, density and gains controls. The
// frames come from the session's event stream, which reconnects by itself.
//
//   await showLive(main, 'ses_...', scope);  ...  scope.close();
//
// window.covplanLive exposes what was drawn (tick, agents' screen positions, bar pieces) and the frame-time
// figures, for the browser tests and the benchmark.

import {AnnulusView} from './annulus_view.js';
import {api, openEvents} from './api.js';
import {drawBars, LineChart} from './charts.js';
import {el, field, fmt, toast} from './dom.js';
import {agentColor, barPieces, boundsOf, densityImage, drawDensity, drawMarker, drawPolyline, drawRegion, inRegion, regionRings} from './draw.js';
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
  const imbalance = new LineChart(imbalanceCanvas, {label: 'imbalance', format: (v) => v.toFixed(4)});
  const fps = new LineChart(fpsCanvas, {label: 'frames/s', format: (v) => v.toFixed(1)});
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

  const loadDensity = async () => {
    const s = st.session.spec;
    let model = s.density;
    if (s.densityId) model = (await api('GET', `/v1/densities/${s.densityId}`)).density;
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

  function drawLive(ctx, v) {
    const f = st.frame;
    if (!f) return;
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
        drawMarker(ctx, v, a.target, {shape: 'cross', color: c, size: 6});
        if (a.reported) drawMarker(ctx, v, a.reported, {shape: 'square', color: c, size: 5});
        drawMarker(ctx, v, at, {shape: 'dot', color: c, size: 5, label: a.id});
      }
      const [sx, sy] = at ? v.toScreen(at) : [NaN, NaN];
      drawn.push({id: a.id, x: at ? at.x : null, y: at ? at.y : null, sx, sy, mode: a.mode});
    }
    stats.drawn = {tick: Number(f.tick), agents: drawn, barPieces: barPiecesDrawn};
  }

  // The agents' table: one row per agent, kept and refilled.
  const rows = new Map();
  const cells = ['mode', 'x', 'y', 'reported', 'target', 'workload', 'setpoint'];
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
        row.tr.append(
            el('td', {},
               el('button', {'data-test': 'leave', onclick: () => update({leave: a.id}, `leave ${a.id}`)}, 'leave')));
        rows.set(a.id, row);
        tbody.append(row.tr);
      }
      row.td.mode.textContent = a.mode === 'AGENT_LOST' ? 'lost' : 'active';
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
      drawBars(workloads, active.map((a) => a.workload), active.map((a) => a.id), active.map((a) => colorOf(a.id)));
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
         ' · region ', el('a', {href: `#/regions/${region.id}`}, region.id)),
      el('div', {className: 'row'}, canvas,
         el('div', {className: 'side'}, el('h3', {}, 'Workloads'), workloads, imbalanceCanvas, fpsCanvas,
            el('label', {}, showAnnulus, ' annulus view'), annulusCanvas)),
      el('p', {className: 'legend'},
         'dot: setpoint · square: reported position · cross: target (its sector\'s centroid) · ' +
             'line: the last 10 s · X: lost. Drag to pan, wheel to zoom, double-click to fit.'),
      el('div', {className: 'controls'}, field('Join', joinId), placeButton, joinButton, field('k_psi', kPsi),
         field('k_p', kP), gainsButton, field('Density', densityKind), field('Stored', stored), field('σ, m', sigma),
         densityButton, deleteButton),
      el('table', {className: 'list small'},
         el('thead', {}, el('tr', {}, ...['agent', ...cells, ''].map((h) => el('th', {}, h)))), tbody));
  view.fit(boundsOf(rings.outer));
  await loadDensity();
}
