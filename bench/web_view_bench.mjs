// Frame-time figures of the live page in Debian's chromium (headless): a session of 64 agents at
// 20 Hz on a real covplan-server, the page open on it, and for each run of `seconds`: frames
// received per second, the time one draw of the world view takes, the gaps between animation
// frames and how many are dropped (a gap over 1.5 times the median), and the latency from the
// frame's publication to its arrival in the page. Medians over the runs.
//
//   node bench/web_view_bench.mjs [--agents 64] [--rate 20] [--seconds 10] [--runs 3]
//   (COVPLAN_SERVER picks the binary; default build/server/covplan-server)

import path from 'node:path';
import {api, kRepo, launchBrowser, openPage, percentile, startServer, tempDir} from '../tests/browser/harness.mjs';

const arg = (name, fallback) => {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 ? Number(process.argv[i + 1]) : fallback;
};
const agents = arg('agents', 64), rate = arg('rate', 20), seconds = arg('seconds', 10), runs = arg('runs', 3);

const data = tempDir('covplan-web-bench-');
const server = await startServer({dataDir: data.dir, args: ['--load-region', path.join(kRepo, 'examples/yard.geojson')]});
const browser = await launchBrowser();
try {
  const region = (await api(server.url, 'GET', '/v1/regions')).regions[0].id;
  const session = await api(server.url, 'POST', '/v1/sessions', {
    regionId: region, rateHz: rate, agents: Array.from({length: agents}, (_, i) => ({id: `a${i + 1}`}))});
  const {page, errors} = await openPage(browser);
  // The baseline: the same browser's animation frames on a page that draws nothing per frame.
  await page.goto(`${server.url}/ui/#/regions`);
  await page.waitForTimeout(1000);
  const idle = await page.evaluate((ms) => new Promise((done) => {
    const gaps = [];
    let last = null;
    const t0 = performance.now();
    const tick = (now) => {
      if (last !== null) gaps.push(now - last);
      last = now;
      if (now - t0 < ms) requestAnimationFrame(tick); else done(gaps);
    };
    requestAnimationFrame(tick);
  }), seconds * 1000);
  const idle50 = percentile(idle, 0.5);
  console.log(`idle page: gap p50 ${idle50.toFixed(2)} ms, p99 ${percentile(idle, 0.99).toFixed(2)} ms, ` +
              `max ${Math.max(...idle).toFixed(1)} ms, dropped ${idle.filter((g) => g > 1.5 * idle50).length} of ${idle.length}`);
  await page.goto(`${server.url}/ui/#/sessions/${session.id}`);
  await page.locator('[data-test=stream-state]:text-is("live")').waitFor();
  await page.waitForTimeout(2000);  // the first frames, the density image, the layout
  const results = [];
  for (let r = 0; r < runs; ++r) {
    await page.evaluate(() => window.covplanLive.reset());
    await page.waitForTimeout(seconds * 1000);
    const s = await page.evaluate(() => {
      const l = window.covplanLive;
      return {frames: l.frames, draws: l.draws, drawMs: l.drawMs, gaps: l.rafGapsMs, latency: l.latencyMs,
              agents: l.drawn ? l.drawn.agents.length : 0};
    });
    const gap50 = percentile(s.gaps, 0.5);
    const result = {
      framesPerSecond: s.frames / seconds, drawsPerSecond: s.draws / seconds, agentsDrawn: s.agents,
      drawP50: percentile(s.drawMs, 0.5), drawP99: percentile(s.drawMs, 0.99), drawMax: Math.max(...s.drawMs),
      gapP50: gap50, gapP99: percentile(s.gaps, 0.99), gapMax: Math.max(...s.gaps), dropped: s.gaps.filter((g) => g > 1.5 * gap50).length,
      animationFrames: s.gaps.length, latencyP50: percentile(s.latency, 0.5), latencyP99: percentile(s.latency, 0.99),
    };
    results.push(result);
    console.log(`run ${r + 1}: ${JSON.stringify(result, (k, v) => (typeof v === 'number' ? Number(v.toFixed(2)) : v))}`);
  }
  const median = (k) => percentile(results.map((x) => x[k]), 0.5);
  console.log(`web view, ${agents} agents at ${rate} Hz, medians of ${runs} runs of ${seconds} s (chromium headless):`);
  console.log(`  frames received ${median('framesPerSecond').toFixed(1)}/s, drawn ${median('drawsPerSecond').toFixed(1)}/s`);
  console.log(`  one draw: p50 ${median('drawP50').toFixed(2)} ms, p99 ${median('drawP99').toFixed(2)} ms`);
  console.log(`  animation frames: gap p50 ${median('gapP50').toFixed(2)} ms, p99 ${median('gapP99').toFixed(2)} ms, ` +
              `max ${median('gapMax').toFixed(1)} ms, dropped ${median('dropped')} of ${median('animationFrames')}`);
  console.log(`  latency publish -> page: p50 ${median('latencyP50').toFixed(1)} ms, p99 ${median('latencyP99').toFixed(1)} ms`);
  if (errors.length) console.log(`console errors: ${errors.join('\n')}`);
} finally {
  await browser.close();
  await server.stop();
  data.remove();
}
