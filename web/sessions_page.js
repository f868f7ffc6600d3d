// Sessions: every live session (on a shared store, every replica's), one created from a form,
// one deleted.
//
//   showSessions(main);

import {api} from './api.js';
import {el, field, toast} from './dom.js';
import {listAll} from './regions_page.js';

export async function showSessions(main) {
  const [sessions, regions] =
      await Promise.all([listAll('/v1/sessions', 'sessions'), listAll('/v1/regions', 'regions')]);
  const regionSelect = el('select', {'data-test': 'region'}, regions.map((r) => el('option', {value: r.id}, r.id)));
  const agents = el('input', {type: 'number', min: 1, max: 256, value: 6, 'data-test': 'agents'});
  const rate = el('input', {type: 'number', min: 0.5, max: 100, step: 0.5, value: 10, 'data-test': 'rate'});
  const strategy =
      el('select', {'data-test': 'strategy'}, ['sectorial', 'sectorial-cbf'].map((s) => el('option', {value: s}, s)));
  const create =
      el('button', {
        className: 'primary',
        'data-test': 'create',
        onclick: async () => {
          try {
            const n = Number(agents.value);
            const s = await api('POST', '/v1/sessions', {
              regionId: regionSelect.value,
              strategy: strategy.value,
              rateHz: Number(rate.value),
              agents: Array.from({length: n}, (_, i) => ({id: `a${i + 1}`}))
            });
            location.hash = `#/sessions/${s.id}`;
          } catch (e) {
            toast(e);
          }
        }
      },
         'Start a session');
  const rows = sessions.map(
      (s) =>
          el('tr', {'data-session': s.id}, el('td', {}, el('a', {href: `#/sessions/${s.id}`}, s.id)),
             el('td', {}, s.spec.regionId), el('td', {className: 'num'}, String((s.spec.agents || []).length)),
             el('td', {className: 'num'}, String(s.spec.rateHz || 10)), el('td', {}, s.running ? 'running' : 'stopped'),
             el('td', {}, s.runner || ''),
             el('td', {},
                el('button',
                   {
                     className: 'danger',
                     onclick: async () => {
                       if (!confirm(`Delete ${s.id}?`)) return;
                       try {
                         await api('DELETE', `/v1/sessions/${s.id}`);
                         showSessions(main);
                       } catch (e) {
                         toast(e);
                       }
                     }
                   },
                   'delete'))));
  if (!rows.length) rows.push(el('tr', {}, el('td', {colspan: 7}, 'No sessions.')));
  main.replaceChildren(
      el('h1', {}, 'Sessions'),
      el('div', {className: 'controls'}, field('Region', regionSelect), field('Agents', agents),
         field('Frames per second', rate), field('Strategy', strategy), create),
      el('table', {className: 'list'},
         el('thead', {},
            el('tr', {}, ...['id', 'region', 'agents', 'Hz', 'state', 'runner', ''].map((h) => el('th', {}, h)))),
         el('tbody', {}, rows)));
}
