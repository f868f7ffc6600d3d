// The REST API as the page uses it: JSON calls with the operator's API key, and a session's
// Server-Sent Events read over fetch (EventSource cannot send an Authorization header), which
// reconnects by itself when the server goes away and comes back.
//
//   const regions = await api('GET', '/v1/regions');
//   const stream = openEvents('/v1/sessions/ses_1/events', {onFrame, onState});  stream.close();

import {held} from './held.js';

const kKeyStorage = 'covplan.apiKey';

export function apiKey() {
  return localStorage.getItem(kKeyStorage) || '';
}
export function setApiKey(key) {
  if (key)
    localStorage.setItem(kKeyStorage, key);
  else
    localStorage.removeItem(kKeyStorage);
}

// An answer other than 2xx: the server's error body ({"error": {code, status, message}}).
export class ApiError extends Error {
  constructor(httpStatus, status, message) {
    super(message);
    this.httpStatus = httpStatus;  // 400, 404, 503, ... (0: the server could not be reached)
    this.status = status;          // "INVALID_ARGUMENT", ...
  }
}

function headers(json) {
  const h = {};
  if (json) h['Content-Type'] = 'application/json';
  const key = apiKey();
  if (key) h.Authorization = `Bearer ${key}`;
  return h;
}

// body: an object (sent as JSON), a string (sent as it is: a GeoJSON file) or undefined.
export async function api(method, path, body) {
  let res;
  try {
    res = await fetch(path, {
      method,
      headers: headers(body !== undefined),
      body: body === undefined     ? undefined :
          typeof body === 'string' ? body :
                                     JSON.stringify(body),
    });
  } catch (e) {
    throw new ApiError(0, 'UNAVAILABLE', `the server could not be reached (${e.message})`);
  }
  const text = await res.text();
  let json = null;
  try {
    json = text ? JSON.parse(text) : {};
  } catch { /* not JSON: reported below */
  }
  if (!res.ok) {
    const err = json && json.error ? json.error : {};
    throw new ApiError(res.status, err.status || String(res.status), err.message || text || res.statusText);
  }
  if (json === null) throw new ApiError(res.status, 'INTERNAL', `${path}: the answer is not JSON`);
  return json;
}

// Reads `path`'s event stream: onFrame(frame, receivedAtMs) for each frame, onState(state, detail)
// with 'open', 'reconnecting' (the server went away: tried again with a growing pause up to 5 s),
// 'ended' (the session stopped or was deleted: no retry) or 'refused' (401/403/404: no retry).
export function openEvents(path, {onFrame, onState}) {
  let closed = false;
  let controller = null;
  let pause = 250;
  const run = async () => {
    while (!closed) {
      controller = new AbortController();
      let ended = null;
      try {
        const res = await fetch(path, {headers: headers(false), signal: controller.signal});
        if (!res.ok) {
          let message = res.statusText;
          try {
            message = (await res.json()).error.message;
          } catch { /* keep the status text */
          }
          if ([400, 401, 403, 404].includes(res.status)) {
            onState('refused', `${res.status}: ${message}`);
            return;
          }
          throw new Error(`${res.status}: ${message}`);
        }
        onState('open', '');
        pause = 250;
        const reader = res.body.getReader();
        const decoder = new TextDecoder();
        let buffer = '';
        for (;;) {
          const {value, done} = await reader.read();
          if (done) break;
          buffer += decoder.decode(value, {stream: true});
          let cut;
          while ((cut = buffer.indexOf('\n\n')) >= 0) {
            const event = parseEvent(buffer.slice(0, cut));
            buffer = buffer.slice(cut + 2);
            if (event.type === 'frame')
              onFrame(JSON.parse(event.data), performance.now());
            else if (event.type === 'end')
              ended = JSON.parse(event.data);
          }
        }
      } catch (e) {
        if (closed) return;
        onState('reconnecting', e.message);
      }
      if (closed) return;
      // UNAVAILABLE is a server going away (a restart or a drain): the session goes on elsewhere
      // or after it, so come back. Anything else ended the session.
      if (ended && ended.status !== 'UNAVAILABLE') {
        onState('ended', `${ended.status}: ${ended.message}`);
        return;
      }
      onState('reconnecting', ended ? ended.message : 'the stream closed');
      await new Promise((resolve) => setTimeout(resolve, pause));
      pause = Math.min(pause * 2, 5000);
    }
  };
  run();
  ++held.streams;
  return {
    close() {
      if (closed) return;
      closed = true;
      --held.streams;
      if (controller) controller.abort();
    }
  };
}

function parseEvent(block) {
  const event = {type: 'message', data: ''};
  for (const line of block.split('\n')) {
    if (line.startsWith(':')) continue;  // keep-alive comment
    const colon = line.indexOf(':');
    const field = colon < 0 ? line : line.slice(0, colon);
    const value = colon < 0 ? '' : line.slice(colon + 1).replace(/^ /, '');
    if (field === 'event')
      event.type = value;
    else if (field === 'data')
      event.data += (event.data ? '\n' : '') + value;
  }
  return event;
}
