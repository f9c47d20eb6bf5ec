// Six acceleration overlays (desired black, set A blue, set B red dashed; heave as A+g),
// one figure with a linked time axis, plus a time cursor.  Click a plot to move the cursor.

import { AXES, label, toDisplay } from "./units.js";
import { COLORS, TimeGrid, axisRefs, gridLayout, line } from "./plots.js";

const TITLE = { surge: "A<sub>surge</sub>", sway: "A<sub>sway</sub>", heave: "A<sub>heave</sub> + g",
                roll: "A<sub>roll</sub>", pitch: "A<sub>pitch</sub>", yaw: "A<sub>yaw</sub>" };

export class Overlays extends TimeGrid {
  render(drive, units) {
    const t = drive.time;
    const data = [];
    for (const axis of AXES) {
      const refs = axisRefs(axis);
      data.push(line(t, toDisplay(drive.desired[axis], axis, "accel", units), COLORS.desired,
                     { name: "desired", refs, width: 1.3 }));
      data.push(line(t, toDisplay(drive.produced[axis], axis, "accel", units), COLORS.a,
                     { name: "set A", refs, width: 1.5 }));
      if (drive.compare) {
        data.push(line(t, toDisplay(drive.compare.produced[axis], axis, "accel", units), COLORS.b,
                       { name: "set B", refs, width: 1.5, dash: "dash" }));
      }
    }
    const layout = gridLayout((a) => `${TITLE[a]}  [${label(a, "accel", units)}]`,
                              { tmax: t[t.length - 1], cursor: this.cursor });
    return this.draw(data, layout);
  }
}
