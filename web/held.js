// How many views (each a resize observer) and event streams are open now. The browser tests read
// it as window.covplanHeld: a page the router left must hold none.
//
//   ++held.views;  ...  --held.views;

export const held = {
  views: 0,
  streams: 0
};
window.covplanHeld = held;
