// The one HTML escape of the page: text (set names, file names, server messages) going into
// innerHTML or an attribute value.  null / undefined become "".

const ENTITIES = { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" };

export function escapeHtml(s) {
  return String(s ?? "").replace(/[&<>"']/g, (c) => ENTITIES[c]);
}
