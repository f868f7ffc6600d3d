// What a page holds while it is shown, given back when the router leaves it: its views' resize
// observers, its event stream, its timers. A page left while it still loads (its awaits resolve
// after the next page began) finds its scope closed: what it adds then is let go at once, and the
// element it fills is no longer in the document.
//
//   const scope = new PageScope();  const view = scope.own(new WorldView(...));  scope.close();

export class PageScope {
  constructor() {
    this.held = [];
    this.closed = false;
  }

  // x: a function to call, or an object with destroy(). Returns x.
  own(x) {
    if (this.closed)
      release(x);
    else
      this.held.push(x);
    return x;
  }

  close() {
    if (this.closed) return;
    this.closed = true;
    for (const x of this.held.reverse()) release(x);
    this.held = [];
  }
}

function release(x) {
  try {
    if (typeof x === 'function')
      x();
    else
      x.destroy();
  } catch (e) {
    console.error('a page did not clean up:', e);
  }
}
