// REST v1 of the console backend (README "REST and WebSocket contract v1"). Every call is
// same-origin, so the browser sends the login cookie and the backend checks Origin.

export const API = "/api/v1";

export class ApiError extends Error {
  /** @param {number} status @param {string} message @param {any} detail */
  constructor(status, message, detail) {
    super(message);
    this.status = status;
    this.detail = detail;
  }
}

/** The human sentence in a FastAPI error body (string detail or 422 list). */
export function errorMessage(body, status) {
  const d = body && body.detail !== undefined ? body.detail : body;
  if (typeof d === "string") return d;
  if (Array.isArray(d)) {
    return d.map((e) => {
      const where = Array.isArray(e.loc) ? e.loc.filter((p) => p !== "body").join(".") : "";
      return where ? `${where}: ${e.msg}` : e.msg;
    }).join("; ");
  }
  if (d && typeof d === "object" && d.message) return String(d.message);
  if (status === 401) return "log in to do this";
  if (status === 403) return "your role may not do this";
  return `HTTP ${status}`;
}

/** The fields a 422 names with their messages, e.g. [{path: "boxes.0.x_min_m", msg}]. */
export function errorFields(err) {
  const d = err && err.detail && err.detail.detail;
  if (!Array.isArray(d)) return [];
  return d.map((e) => ({
    path: Array.isArray(e.loc) ? e.loc.filter((p) => p !== "body").join(".") : "",
    msg: String(e.msg || ""),
  }));
}

export async function request(method, path, body) {
  const init = { method, credentials: "same-origin", headers: {} };
  if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  let resp;
  try {
    resp = await fetch(API + path, init);
  } catch (e) {
    throw new ApiError(0, "no connection to the console backend", null);
  }
  const text = await resp.text();
  let data = null;
  if (text) {
    try { data = JSON.parse(text); } catch (e) { data = text; }
  }
  if (!resp.ok) throw new ApiError(resp.status, errorMessage(data, resp.status), data);
  return data;
}

export const get = (path) => request("GET", path);
export const put = (path, body) => request("PUT", path, body);
export const post = (path, body) => request("POST", path, body === undefined ? {} : body);
export const del = (path) => request("DELETE", path);
