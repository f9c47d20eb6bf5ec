// Display units: the only place in the front end that converts between SI and ft / deg.
//
// The server sends everything in SI (m, rad, m/s^2, rad/s^2); the page shows the paper's
// units by default (ft/s^2, deg/s^2, ft, deg) with toggles for m and rad.  G is
// dimensionless and the washout frequency Omega is always rad/s (a frequency, not an angle).

export const FT = 0.3048;            // m per ft
export const DEG = Math.PI / 180;    // rad per deg
export const G0 = 9.80665;           // standard gravity, m/s^2

export const AXES = ["surge", "sway", "heave", "roll", "pitch", "yaw"];
export const TRANSLATIONAL = AXES.slice(0, 3);
export const ROTATIONAL = AXES.slice(3);

export const isRotational = (axis) => ROTATIONAL.includes(axis);

/** Default display units (the paper's). */
export const DEFAULT_UNITS = Object.freeze({ length: "ft", angle: "deg" });

/** Factor that turns an SI value of `kind` on `axis` into display units. */
export function factor(axis, kind, units) {
  if (kind !== "accel" && kind !== "position") throw new Error(`unknown kind ${kind}`);
  return isRotational(axis)
    ? (units.angle === "deg" ? 1 / DEG : 1)
    : (units.length === "ft" ? 1 / FT : 1);
}

/** Unit label for an SI quantity of `kind` on `axis`, e.g. "ft/s²", "deg". */
export function label(axis, kind, units) {
  const base = isRotational(axis) ? units.angle : units.length;
  return kind === "accel" ? `${base}/s²` : base;
}

/** A number or an array of numbers from SI to display units. */
export function toDisplay(value, axis, kind, units) {
  const f = factor(axis, kind, units);
  if (Array.isArray(value)) return value.map((v) => (v === null ? null : v * f));
  return value === null || value === undefined ? value : value * f;
}

/** A number from display units back to SI. */
export function toSI(value, axis, kind, units) {
  return value / factor(axis, kind, units);
}

/** Format a number with a sensible number of significant digits for tables. */
export function fmt(v, digits = 3) {
  if (v === null || v === undefined || !Number.isFinite(v)) return "–";
  const a = Math.abs(v);
  if (a !== 0 && (a < 1e-3 || a >= 1e6)) return v.toExponential(digits - 1);
  if (a >= 10 ** digits) return v.toFixed(0);
  return v.toPrecision(digits).replace(/(\.\d*?)0+$/, "$1").replace(/\.$/, "");
}
