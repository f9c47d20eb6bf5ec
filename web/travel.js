// Cab travel time histories per axis (the paper's Fig. 13) with the +/- position limits (dashed)
// and, below 1, the travel margin (dotted).  After the run the drive goes on for the simulator's
// settling tail on rest input (drive.tail): it is drawn on the same curves over a shaded band
// labelled "settling tail (rest)", because travel limits must hold there too.

import { AXES, label, toDisplay } from "./units.js";
import { COLORS, TimeGrid, axisRefs, gridLayout, line, tailBands } from "./plots.js";

/** The run's samples followed by the tail's (both SI), for one axis. */
function joined(run, tail) {
  return tail ? run.concat(tail) : run;
}

export class TravelPlots extends TimeGrid {
  render(drive, units, margin = 1) {
    const t = drive.time;
    const tail = drive.tail && drive.tail.time?.length ? drive.tail : null;
    const tRun = t[t.length - 1];
    const tEnd = tail ? tail.time[tail.time.length - 1] : tRun;
    const tt = tail ? joined(t, tail.time) : t;
    const ctail = drive.compare?.tail ?? null;
    const data = [];
    for (const axis of AXES) {
      const refs = axisRefs(axis);
      const lim = toDisplay(drive.limits?.[axis] ?? null, axis, "position", units);
      if (lim !== null && lim !== undefined) {
        for (const s of [1, -1]) {
          data.push(line([0, tEnd], [s * lim, s * lim], COLORS.limit, { refs, dash: "dash", width: 1.2, hover: false }));
          if (margin < 1) {
            data.push(line([0, tEnd], [s * lim * margin, s * lim * margin], COLORS.limit,
                           { refs, dash: "dot", width: 1, hover: false }));
          }
        }
      }
      const pa = joined(drive.position[axis], tail ? tail.position[axis] : null);
      data.push(line(tt, toDisplay(pa, axis, "position", units), COLORS.a, { name: "set A", refs, width: 1.5 }));
      if (drive.compare?.position) {
        const pb = ctail ? joined(drive.compare.position[axis], ctail.position[axis]) : drive.compare.position[axis];
        data.push(line(ctail ? tt : t, toDisplay(pb, axis, "position", units), COLORS.b,
                       { name: "set B", refs, width: 1.5, dash: "dash" }));
      }
    }
    const layout = gridLayout((a) => `cab ${a}  [${label(a, "position", units)}]`, { tmax: tEnd, cursor: this.cursor });
    if (tail) tailBands(layout, tRun, tEnd, tail.duration_s);
    this.tail = tail ? { start: tRun, end: tEnd } : null;
    return this.draw(data, layout);
  }
}
