// The page's test hooks: window.__mt, read by the browser tests and the benchmark (read-only use,
// but for the hooks themselves).  app.js and the panels add their counters and predicates to it.

export function testHooks(state, store) {
  const MT = { ready: false, state, store, latencies: [], drives: 0, overlayDraws: 0, errors: [], viewer: null,
               drive: null, live: null };
  window.__mt = MT;
  return MT;
}
