// The page's state and the one way to change it.
//
//   store.setState(patch, meta)   shallow merge of `patch` into the state; the keys whose value
//                                 changed (!==) are the "changed" set.  Values are replaced,
//                                 never mutated: a drag makes a new set-A object.
//   store.subscribe(keys, fn, name)
//                                 fn(state, changed, meta) runs after every setState that changed
//                                 one of `keys`; returns an unsubscribe function.
//   store.run(names, meta)        re-runs the named effects now (after state was changed in place,
//                                 e.g. by a browser test, or to force a redraw).
//
// Subscribers run synchronously, in the order they subscribed (app.js subscribes the drive
// first, so a request is on the network before anything is redrawn).  A subscriber that
// throws is reported on the console and does not stop the others.  `meta` says why the state
// changed, for the effects that care: {phase: "move" | "end", axis, edit: true, eventTime}.
//
// The page's one store is `store` below (app.js fills it); a panel added later subscribes to the
// keys it draws from (see web/README.md, "State and effects").

import { DEFAULT_UNITS } from "./units.js";

export function createStore(initial) {
  const state = { ...initial };
  const subs = [];

  function call(s, changed, meta) {
    try {
      s.fn(state, changed, meta);
    } catch (e) {
      console.error(`effect ${s.name} failed:`, e);
    }
  }

  return {
    state,

    setState(patch, meta = {}) {
      const changed = new Set();
      for (const [k, v] of Object.entries(patch)) {
        if (state[k] !== v) {
          state[k] = v;
          changed.add(k);
        }
      }
      if (!changed.size) return changed;
      for (const s of [...subs]) {
        if (s.keys.some((k) => changed.has(k))) call(s, changed, meta);
      }
      return changed;
    },

    subscribe(keys, fn, name = fn.name || "anonymous") {
      const s = { keys: [...keys], fn, name };
      subs.push(s);
      return () => { const i = subs.indexOf(s); if (i >= 0) subs.splice(i, 1); };
    },

    run(names, meta = {}) {
      const want = new Set(Array.isArray(names) ? names : [names]);
      for (const s of [...subs]) {
        if (want.has(s.name)) call(s, new Set(s.keys), meta);
      }
    },

    /** Names and keys of the subscribers, in run order (for docs and tests). */
    effects() {
      return subs.map((s) => ({ name: s.name, keys: [...s.keys] }));
    },
  };
}

/** The dashboard's state.  Keys (all replaced through setState):
 *  sets, simulators, regions  - stored parameter sets, simulators, the selected simulator's fidelity curves
 *  traj, sim                  - current trajectory {id, name, duration_s, ...} and simulator id
 *  group                      - the picked trajectory group (GET /api/groups/{id}) or null; traj is then
 *                               its first tuning member (the overlays show it)
 *  groupEval                  - {key, a, b}: POST /api/groups/{id}/evaluate of set A and set B (or null)
 *  a, aOrig, b                - set A (being edited; `modified` once edited), its stored original, set B
 *  units, weights, margin     - display units {length, angle}, E_MC weights, travel margin
 *  drive                      - the last drive answer drawn (set B's part under `compare`)
 *  t, view                    - time cursor [s], the set shown in the 3D view ("a" | "b")
 *  atBounds                   - parameter-set id -> names of parameters an optimisation left at a bound */
export const store = createStore({
  sets: [], simulators: [], regions: null,
  traj: null, sim: "vms", group: null, groupEval: null,
  a: null, aOrig: null, b: null,
  units: { ...DEFAULT_UNITS }, weights: null, margin: 1,
  drive: null, t: 0, view: "a",
  atBounds: {},
});
