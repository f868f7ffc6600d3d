// Sites the browser tests upload, generated rather than drawn for the page: a yard with a 24 m
// driveway and an off-centre building, in longitude/latitude (RFC 7946 GeoJSON), and text that is
// not a region at all.
//
//   const geojson = drivewaySiteLonLat();  // a FeatureCollection string

// Local metres to longitude/latitude near (lon0, lat0): a flat approximation, fine for a site.
function toLonLat([x, y], lon0, lat0) {
  const metresPerDegLat = 111132.92 - 559.82 * Math.cos(2 * lat0 * Math.PI / 180);
  const metresPerDegLon = 111412.84 * Math.cos(lat0 * Math.PI / 180);
  return [lon0 + x / metresPerDegLon, lat0 + y / metresPerDegLat];
}

export function drivewaySiteLocal() {
  // 140 x 90 m, a 24 m wide and 30 m long driveway out of the south side, a building of 40 x 25 m.
  const outer = [[0, 0], [58, 0], [58, -30], [82, -30], [82, 0], [140, 0], [140, 90], [0, 90], [0, 0]];
  const hole = [[30, 35], [30, 60], [70, 60], [70, 35], [30, 35]];
  return {outer, hole};
}

export function drivewaySiteLonLat(lon0 = 11.5755, lat0 = 48.1372) {
  const {outer, hole} = drivewaySiteLocal();
  return JSON.stringify({type: 'FeatureCollection', features: [{type: 'Feature', properties: {name: 'driveway site'},
    geometry: {type: 'Polygon', coordinates: [outer.map((p) => toLonLat(p, lon0, lat0)), hole.map((p) => toLonLat(p, lon0, lat0))]}}]});
}

// A wall of buildings from one side of the fence to the other: the site falls in two parts.
export function splitSite() {
  return JSON.stringify({type: 'Polygon', coordinates: [[[0, 0], [50, 0], [50, 40], [0, 40], [0, 0]],
                                                       [[20, -5], [30, -5], [30, 45], [20, 45], [20, -5]]]});
}
