// Cab travel time histories per axis (the paper's Fig. 13) with the +/- position limits.

import { AXES, label, toDisplay } from "./units.js";
import { COLORS, TimeGrid, axisRefs, gridLayout, line } from "./plots.js";

export class TravelPlots extends TimeGrid {
  render(drive, units) {
    const t = drive.time;
    const t0 = t[0], t1 = t[t.length - 1];
    const data = [];
    for (const axis of AXES) {
      const refs = axisRefs(axis);
      const lim = toDisplay(drive.limits?.[axis] ?? null, axis, "position", units);
      if (lim !== null && lim !== undefined) {
        for (const s of [1, -1]) {
          data.push(line([t0, t1], [s * lim, s * lim], COLORS.limit, { refs, dash: "dash", width: 1.2, hover: false }));
        }
      }
      data.push(line(t, toDisplay(drive.position[axis], axis, "position", units), COLORS.a,
                     { name: "set A", refs, width: 1.5 }));
      if (drive.compare?.position) {
        data.push(line(t, toDisplay(drive.compare.position[axis], axis, "position", units), COLORS.b,
                       { name: "set B", refs, width: 1.5, dash: "dash" }));
      }
    }
    const layout = gridLayout((a) => `cab ${a}  [${label(a, "position", units)}]`, { tmax: t1, cursor: this.cursor });
    return this.draw(data, layout);
  }
}
