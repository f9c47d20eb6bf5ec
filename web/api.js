// Thin JSON client for the motiontune API.  Relative URLs and same-origin credentials, so
// a token given once as /?token=T (turned into a cookie by the server) just works.

export class ApiError extends Error {
  constructor(status, detail) {
    super(detail);
    this.status = status;
    this.detail = detail;
  }
}

function detailText(body, status) {
  if (!body) return `HTTP ${status}`;
  const d = body.detail ?? body.error ?? body.message;
  if (typeof d === "string") return d;
  if (Array.isArray(d)) {
    // pydantic validation errors: [{loc, msg}, ...]
    return d.map((e) => `${(e.loc || []).filter((x) => x !== "body").join(".")}: ${e.msg}`).join("; ");
  }
  return d ? JSON.stringify(d) : `HTTP ${status}`;
}

export function url(path) {
  return new URL(path.replace(/^\//, ""), document.baseURI).toString();
}

export async function request(path, { method = "GET", json, form, signal } = {}) {
  const opts = { method, credentials: "same-origin", headers: { Accept: "application/json" }, signal };
  if (json !== undefined) {
    opts.headers["Content-Type"] = "application/json";
    opts.body = JSON.stringify(json);
  } else if (form !== undefined) {
    opts.body = form;
  }
  const res = await fetch(url(path), opts);
  const text = await res.text();
  let body = null;
  if (text) {
    try { body = JSON.parse(text); } catch { body = { detail: text.slice(0, 300) }; }
  }
  if (!res.ok) throw new ApiError(res.status, detailText(body, res.status));
  return body;
}

export const get = (path, o) => request(path, { ...o, method: "GET" });
export const post = (path, json, o) => request(path, { ...o, method: "POST", json });
export const put = (path, json, o) => request(path, { ...o, method: "PUT", json });
export const del = (path, o) => request(path, { ...o, method: "DELETE" });
