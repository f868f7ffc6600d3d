// The web view's entry: a hash router over the pages (#/regions, #/regions/<id>, #/plan,
// #/sessions, #/sessions/<id>), the API key field, and the server's liveness in the header.
//
//   <script type="module" src="app.js"></script>

import {apiKey, setApiKey} from './api.js';
import {el, toast} from './dom.js';
import {showLive} from './live_page.js';
import {PageScope} from './page_scope.js';
import {showPlan} from './plan_page.js';
import {showRegion, showRegions} from './regions_page.js';
import {showSessions} from './sessions_page.js';

// The page shown now: what it holds (views, its event stream), given back when the next route
// begins, even while the page still loads.
let scope = null;

async function route() {
  if (scope) scope.close();
  const mine = scope = new PageScope();
  document.getElementById('toast').hidden = true;
  // Each page fills an element of its own, so that one left while loading fills a detached one.
  const main = el('div');
  document.getElementById('main').replaceChildren(main);
  const [path, q] = (location.hash.slice(1) || '/regions').split('?');
  const parts = path.split('/').filter(Boolean);
  const query = new URLSearchParams(q || '');
  for (const a of document.querySelectorAll('nav a')) a.classList.toggle('current', a.dataset.nav === parts[0]);
  main.replaceChildren(el('p', {}, 'Loading…'));
  try {
    if (parts[0] === 'regions' && parts[1])
      await showRegion(main, parts[1], mine);
    else if (parts[0] === 'plan')
      await showPlan(main, query, mine);
    else if (parts[0] === 'sessions' && parts[1])
      await showLive(main, parts[1], mine);
    else if (parts[0] === 'sessions')
      await showSessions(main);
    else
      await showRegions(main);
  } catch (e) {
    if (mine.closed) return;
    main.replaceChildren(el('h1', {}, 'Could not load this page'), el('p', {'data-test': 'page-error'}, e.message));
    toast(e);
  }
}

async function pollHealth() {
  const badge = document.getElementById('server-status');
  try {
    const r = await fetch('/healthz');
    const h = await r.json();
    badge.textContent = h.status === 'SERVING' ? 'server up' : 'server draining';
    badge.className = `badge ${h.status === 'SERVING' ? 'open' : 'reconnecting'}`;
  } catch {
    badge.textContent = 'server unreachable';
    badge.className = 'badge reconnecting';
  }
}

const key = document.getElementById('api-key');
key.value = apiKey();
key.addEventListener('change', () => {
  setApiKey(key.value.trim());
  route();
});
window.addEventListener('hashchange', route);
route();
pollHealth();
setInterval(pollHealth, 3000);
