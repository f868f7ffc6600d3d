// Small DOM helpers the pages share: elements built from data (text is always set as text, never
// parsed as markup, so names from the server cannot inject anything), a toast for errors, numbers.
//
//   main.append(el('button', {onclick: go, 'data-test': 'plan'}, 'Plan'));

export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k.startsWith('on'))
      node.addEventListener(k.slice(2), v);
    else if (k === 'className')
      node.className = v;
    else if (k === 'value')
      node.value = v;
    else
      node.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return node;
}

let toastTimer = null;
// Shows an error (an ApiError names the field and the problem) or a message for a few seconds.
export function toast(message, kind = 'error') {
  const t = document.getElementById('toast');
  t.textContent =
      message instanceof Error ? `${message.status ? message.status + ': ' : ''}${message.message}` : message;
  t.className = kind;
  t.hidden = false;
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => {
    t.hidden = true;
  }, 6000);
}

export function fmt(v, digits = 3) {
  if (v === undefined || v === null || Number.isNaN(v)) return '–';
  const n = Number(v);
  if (Math.abs(n) >= 1e4 || (Math.abs(n) < 1e-3 && n !== 0)) return n.toExponential(2);
  return n.toFixed(digits);
}

export function field(label, input) {
  return el('label', {className: 'field'}, label, input);
}
