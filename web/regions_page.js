// Regions: the list, upload (a GeoJSON file chosen or dropped), delete; and one region with its
// conformal map's figures (modulus and its bracket, mesh, distortion) and the mesh coloured by
// |mu| beside its annulus image.
//
//   showRegions(main);  showRegion(main, 'rgn_...', scope);

import {api} from './api.js';
import {el, fmt, toast} from './dom.js';
import {boundsOf, drawRegion, regionRings} from './draw.js';
import {MeshView} from './mesh_view.js';
import {WorldView} from './world_view.js';

export async function showRegions(main) {
  const list = el('tbody');
  const input = el('input', {type: 'file', accept: '.geojson,.json,application/geo+json', 'data-test': 'upload'});
  const drop = el('div', {className: 'drop', 'data-test': 'drop'}, 'Drop a GeoJSON region here, or ', input);
  const upload = async (file) => {
    try {
      const region = await api('POST', '/v1/regions', await file.text());
      toast(`${region.created ? 'uploaded' : 'already stored'}: ${region.id}`, 'info');
      await refresh();
    } catch (e) {
      toast(e);
    }
  };
  input.addEventListener('change', () => {
    if (input.files[0]) upload(input.files[0]);
  });
  drop.addEventListener('dragover', (e) => {
    e.preventDefault();
    drop.classList.add('over');
  });
  drop.addEventListener('dragleave', () => drop.classList.remove('over'));
  drop.addEventListener('drop', (e) => {
    e.preventDefault();
    drop.classList.remove('over');
    if (e.dataTransfer.files[0]) upload(e.dataTransfer.files[0]);
  });
  const refresh = async () => {
    const regions = await listAll('/v1/regions', 'regions');
    list.replaceChildren(...regions.map(
        (r) =>
            el('tr', {'data-region': r.id}, el('td', {}, el('a', {href: `#/regions/${r.id}`}, r.id)),
               el('td', {className: 'num'}, fmt(r.area, 1)),
               el('td', {className: 'num'}, `${r.outerVertices} / ${r.holeVertices}`),
               el('td', {}, r.frame ? r.frame.crs : ''),
               el('td', {}, r.createTime ? new Date(r.createTime).toLocaleString() : ''),
               el('td', {}, el('a', {href: `#/plan?region=${r.id}`}, 'plan'), ' ',
                  el('button',
                     {
                       className: 'danger',
                       'data-test': 'delete',
                       onclick: async () => {
                         if (!confirm(`Delete ${r.id}?`)) return;
                         try {
                           await api('DELETE', `/v1/regions/${r.id}`);
                           await refresh();
                         } catch (e) {
                           toast(e);
                         }
                       }
                     },
                     'delete')))));
    if (!regions.length) list.append(el('tr', {}, el('td', {colspan: 6}, 'No regions yet: upload one.')));
  };
  main.replaceChildren(
      el('h1', {}, 'Regions'), drop,
      el('table', {className: 'list'},
         el('thead', {},
            el('tr', {},
               ...['id', 'area m²', 'vertices outer / hole', 'input CRS', 'created', ''].map((h) => el('th', {}, h)))),
         list));
  await refresh();
}

// Every page of a list call.
export async function listAll(path, key) {
  const out = [];
  let token = '';
  do {
    const page = await api('GET', `${path}?page_size=1000${token ? '&page_token=' + encodeURIComponent(token) : ''}`);
    out.push(...(page[key] || []));
    token = page.nextPageToken || '';
  } while (token);
  return out;
}

export async function showRegion(main, id, scope) {
  const region = await api('GET', `/v1/regions/${id}`);
  const rings = regionRings(region);
  const canvas = el('canvas', {className: 'world', 'data-test': 'region-canvas'});
  const facts = el('dl', {className: 'facts'});
  const addFacts = (pairs) => facts.append(...pairs.flatMap(([k, v]) => [el('dt', {}, k), el('dd', {}, v)]));
  addFacts([
    ['id', region.id], ['area', `${fmt(region.area, 1)} m²`],
    ['vertices', `${region.outerVertices} outer, ${region.holeVertices || 0} centre obstacle`],
    ['obstacles', `${region.obstacles || 0}${region.obstacles ? '' : ' (an open site: mapped about the point farthest from its fence)'}`],
    ['input CRS', region.frame ? `${region.frame.crs} (${region.frame.detectedBy})` : 'local']
  ]);
  const mapStatus = el('p', {'data-test': 'map-status'}, 'Building or loading the conformal map…');
  const meshCanvas = el('canvas', {className: 'mesh', 'data-test': 'mesh-world'});
  const annulusCanvas = el('canvas', {className: 'mesh', 'data-test': 'mesh-annulus'});
  main.replaceChildren(
      el('h1', {}, 'Region ', el('code', {}, id)),
      el('div', {className: 'row'}, canvas,
         el('div', {className: 'side'}, facts, mapStatus,
            el('p', {}, el('a', {href: `#/plan?region=${id}`}, 'Plan on this region')))),
      el('h2', {}, 'The mesh by |mu| and its annulus image'), el('div', {className: 'row'}, meshCanvas, annulusCanvas),
      el('p', {className: 'legend'},
         'Colour: |mu|, the Beltrami coefficient of each triangle (dark 0, light the largest); ' +
             'a conformal map has |mu| = 0. Drag to pan, wheel to zoom, double-click to fit.'));
  const view = scope.own(new WorldView(canvas, (ctx, v) => drawRegion(ctx, v, rings)));
  view.fit(boundsOf(rings.outer));
  try {
    const map = await api('GET', `/v1/regions/${id}/map`);
    mapStatus.textContent = '';
    addFacts([
      ['modulus', `${fmt(map.modulus, 6)} in [${fmt(map.modulusLower, 6)}, ${fmt(map.modulusUpper, 6)}]`],
      ['inner radius', fmt(map.innerRadius, 6)], ['mesh', `${map.vertices} vertices, ${map.triangles} triangles`],
      ['|mu|', `mean ${fmt(map.beltramiMean)}, p95 ${fmt(map.beltramiP95)}, max ${fmt(map.beltramiMax)}`],
      ['flipped', String(map.flippedTriangles || 0)], ['narrow parts', String((map.narrowParts || []).length)]
    ]);
    const mesh = await api('GET', `/v1/regions/${id}/mesh`);
    scope.own(new MeshView(meshCanvas, annulusCanvas, mesh));
    mapStatus.dataset.state = 'ready';
  } catch (e) {
    if (scope.closed) return;
    mapStatus.dataset.state = 'failed';
    mapStatus.textContent = `The map failed: ${e.message}`;
    toast(e);
  }
}
