// Plan: choose the region, the number of agents, the density (uniform, a stored one, a file, or
// Gaussian components drawn by clicking on the region) and the strategy; show the partition in the
// world and in the annulus, the workloads, cost and path lengths; or the four strategies side by
// side.
//
//   showPlan(main, new URLSearchParams('region=rgn_...'), scope);

import {AnnulusView} from './annulus_view.js';
import {api} from './api.js';
import {drawBars} from './charts.js';
import {el, field, fmt, toast} from './dom.js';
import {agentColor, barPieces, boundsOf, densityImage, drawDensity, drawMarker, drawPolyline, drawRegion, inRegion, regionRings} from './draw.js';
import {listAll} from './regions_page.js';
import {WorldView} from './world_view.js';

export const kStrategies = ['sectorial', 'sectorial-cbf', 'voronoi-mapped', 'voronoi'];

export async function showPlan(main, query, scope) {
  const regions = await listAll('/v1/regions', 'regions');
  if (!regions.length) {
    main.replaceChildren(
        el('h1', {}, 'Plan'), el('p', {}, 'No regions yet: ', el('a', {href: '#/regions'}, 'upload one'), '.'));
    return;
  }
  const state = {region: null, rings: null, components: [], density: null, plan: null};
  const regionSelect = el('select', {'data-test': 'region'}, regions.map((r) => el('option', {value: r.id}, r.id)));
  if (query.get('region')) regionSelect.value = query.get('region');
  const agents =
      el('input', {type: 'number', min: 1, max: 256, value: query.get('agents') || 6, 'data-test': 'agents'});
  const strategy = el('select', {'data-test': 'strategy'}, kStrategies.map((s) => el('option', {value: s}, s)));
  const densityKind =
      el('select', {'data-test': 'density-kind'}, el('option', {value: 'uniform'}, 'uniform'),
         el('option', {value: 'drawn'}, 'drawn: click the region'), el('option', {value: 'stored'}, 'stored'));
  const stored = el('select', {'data-test': 'density-id'});
  const sigma = el('input', {type: 'number', min: 0.1, step: 0.5, value: 8, 'data-test': 'sigma'});
  const densityFile = el('input', {type: 'file', accept: '.json', 'data-test': 'density-file'});
  const components = el('ul', {className: 'components', 'data-test': 'components'});
  const planButton = el('button', {'data-test': 'plan', className: 'primary'}, 'Plan');
  const compareButton = el('button', {'data-test': 'compare'}, 'Compare strategies');
  const status = el('p', {'data-test': 'plan-status'});
  const canvas = el('canvas', {className: 'world', 'data-test': 'plan-world'});
  const annulusCanvas = el('canvas', {className: 'annulus', 'data-test': 'plan-annulus'});
  const workloads = el('canvas', {className: 'bars', 'data-test': 'workloads'});
  const facts = el('dl', {className: 'facts', 'data-test': 'plan-facts'});
  const lengths = el('table', {className: 'list small', 'data-test': 'path-lengths'});
  const compare = el('div', {className: 'compare', 'data-test': 'comparison'});

  const refreshStored = async (select) => {
    const densities = await listAll('/v1/densities', 'densities');
    stored.replaceChildren(...densities.map((d) => el('option', {value: d.id}, d.id)));
    if (select) stored.value = select;
  };
  await refreshStored();

  const densitySpec = () => {
    if (densityKind.value === 'drawn' && state.components.length) {
      return {
        density: {
          gaussianMixture: {
            floor: 1e-4,
            components: state.components.map(
                (c) => ({weight: 1, mean: {x: c.x, y: c.y}, covariance: [c.s * c.s, 0, 0, c.s * c.s]}))
          }
        }
      };
    }
    if (densityKind.value === 'stored' && stored.value) return {densityId: stored.value};
    return {};
  };
  const updateDensityImage = async () => {
    const spec = densitySpec();
    let model = spec.density;
    if (spec.densityId) {
      try {
        model = (await api('GET', `/v1/densities/${spec.densityId}`)).density;
      } catch (e) {
        toast(e);
      }
    }
    state.density = model ? densityImage(model, state.rings) : null;
    components.replaceChildren(...state.components.map(
        (c, i) =>
            el('li', {}, `(${fmt(c.x, 1)}, ${fmt(c.y, 1)}) σ ${fmt(c.s, 1)} m `,
               el('button', {
                 onclick: () => {
                   state.components.splice(i, 1);
                   updateDensityImage();
                 }
               },
                  'remove'))));
    view.invalidate();
  };

  const view = scope.own(new WorldView(canvas, (ctx, v) => {
    if (!state.rings) return;
    drawRegion(ctx, v, state.rings);
    drawDensity(ctx, v, state.density);
    drawRegion(ctx, v, state.rings, {fill: false});
    if (!state.plan) return;
    // What was drawn, for the browser tests (counted as drawn, not taken from the plan).
    Object.assign(canvas.dataset, drawPlan(ctx, v, state.plan));
  }));
  view.onClick = (p) => {
    if (densityKind.value !== 'drawn' || !state.rings || !inRegion(p, state.rings)) return;
    state.components.push({x: p.x, y: p.y, s: Number(sigma.value) || 8});
    updateDensityImage();
  };
  const annulus = scope.own(new AnnulusView(annulusCanvas));
  window.covplanPlanView = view;  // for the browser tests: world to screen

  const loadRegion = async () => {
    state.region = await api('GET', `/v1/regions/${regionSelect.value}`);
    state.rings = regionRings(state.region);
    state.plan = null;
    state.components = [];
    view.fit(boundsOf(state.rings.outer));
    await updateDensityImage();
  };
  regionSelect.addEventListener('change', loadRegion);
  densityKind.addEventListener('change', updateDensityImage);
  stored.addEventListener('change', updateDensityImage);
  densityFile.addEventListener('change', async () => {
    try {
      const d = await api('POST', '/v1/densities', await densityFile.files[0].text());
      await refreshStored(d.id);
      densityKind.value = 'stored';
      await updateDensityImage();
    } catch (e) {
      toast(e);
    }
  });

  const request = (s) => ({regionId: regionSelect.value, agents: Number(agents.value), strategy: s, ...densitySpec()});
  planButton.addEventListener('click', async () => {
    planButton.disabled = true;
    status.textContent = 'Planning…';
    try {
      const plan = await api('POST', '/v1/plans', request(strategy.value));
      state.plan = plan;
      status.textContent = plan.balanced ? 'Balanced.' : 'Not balanced: the imbalance is over its tolerance.';
      showFacts(facts, plan);
      drawBars(
          workloads, plan.workloads, plan.workloads.map((_, i) => String(i)),
          plan.workloads.map((_, i) => agentColor(i)));
      lengths.replaceChildren(
          el('tr', {}, el('th', {}, 'agent'), el('th', {}, 'workload'), el('th', {}, 'path m')),
          ...plan.pathLengths.map(
              (l, i) =>
                  el('tr', {}, el('td', {}, String(i)), el('td', {className: 'num'}, fmt(plan.workloads[i])),
                     el('td', {className: 'num'}, fmt(l, 2)))));
      view.invalidate();
      await annulus.show(regionSelect.value, plan);
    } catch (e) {
      status.textContent = `The plan failed: ${e.message}`;
      toast(e);
    } finally {
      planButton.disabled = false;
    }
  });
  const compareViews = [];  // the last comparison's, replaced by the next
  compareButton.addEventListener('click', async () => {
    compareButton.disabled = true;
    compare.replaceChildren();
    for (const v of compareViews.splice(0)) v.destroy();
    try {
      for (const s of kStrategies) {
        const plan = await api('POST', '/v1/plans', request(s));
        const c = el('canvas', {className: 'small-world'});
        const f = el('dl', {className: 'facts'});
        showFacts(f, plan, true);
        compare.append(el('div', {className: 'card', 'data-strategy': s}, el('h3', {}, s), c, f));
        const v = scope.own(new WorldView(c, (ctx, vv) => {
          drawRegion(ctx, vv, state.rings);
          drawDensity(ctx, vv, state.density);
          drawRegion(ctx, vv, state.rings, {fill: false});
          drawPlan(ctx, vv, plan);
        }));
        compareViews.push(v);
        v.fit(boundsOf(state.rings.outer));
      }
    } catch (e) {
      toast(e);
    } finally {
      compareButton.disabled = false;
    }
  });

  main.replaceChildren(
      el('h1', {}, 'Plan'),
      el('div', {className: 'controls'}, field('Region', regionSelect), field('Agents', agents),
         field('Strategy', strategy), field('Density', densityKind), field('Stored', stored),
         field('σ of a drawn component, m', sigma), field('Density file', densityFile), planButton, compareButton),
      components, status,
      el('div', {className: 'row'}, canvas, el('div', {className: 'side'}, annulusCanvas, workloads, facts, lengths)),
      el('h2', {}, 'Strategies side by side'), compare);
  await loadRegion();
}

function showFacts(dl, plan, short = false) {
  const total = (plan.pathLengths || []).reduce((a, b) => a + b, 0);
  const pairs = [
    ['cost', fmt(plan.costWorld)], ['imbalance', fmt(plan.imbalance, 4)], ['balanced', plan.balanced ? 'yes' : 'no'],
    ['paths', `${fmt(total, 1)} m in all`]
  ];
  if (!short) {
    pairs.push(
        ['cost in the annulus', fmt(plan.costMapped)], ['total mass', fmt(plan.totalMass)],
        ['best rotation k', String(plan.kBest ?? '–')], ['converged at', fmt(plan.convergedAt, 2)],
        ['collisions', String(plan.collisions || 0)], ['computed in', `${fmt(plan.seconds, 2)} s`]);
  }
  dl.replaceChildren(...pairs.flatMap(([k, v]) => [el('dt', {}, k), el('dd', {'data-fact': k}, v)]));
}

// Bars black, each agent's path in its colour, its centroid a cross, its final position a dot.
// Returns how many of each it drew.
export function drawPlan(ctx, view, plan) {
  const drawn = {bars: 0, agents: 0, centroids: 0};
  for (const bar of plan.bars || []) {
    const pieces = barPieces(bar);
    if (pieces.length === 0) continue;
    for (const piece of pieces) drawPolyline(ctx, view, piece, {color: '#000', width: 2.5});
    ++drawn.bars;
  }
  (plan.paths ||
   []).forEach((path, i) => drawPolyline(ctx, view, path.points, {color: agentColor(i), width: 1.5, dash: [4, 3]}));
  (plan.centroids || []).forEach((c, i) => {
    drawMarker(ctx, view, c, {shape: 'cross', color: agentColor(i), size: 7});
    ++drawn.centroids;
  });
  (plan.positions || []).forEach((p, i) => {
    drawMarker(ctx, view, p, {shape: 'dot', color: agentColor(i), size: 5, label: String(i)});
    ++drawn.agents;
  });
  return drawn;
}
