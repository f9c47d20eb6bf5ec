// Inline validation for typed number fields: a field that does not hold an allowed value gets a
// red outline and a message under it naming the allowed range and the value that is kept
// (e.g. "−3 is not allowed: G must be between 0.001 and 1 · kept 0.8").  No inline styles:
// the look is in style.css (.invalid, .field-msg).

const nf = (v) => (Number.isInteger(v) ? String(v) : String(Math.round(v * 1e6) / 1e6));

/** The allowed range as words: "between 0 and 20", "≥ 0", "a whole number between 0 and 2147483647". */
export function rangeText({ min = null, max = null, integer = false, unit = "" }) {
  const u = unit ? ` ${unit}` : "";
  const kind = integer ? "a whole number " : "";
  if (min !== null && max !== null) return `${kind}between ${nf(min)} and ${nf(max)}${u}`;
  if (min !== null) return `${kind}≥ ${nf(min)}${u}`;
  if (max !== null) return `${kind}≤ ${nf(max)}${u}`;
  return integer ? "a whole number" : "a number";
}

/** {ok, value, message} for the text typed in `input` against `spec` {min, max, integer, name, unit}. */
export function check(text, spec) {
  const t = String(text).trim();
  const v = Number(t);
  const bad = t === "" || !Number.isFinite(v) || (spec.integer && !Number.isInteger(v)) ||
    (spec.min !== null && spec.min !== undefined && v < spec.min) ||
    (spec.max !== null && spec.max !== undefined && v > spec.max);
  if (!bad) return { ok: true, value: v, message: "" };
  const shown = t === "" ? "An empty value" : `${t.replace("-", "−")}`;
  return { ok: false, value: null, message: `${shown} is not allowed: ${spec.name} must be ${rangeText(spec)}` };
}

function msgEl(input) {
  let m = input.parentElement.querySelector(`.field-msg[data-for="${input.id || input.dataset.key}"]`);
  if (!m) {
    m = document.createElement("span");
    m.className = "field-msg";
    m.setAttribute("role", "alert");
    m.dataset.for = input.id || input.dataset.key || "";
    input.insertAdjacentElement("afterend", m);
  }
  return m;
}

/** Show the message under the field; `kept` (the value still in use) is named after it. */
export function showError(input, message, kept = null) {
  input.classList.add("invalid");
  input.setAttribute("aria-invalid", "true");
  const m = msgEl(input);
  m.textContent = message;
  if (kept !== null && kept !== undefined) {
    input.dataset.kept = String(kept);   // what stays in use: a refresh that keeps it keeps the message
    const k = document.createElement("span");
    k.className = "old";
    k.textContent = ` · kept ${kept}`;
    m.append(k);
  }
  input.title = m.textContent;
}

export function clearError(input) {
  input.classList.remove("invalid");
  input.removeAttribute("aria-invalid");
  delete input.dataset.kept;
  input.parentElement?.querySelector(".field-msg")?.remove();
  input.title = "";
}

export const hasError = (input) => input.classList.contains("invalid");

/**
 * Guard a number input: on change (and Enter) a valid value calls onValid(value) and clears
 * the message; an invalid one shows the message, keeps `kept()` in use and, when the field loses
 * focus, puts the kept value back in the box (the message stays until the next valid entry).
 */
export function guard(input, spec, { kept, onValid }) {
  const commit = () => {
    const r = check(input.value, spec);
    if (r.ok) { clearError(input); onValid?.(r.value); return; }
    showError(input, r.message, kept());
  };
  input.addEventListener("change", commit);
  input.addEventListener("keydown", (e) => { if (e.key === "Enter") { e.preventDefault(); commit(); } });
  input.addEventListener("blur", () => {
    if (hasError(input)) { const k = kept(); if (k !== null && k !== undefined) input.value = String(k); }
  });
  return commit;
}
