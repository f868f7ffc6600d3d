// The web view in a real browser: Debian's chromium, headless, driven by playwright-core against a
// real covplan-server (its own data directory, free ports). What the page shows is checked against
// the API itself: regions and maps by their ids and figures, plans by their bars and agents, live
// sessions by the frames Node reads from the same event stream, tick by tick.
//
//   COVPLAN_SERVER=build/server/covplan-server node --test tests/browser/web_view_test.mjs
//   (COVPLAN_SCREENSHOT_DIR=docs writes the README's screenshots)

import assert from 'node:assert/strict';
import {createHash} from 'node:crypto';
import {mkdirSync, readFileSync, writeFileSync} from 'node:fs';
import {tmpdir} from 'node:os';
import path from 'node:path';
import {after, before, describe, it} from 'node:test';
import {api, kRepo, setUp, startServer, storeDir, tearDown, until, watchFrames} from './harness.mjs';
import {splitSite, drivewaySiteLonLat} from './sites.mjs';

// One fixed directory unless told (each run overwrites the last one's pictures).
const shots = process.env.COVPLAN_SCREENSHOT_DIR || path.join(tmpdir(), 'covplan-web-screenshots');
mkdirSync(shots, {recursive: true});

describe('the web view', () => {
  let data, server, browser, page, errors, exampleId;

  before(async () => {
    ({data, server, browser, page, errors} =
         await setUp('covplan-web-', () => ['--load-region', path.join(kRepo, 'examples/yard.geojson')]));
    exampleId = (await api(server.url, 'GET', '/v1/regions')).regions[0].id;
  });
  after(() => tearDown({data, server, browser}));

  it('loads from / with no console errors and lists the stored regions', async () => {
    const res = await page.goto(server.url + '/');
    assert.equal(res.status(), 200);
    assert.equal(new URL(page.url()).pathname, '/ui/');
    await page.locator(`tr[data-region="${exampleId}"]`).waitFor();
    const csp = res.headers()['content-security-policy'];
    assert.match(csp, /default-src 'self'/);
    assert.deepEqual(errors, []);
  });

  it('colours the density so that greyscale keeps its order', async () => {
    // Rec. 709 luma of the colour map at 0, 1/64, ..., 1: strictly increasing.
    const luma = await page.evaluate(async () => {
      const {colormap} = await import('/ui/draw.js');
      return Array.from({length: 65}, (_, i) => {
        const [r, g, b] = colormap(i / 64);
        return 0.2126 * r + 0.7152 * g + 0.0722 * b;
      });
    });
    for (let i = 1; i < luma.length; ++i) assert.ok(luma[i] > luma[i - 1], `luma at ${i}/64: ${luma[i]} after ${luma[i - 1]}`);
  });

  it('uploads a region from a file and shows it with its map', async () => {
    const file = path.join(data.dir, 'case_study.geojson');
    writeFileSync(file, readFileSync(path.join(kRepo, 'examples/case_study.geojson')));
    await page.setInputFiles('[data-test=upload]', file);
    const ids = await until('the uploaded region in the API', async () => {
      const r = (await api(server.url, 'GET', '/v1/regions')).regions.map((x) => x.id).filter((x) => x !== exampleId);
      return r.length === 1 ? r : null;
    });
    await page.locator(`tr[data-region="${ids[0]}"]`).waitFor();
    await page.click(`tr[data-region="${ids[0]}"] a`);
    await page.locator('[data-test=map-status][data-state]').waitFor({state: 'attached', timeout: 60000});
    assert.equal(await page.locator('[data-test=map-status]').getAttribute('data-state'), 'ready');
    await page.waitForTimeout(300);  // the pictures draw on the next animation frame
    const map = await api(server.url, 'GET', `/v1/regions/${ids[0]}/map`);
    const facts = await page.locator('dl.facts').innerText();
    assert.ok(facts.includes(map.modulus.toFixed(6)), `the page shows modulus ${map.modulus}: ${facts}`);
    assert.ok(facts.includes(`${map.vertices} vertices, ${map.triangles} triangles`), facts);
    // Both mesh pictures are drawn: most of their pixels inside the picture are not white.
    const painted = await page.evaluate(() => ['mesh-world', 'mesh-annulus'].map((t) => {
      const c = document.querySelector(`[data-test=${t}]`);
      const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      let coloured = 0;
      for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 0 && (d[i] < 200 || d[i + 1] < 200 || d[i + 2] < 200)) ++coloured;
      return coloured / (d.length / 4);
    }));
    assert.ok(painted[0] > 0.1 && painted[1] > 0.1, `mesh pictures painted: ${painted}`);
    await page.screenshot({path: path.join(shots, 'web-region.png')});
    assert.deepEqual(errors, []);
  });

  it('takes a longitude/latitude site dropped on the page, and names the problem of a bad one', async () => {
    await page.goto(server.url + '/ui/#/regions');
    await page.locator(`tr[data-region="${exampleId}"]`).waitFor();
    const drop = async (name, text) => page.evaluate(([n, t]) => {
      const dt = new DataTransfer();
      dt.items.add(new File([t], n, {type: 'application/geo+json'}));
      document.querySelector('[data-test=drop]').dispatchEvent(new DragEvent('drop', {dataTransfer: dt, bubbles: true, cancelable: true}));
    }, [name, text]);
    const before = (await api(server.url, 'GET', '/v1/regions')).regions.length;
    await drop('driveway.geojson', drivewaySiteLonLat());
    const region = await until('the dropped region', async () => {
      const all = (await api(server.url, 'GET', '/v1/regions')).regions;
      return all.length === before + 1 ? all.find((r) => r.frame && r.frame.crs === 'EPSG:4326') : null;
    });
    await page.locator(`tr[data-region="${region.id}"]`).waitFor();
    assert.match(await page.locator(`tr[data-region="${region.id}"]`).innerText(), /EPSG:4326/);
    // Its area in local metres: 140 x 90 + 24 x 30 - 40 x 25 = 12,320 m^2.
    assert.ok(Math.abs(region.area - 12320) < 12320 * 0.01, `area ${region.area}`);

    await drop('split.geojson', splitSite());
    const toast = page.locator('#toast');
    await until('the error toast', async () => (await toast.isVisible()) && /INVALID_ARGUMENT/.test(await toast.innerText()));
    const text = await toast.innerText();
    assert.match(text, /split the site into 2 parts/i, `the error names the problem: ${text}`);
    assert.equal((await api(server.url, 'GET', '/v1/regions')).regions.length, before + 1, 'nothing stored for the bad one');
    // The refused upload's 400 is the only console line (the browser logs failed requests).
    assert.ok(errors.every((e) => /status of 400/.test(e)), errors.join('\n'));
    errors.length = 0;
  });

  it('deletes a region from the page', async () => {
    const mine = (await api(server.url, 'GET', '/v1/regions')).regions.find((r) => r.frame && r.frame.crs === 'EPSG:4326');
    await page.goto(server.url + '/ui/#/regions');
    page.once('dialog', (d) => d.accept());
    await page.click(`tr[data-region="${mine.id}"] [data-test=delete]`);
    await page.locator(`tr[data-region="${mine.id}"]`).waitFor({state: 'detached'});
    const left = (await api(server.url, 'GET', '/v1/regions')).regions.map((r) => r.id);
    assert.ok(!left.includes(mine.id) && left.includes(exampleId), left.join());
    assert.deepEqual(errors, []);
  });

  it('plans on a density drawn on the region: the request the page sends is what the API plans', async () => {
    await page.goto(`${server.url}/ui/#/plan?region=${exampleId}&agents=4`);
    await page.locator('[data-test=plan]').waitFor();
    await page.selectOption('[data-test=density-kind]', 'drawn');
    await page.fill('[data-test=sigma]', '6');
    // Two clicks inside the yard (world (15, 15) and (100, 60)), one on the obstacle (ignored).
    const click = async (wx, wy) => {
      const [sx, sy] = await page.evaluate(([x, y]) => window.covplanPlanView.toScreen({x, y}), [wx, wy]);
      const box = await page.locator('[data-test=plan-world]').boundingBox();
      await page.mouse.click(box.x + sx, box.y + sy);
    };
    await click(15, 15);
    await click(100, 60);
    await click(50, 40);
    await until('two components', async () => (await page.locator('[data-test=components] li').count()) === 2);
    const sent = page.waitForRequest((r) => r.url().endsWith('/v1/plans') && r.method() === 'POST');
    await page.click('[data-test=plan]');
    const body = JSON.parse((await sent).postData());
    const means = body.density.gaussianMixture.components.map((c) => [c.mean.x, c.mean.y]);
    assert.equal(means.length, 2);
    assert.ok(Math.hypot(means[0][0] - 15, means[0][1] - 15) < 0.5 && Math.hypot(means[1][0] - 100, means[1][1] - 60) < 0.5,
              `components where clicked: ${JSON.stringify(means)}`);
    assert.deepEqual(body.density.gaussianMixture.components[0].covariance, [36, 0, 0, 36]);
    await page.locator('[data-test=plan-status]:text-matches("Balanced|Not balanced")').waitFor({timeout: 120000});
    const plan = await api(server.url, 'POST', '/v1/plans', body);
    assert.equal(await page.locator('[data-fact=cost]').innerText(), fmt3(plan.costWorld));
    // The plan on the drawn density is drawn whole: one bar per agent.
    assert.equal(Number(await page.evaluate(() => document.querySelector('[data-test=plan-world]').dataset.bars)), 4);
    await page.screenshot({path: path.join(shots, 'web-plan-drawn.png')});
    assert.deepEqual(errors, []);
  });

  it('plans: N bars and N agents, the figures the API gives, four strategies side by side', async () => {
    const n = 5;
    await page.goto(`${server.url}/ui/#/plan?region=${exampleId}&agents=${n}`);
    await page.locator('[data-test=plan]').waitFor();
    await page.click('[data-test=plan]');
    await page.locator('[data-test=plan-status]:text-matches("Balanced|Not balanced")').waitFor({timeout: 120000});
    const drawn = await page.evaluate(() => ({...document.querySelector('[data-test=plan-world]').dataset}));
    assert.equal(Number(drawn.bars), n);
    assert.equal(Number(drawn.agents), n);
    assert.equal(Number(drawn.centroids), n);
    const plan = await api(server.url, 'POST', '/v1/plans', {regionId: exampleId, agents: n, strategy: 'sectorial'});
    assert.equal(await page.locator('[data-fact=cost]').innerText(), fmt3(plan.costWorld));
    assert.equal(await page.locator('[data-test=path-lengths] tr').count(), n + 1);
    for (let i = 0; i < n; ++i) {
      const cell = page.locator(`[data-test=path-lengths] tr:nth-child(${i + 2}) td:nth-child(3)`);
      assert.equal(await cell.innerText(), plan.pathLengths[i].toFixed(2));
    }
    await page.screenshot({path: path.join(shots, 'web-plan.png')});
    await page.click('[data-test=compare]');
    await until('four strategies', async () => (await page.locator('[data-test=comparison] .card').count()) === 4, 240000);
    const voronoi = await api(server.url, 'POST', '/v1/plans', {regionId: exampleId, agents: n, strategy: 'voronoi'});
    assert.equal(await page.locator('[data-strategy=voronoi] [data-fact=cost]').innerText(), fmt3(voronoi.costWorld));
    await page.locator('[data-test=comparison]').screenshot({path: path.join(shots, 'web-compare.png')});
    assert.deepEqual(errors, []);
  });

  let sessionId, frames;
  it('shows a live session: what the page draws is the frame of its tick, and agents move', async () => {
    const agents = Array.from({length: 8}, (_, i) => ({id: `r${i + 1}`}));
    agents[0].position = {x: 5, y: 5};
    const s = await api(server.url, 'POST', '/v1/sessions', {regionId: exampleId, agents, rateHz: 10});
    sessionId = s.id;
    frames = watchFrames(server.url, sessionId);
    await page.goto(`${server.url}/ui/#/sessions/${sessionId}`);
    await page.locator('[data-test=stream-state]:text-is("live")').waitFor();
    const seen = [];
    for (let k = 0; k < 6; ++k) {
      await page.waitForTimeout(400);
      // One evaluate: what was drawn last, and the canvas pixels under it, in the same state.
      const shown = await page.evaluate(() => {
        const d = window.covplanLive.drawn;
        const c = document.querySelector('[data-test=live-world]');
        const dpr = window.devicePixelRatio || 1;
        const ctx = c.getContext('2d');
        return {...d, pixels: d.agents.map((a) => [...ctx.getImageData(Math.round(a.sx * dpr), Math.round(a.sy * dpr), 1, 1).data])};
      });
      const frame = await until(`Node's frame of tick ${shown.tick}`, () => frames.byTick.get(shown.tick), 5000);
      assert.deepEqual(shown.agents.map((a) => [a.id, a.x, a.y]), frame.agents.map((a) => [a.id, a.position.x, a.position.y]));
      // Under each agent's dot, its colour (a later marker may cover a few).
      const colours = await page.evaluate(() => [...document.querySelectorAll('[data-test=agents] tr')].map((tr) =>
        [tr.dataset.agent, getComputedStyle(tr.querySelector('.swatch')).backgroundColor]));
      const byId = new Map(colours);
      const matches = shown.agents.filter((a, i) => rgb(byId.get(a.id)) === shown.pixels[i].slice(0, 3).join(','));
      assert.ok(matches.length >= shown.agents.length / 2, `agents painted in their colour: ${matches.length} of ${shown.agents.length}`);
      seen.push(shown);
    }
    assert.ok(seen[seen.length - 1].tick > seen[0].tick, 'the page follows the frames');
    // Every agent's sector is shaded (one shaded sector per bar).
    const last = seen[seen.length - 1];
    const bars = frames.byTick.get(last.tick).bars.length;
    assert.equal(await until('the sectors shaded', () => page.evaluate(() => window.covplanLive.drawn.shaded || 0)), bars);
    const moved = seen[0].agents.filter((a, i) => {
      const b = seen[seen.length - 1].agents.find((x) => x.id === a.id);
      return b && Math.hypot(b.x - a.x, b.y - a.y) > 1e-3;
    });
    assert.ok(moved.length > 0, 'agents move');
    // The table shows the same frame: its tick, each agent's setpoint to the millimetre.
    const table = await page.evaluate(() => {
      const tb = document.querySelector('[data-test=agents]');
      return {tick: Number(tb.dataset.tick), rows: [...tb.querySelectorAll('tr')].map((tr) =>
        [tr.dataset.agent, tr.querySelector('[data-cell=x]').textContent, tr.querySelector('[data-cell=y]').textContent])};
    });
    const f = await until('the table tick', () => frames.byTick.get(table.tick), 5000);
    for (const a of f.agents) {
      assert.deepEqual(table.rows.find((r) => r[0] === a.id), [a.id, a.position.x.toFixed(3), a.position.y.toFixed(3)]);
    }
    await page.click('[data-test=show-annulus]');
    await page.evaluate(() => window.scrollTo(0, 0));
    await page.waitForTimeout(1500);
    await page.screenshot({path: path.join(shots, 'web-live.png')});
    assert.deepEqual(errors, []);
  });

  it('leaves and joins from the page', async () => {
    await page.click('tr[data-agent="r3"] [data-test=leave]');
    await until('r3 gone from the frames', () => frames.last && !frames.last.agents.some((a) => a.id === 'r3'));
    await until('r3 gone from the table', async () => (await page.locator('tr[data-agent="r3"]').count()) === 0);
    await page.fill('[data-test=join-id]', 'z9');
    await page.click('[data-test=join]');
    await until('z9 in the frames', () => frames.last && frames.last.agents.some((a) => a.id === 'z9' && a.mode === 'AGENT_ACTIVE'));
    await page.locator('tr[data-agent="z9"]').waitFor();
    const session = await api(server.url, 'GET', `/v1/sessions/${sessionId}`);
    assert.deepEqual(session.spec.agents.map((a) => a.id).sort(), ['r1', 'r2', 'r4', 'r5', 'r6', 'r7', 'r8', 'z9']);
    assert.deepEqual(errors, []);
  });

  it('changes the density and the gains from the page', async () => {
    const rev = Number((await api(server.url, 'GET', `/v1/sessions/${sessionId}`)).revision);
    await page.fill('[data-test=k-psi]', '1.5');
    await page.fill('[data-test=k-p]', '2.5');
    await page.click('[data-test=gains]');
    await until('the gains stored', async () => {
      const p = (await api(server.url, 'GET', `/v1/sessions/${sessionId}`)).spec.parameters || {};
      return p.kPsi === 1.5 && p.kP === 2.5;
    });
    await page.selectOption('[data-test=density-kind]', 'drawn');
    const [sx, sy] = await page.evaluate(() => window.covplanLiveView.toScreen({x: 100, y: 15}));
    const box = await page.locator('[data-test=live-world]').boundingBox();
    await page.mouse.click(box.x + sx, box.y + sy);
    await page.click('[data-test=density]');
    const s = await until('the density stored', async () => {
      const x = await api(server.url, 'GET', `/v1/sessions/${sessionId}`);
      return x.spec.density && x.spec.density.gaussianMixture ? x : null;
    });
    assert.ok(Number(s.revision) > rev);
    const mean = s.spec.density.gaussianMixture.components[0].mean;
    assert.ok(Math.hypot(mean.x - 100, mean.y - 15) < 0.5, JSON.stringify(mean));
    // The frames carry the new revision, and the page redraws the density for it.
    await until('a frame of the new revision', () => frames.last && Number(frames.last.revision) >= Number(s.revision));
    await until('the page on the new revision', async () => (await page.evaluate(() => window.covplanLive.densityRevision)) >= Number(s.revision));
    assert.deepEqual(errors, []);
  });

  it('pauses, stops and resumes from the page, the whole session and one agent', async () => {
    const all = (mode) => frames.last && frames.last.agents.length > 0 &&
        frames.last.agents.every((a) => (a.control || 'CONTROL_RUNNING') === mode);
    const controls = () => page.evaluate(() => [...document.querySelectorAll('[data-test=agents] tr')].map((tr) =>
      [tr.dataset.agent, tr.querySelector('[data-cell=control]').textContent]));
    await page.click('[data-test=pause]');
    await until('every agent paused in the frames', () => all('CONTROL_PAUSED'));
    await until('the table says paused', async () => (await controls()).every(([, c]) => c === 'paused'));
    await until('the labels say paused', async () => {
      const d = await page.evaluate(() => window.covplanLive.drawn);
      return d.labels.length === d.agents.length && d.labels.every((l) => / \(paused\)$/.test(l.text));
    });
    // Held: a paused fleet's setpoints move less than a millimetre over a second of frames.
    const held = frames.last;
    await page.waitForTimeout(1000);
    for (const a of frames.last.agents) {
      const b = held.agents.find((x) => x.id === a.id);
      assert.ok(Math.hypot(a.position.x - b.position.x, a.position.y - b.position.y) < 1e-3, `${a.id} held`);
    }
    await page.click('[data-test=resume]');
    await until('every agent running again', () => all('CONTROL_RUNNING'));
    // One agent from its row: paused alone, its button now resumes it. (The button acts on what its
    // row shows: the table catches up with the frames within a quarter of a second.)
    const r1Button = page.locator('tr[data-agent="r1"] [data-test=agent-pause]');
    await until('r1\'s button pauses', async () => (await r1Button.innerText()) === 'pause');
    await page.click('tr[data-agent="r1"] [data-test=agent-pause]');
    await until('r1 paused alone', () => frames.last && frames.last.agents.every((a) =>
      (a.control || 'CONTROL_RUNNING') === (a.id === 'r1' ? 'CONTROL_PAUSED' : 'CONTROL_RUNNING')));
    await until('its button resumes', async () => (await r1Button.innerText()) === 'resume');
    await page.click('tr[data-agent="r1"] [data-test=agent-pause]');
    await until('r1 running', () => all('CONTROL_RUNNING'));
    await page.click('[data-test=emergency-stop]');
    await until('every agent stopped', () => all('CONTROL_STOPPED'));
    await until('the table says stopped', async () => (await controls()).every(([, c]) => c === 'stopped'));
    await page.click('[data-test=resume]');
    await until('running after the stop', () => all('CONTROL_RUNNING'));
    // The density that is live is named as it is (the previous test drew one component).
    assert.match(await page.locator('[data-test=density-now]').innerText(), /Gaussian mixture, 1 component/);
    // Labels of a tight cluster are placed clear of one another.
    const boxes = await page.evaluate(async () => {
      const {placeLabels} = await import('/ui/draw.js');
      const ctx = document.createElement('canvas').getContext('2d');
      return placeLabels(ctx, [0, 1, 2, 3].map((k) => ({sx: 100 + 4 * k, sy: 100 + 3 * (k % 2), text: `r${k + 10}`})));
    });
    assert.equal(boxes.length, 4);
    for (let i = 0; i < boxes.length; ++i) {
      for (let j = i + 1; j < boxes.length; ++j) {
        const a = boxes[i], b = boxes[j];
        assert.ok(!(a.x < b.x + b.w && b.x < a.x + a.w && a.y < b.y + b.h && b.y < a.y + a.h), `${a.text} and ${b.text} overlap`);
      }
    }
    assert.deepEqual(errors, []);
  });

  it('shows the cursor in longitude/latitude and a north arrow on a site uploaded in it', async () => {
    const region = await api(server.url, 'POST', '/v1/regions', drivewaySiteLonLat());
    const s = await api(server.url, 'POST', '/v1/sessions', {regionId: region.id, agents: [{id: 'a'}, {id: 'b'}], rateHz: 10});
    await page.goto(`${server.url}/ui/#/sessions/${s.id}`);
    await page.locator('[data-test=stream-state]:text-is("live")').waitFor();
    const north = await until('the north arrow', () => page.evaluate(() => window.covplanLiveView.northArrow));
    assert.ok(Math.abs(north.dx) < 1e-9 && Math.abs(north.dy + 1) < 1e-9, `north is up: ${JSON.stringify(north)}`);
    // The cursor over a point of the site: the page's degrees are the API's for the point under it.
    const box = await page.locator('[data-test=live-world]').boundingBox();
    const [sx, sy] = await page.evaluate(() => window.covplanLiveView.toScreen({x: 10, y: -5}));
    await page.mouse.move(box.x + sx, box.y + sy);
    const shown = await until('the cursor in degrees', async () => {
      const d = await page.evaluate(() => document.querySelector('[data-test=cursor]').dataset);
      return d.lon ? {lon: Number(d.lon), lat: Number(d.lat)} : null;
    });
    const under = await page.evaluate(([x, y]) => window.covplanLiveView.toWorld(x, y), [sx, sy]);
    const expected = (await api(server.url, 'POST', `/v1/regions/${region.id}/points`, {direction: 'TO_INPUT', points: [under]})).points[0];
    assert.ok(Math.abs(shown.lon - expected.x) < 1e-6 && Math.abs(shown.lat - expected.y) < 1e-6,
              `${JSON.stringify(shown)} against ${JSON.stringify(expected)}`);
    assert.match(await page.locator('[data-test=cursor]').innerText(), /° N, .*° E/);
    await page.waitForTimeout(500);
    await page.screenshot({path: path.join(shots, 'web-live-lonlat.png')});
    await api(server.url, 'DELETE', `/v1/sessions/${s.id}`);
    await page.goto(`${server.url}/ui/#/sessions/${sessionId}`);
    await page.locator('[data-test=stream-state]:text-is("live")').waitFor();
    assert.deepEqual(errors, []);
  });

  it('marks a lost agent', async () => {
    // The fleet reports where the setpoints are (r1 at a spot of its own), r2 included twice;
    // then r2 goes silent: after lost_after_s (2 s) it is lost, and only it.
    const report = async (withR2) => {
      const reports = frames.last.agents.filter((a) => a.mode === 'AGENT_ACTIVE' && (withR2 || a.id !== 'r2'))
        .map((a) => ({agentId: a.id, position: a.id === 'r1' ? {x: 6, y: 6} : a.position}));
      await api(server.url, 'POST', `/v1/sessions/${sessionId}/reports`, {reports});
      await new Promise((r) => setTimeout(r, 250));
    };
    await report(true);
    await report(true);
    const deadline = Date.now() + 8000;
    let lost = false;
    while (!lost && Date.now() < deadline) {
      await report(false);
      lost = frames.last.agents.some((a) => a.id === 'r2' && a.mode === 'AGENT_LOST');
    }
    assert.ok(lost, 'r2 lost in the frames');
    await until('r2 lost on the page', async () => {
      const d = await page.evaluate(() => window.covplanLive.drawn.agents.find((a) => a.id === 'r2'));
      return d && d.mode === 'AGENT_LOST' && (await page.locator('tr[data-agent="r2"].lost').count()) === 1;
    });
    assert.equal(await page.locator('tr[data-agent="r2"] [data-cell=mode]').innerText(), 'lost');
    assert.match(await page.locator('tr[data-agent="r1"] [data-cell=reported]').innerText(), /^6\.00, 6\.00$/);
    const lostNow = frames.last.agents.filter((a) => a.mode === 'AGENT_LOST').map((a) => a.id);
    assert.deepEqual(lostNow, ['r2']);
    await page.evaluate(() => window.scrollTo(0, 0));
    await page.waitForTimeout(600);  // the table and charts refresh 4 times a second
    await page.screenshot({path: path.join(shots, 'web-live-lost.png')});
    assert.deepEqual(errors, []);
  });

  it('recovers by itself when the server restarts', async () => {
    const earlier = errors.length;
    const tickBefore = await page.evaluate(() => window.covplanLive.drawn.tick);
    frames.close();
    const port = server.port;
    assert.equal(await server.stop('SIGTERM'), 0);
    await page.locator('[data-test=stream-state]:text-is("reconnecting")').waitFor();
    server = await startServer({dataDir: storeDir(data), httpPort: port});
    await page.locator('[data-test=stream-state]:text-is("live")').waitFor({timeout: 20000});
    await until('frames after the restart', async () => {
      const d = await page.evaluate(() => window.covplanLive.drawn);
      return d.tick > tickBefore + 5 && d.agents.some((a) => a.id === 'z9');
    }, 20000);
    assert.ok(await page.evaluate(() => window.covplanLive.reconnects) >= 1);
    // What the browser logged meanwhile is the requests the server refused or could not take while
    // it was down or resuming its sessions, and nothing the page threw.
    for (const e of errors.slice(earlier)) {
      assert.match(e, /^console: Failed to load resource: (net::ERR_CONNECTION_REFUSED|the server responded with a status of 503)/);
    }
  });

  it('gives back the views and the event stream of every page it leaves, even one still loading', async () => {
    // The server's own count of open streams: the page's is the only one (Node's closed above).
    const serverStreams = async () => {
      const text = await (await fetch(server.url + '/metrics')).text();
      return Number(text.match(/^covplan_streams_open (\S+)$/m)[1]);
    };
    const held = () => page.evaluate(() => ({...window.covplanHeld}));
    // Errors from here on (the restart above makes the browser log the 503s it got while the
    // server resumed its sessions).
    const earlier = errors.length;
    assert.deepEqual(await held(), {views: 2, streams: 1});  // the live world and its annulus view
    assert.equal(await serverStreams(), 1);
    await page.evaluate((id) => { location.hash = `#/regions/${id}`; }, exampleId);
    await page.locator('[data-test=map-status][data-state=ready]').waitFor({state: 'attached', timeout: 60000});
    assert.deepEqual(await held(), {views: 3, streams: 0});  // the region, its mesh, the annulus image
    await until('the server sees the page\'s stream closed', async () => (await serverStreams()) === 0, 5000);
    await page.evaluate((id) => { location.hash = `#/plan?region=${id}`; }, exampleId);
    await page.locator('[data-test=plan]').waitFor();
    await until('the plan page\'s views alone', async () => (await held()).views === 2, 5000);
    // Left before it loaded (its session's GET held back 1 s, the regions page asked for at
    // 0.2 s): the live page opens nothing, and fills nothing over the regions page.
    let held_back = 0;
    const slow = `${server.url}/v1/sessions/${sessionId}`;
    await page.route(slow, async (route) => {
      ++held_back;
      await new Promise((r) => setTimeout(r, 1000));
      await route.continue();
    });
    await page.evaluate((id) => {
      location.hash = `#/sessions/${id}`;
      setTimeout(() => { location.hash = '#/regions'; }, 200);
    }, sessionId);
    await page.locator(`tr[data-region="${exampleId}"]`).waitFor();
    await page.waitForTimeout(1500);
    await page.unroute(slow);
    assert.equal(held_back, 1, 'the live page asked for its session');
    assert.deepEqual(await held(), {views: 0, streams: 0});
    assert.equal(await page.locator('[data-test=stream-state]').count(), 0);
    assert.equal(await serverStreams(), 0);
    assert.deepEqual(errors.slice(earlier), []);
  });

  it('shows a live session on a warehouse of 12 racks, its bars in pieces round the racks', async () => {
    const earlier = errors.length;
    const geojson = JSON.parse(readFileSync(path.join(kRepo, 'examples/warehouse.geojson'), 'utf8'));
    const region = await api(server.url, 'POST', '/v1/regions', geojson);
    assert.equal(region.obstacles, 12);
    const agents = Array.from({length: 12}, (_, i) => ({id: `w${i + 1}`}));
    // Robots 0.4 m across the middle (the session runs in the free space), 8 time units a second.
    const s = await api(server.url, 'POST', '/v1/sessions',
                        {regionId: region.id, agents, rateHz: 10, timeScale: 8, maxSpeed: 6, robotRadius: 0.4});
    const wf = watchFrames(server.url, s.id);
    try {
      await page.goto(`${server.url}/ui/#/sessions/${s.id}`);
      await page.locator('[data-test=stream-state]:text-is("live")').waitFor({timeout: 30000});
      // A drawn frame whose bars the racks cut: as many pieces drawn as the frame has.
      const shown = await until('a drawn frame with bars in pieces', async () => {
        const d = await page.evaluate(() => window.covplanLive.drawn);
        const f = d && wf.byTick.get(d.tick);
        if (!f || !f.bars || f.bars.length !== 12) return null;
        const pieces = f.bars.reduce((n, b) => n + 1 + (b.morePieces || []).length, 0);
        return pieces > 12 ? {drawn: d.barPieces, pieces} : null;
      }, 30000);
      assert.equal(shown.drawn, shown.pieces);
      // Balanced, and the fleet gone round the racks to its targets.
      await until('the workloads balanced and the fleet at its targets', () => wf.last && wf.last.imbalance < 1e-3 &&
          wf.last.agents.every((a) => Math.hypot(a.position.x - a.target.x, a.position.y - a.target.y) < 0.5), 60000);
      await page.evaluate(() => window.scrollTo(0, 0));
      await page.waitForTimeout(1000);
      await page.screenshot({path: path.join(shots, 'web-live-warehouse.png')});
      assert.deepEqual(errors.slice(earlier), []);
    } finally {
      wf.close();
      await api(server.url, 'DELETE', `/v1/sessions/${s.id}`);
    }
  });
});

function fmt3(v) { return Math.abs(v) >= 1e4 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(2) : v.toFixed(3); }
function rgb(css) { const m = (css || '').match(/\d+/g); return m ? m.slice(0, 3).join(',') : ''; }

describe('the web view on a server with API keys', () => {
  let data, server, browser, page, errors;
  const operatorKey = 'cvp-operator-key-for-the-browser-test';
  const readerKey = 'cvp-reader-key-for-the-browser-test';

  before(async () => {
    ({data, server, browser, page, errors} = await setUp('covplan-web-keys-', (dir) => {
      const hash = (k) => createHash('sha256').update(k).digest('hex');
      const keys = path.join(dir, 'keys');
      writeFileSync(keys, `acme operator sha256:${hash(operatorKey)}\nacme reader sha256:${hash(readerKey)}\n`);
      return ['--api-keys', keys];
    }));
  });
  after(() => tearDown({data, server, browser}));

  it('asks for a key, then uses it for every call and for the event stream', async () => {
    await page.goto(server.url + '/ui/#/regions');
    await page.locator('[data-test=page-error]').waitFor();
    assert.match(await page.locator('[data-test=page-error]').innerText(), /authorization/);
    assert.ok(errors.length > 0 && errors.every((e) => /status of 401/.test(e)), errors.join('\n'));
    errors.length = 0;

    await page.fill('#api-key', readerKey);
    await page.locator('#api-key').dispatchEvent('change');
    await page.locator('[data-test=upload]').waitFor();
    const file = path.join(data.dir, 'yard.geojson');
    writeFileSync(file, readFileSync(path.join(kRepo, 'examples/yard.geojson')));
    await page.setInputFiles('[data-test=upload]', file);
    await until('the refusal', async () => /PERMISSION_DENIED/.test(await page.locator('#toast').innerText()));
    errors.length = 0;

    await page.fill('#api-key', operatorKey);
    await page.locator('#api-key').dispatchEvent('change');
    await page.locator('[data-test=upload]').waitFor();
    await page.setInputFiles('[data-test=upload]', file);
    const auth = {Authorization: `Bearer ${operatorKey}`};
    const region = await until('the region stored', async () => {
      const r = await (await fetch(server.url + '/v1/regions', {headers: auth})).json();
      return r.regions && r.regions[0];
    });
    await page.locator(`tr[data-region="${region.id}"]`).waitFor();
    const session = await (await fetch(server.url + '/v1/sessions', {method: 'POST', headers: {...auth, 'Content-Type': 'application/json'},
      body: JSON.stringify({regionId: region.id, agents: [{id: 'k1'}, {id: 'k2'}], rateHz: 10})})).json();
    await page.goto(`${server.url}/ui/#/sessions/${session.id}`);
    await page.locator('[data-test=stream-state]:text-is("live")').waitFor();
    await until('frames drawn', async () => (await page.evaluate(() => window.covplanLive.frames)) > 5);
    assert.deepEqual(errors, []);
  });
});
