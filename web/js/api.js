// The service's REST API. The token comes from the page (<meta name="vlmpc-token">, injected
// by the server for loopback clients) or from the operator (kept in sessionStorage); it is only
// ever sent in the Authorization header, never in a URL.

const STORAGE_KEY = "vlmpc-token";

export function getToken() {
  const meta = document.querySelector('meta[name="vlmpc-token"]');
  if (meta && meta.content) return meta.content;
  try {
    return sessionStorage.getItem(STORAGE_KEY) || "";
  } catch {
    return "";
  }
}

export function setToken(token) {
  const meta = document.querySelector('meta[name="vlmpc-token"]');
  if (meta) meta.remove();
  try {
    if (token) sessionStorage.setItem(STORAGE_KEY, token);
    else sessionStorage.removeItem(STORAGE_KEY);
  } catch {
    /* storage may be off; the token then lasts until reload */
  }
}

/** An API error: HTTP status, a readable message and, for 422, messages per request field. */
export class ApiError extends Error {
  constructor(status, message, fields = {}) {
    super(message);
    this.status = status;
    this.fields = fields;
  }
}

function describe(status, body) {
  const fields = {};
  let message = `HTTP ${status}`;
  const detail = body && body.detail;
  if (typeof detail === "string") message = detail;
  else if (Array.isArray(detail)) {
    const parts = [];
    for (const item of detail) {
      const loc = Array.isArray(item.loc) ? item.loc : [];
      const field = loc.length > 1 && (loc[0] === "body" || loc[0] === "query") ? String(loc[1]) : "";
      const msg = item.msg || "invalid";
      if (field) fields[field] = fields[field] ? `${fields[field]}; ${msg}` : msg;
      parts.push(field ? `${field}: ${msg}` : msg);
    }
    message = parts.join("; ") || message;
  }
  return new ApiError(status, message, fields);
}

let onUnauthorized = null;
/** Called (and awaited) on a 401; when it resolves true the request is retried once. */
export function setUnauthorizedHandler(handler) {
  onUnauthorized = handler;
}

export async function api(path, { method = "GET", body, signal, retry = true, timeoutMs = 15000 } = {}) {
  const headers = { Accept: "application/json" };
  const token = getToken();
  if (token) headers.Authorization = `Bearer ${token}`;
  if (body !== undefined) headers["Content-Type"] = "application/json";
  const controller = new AbortController();
  const timer = setTimeout(() => controller.abort(), timeoutMs);
  if (signal) signal.addEventListener("abort", () => controller.abort(), { once: true });
  let response;
  try {
    response = await fetch(path, {
      method, headers, body: body === undefined ? undefined : JSON.stringify(body),
      signal: controller.signal, cache: "no-store",
    });
  } catch (exc) {
    throw new ApiError(0, signal && signal.aborted ? "cancelled" : `service unreachable (${exc.name})`);
  } finally {
    clearTimeout(timer);
  }
  if (response.status === 401 && retry && onUnauthorized && (await onUnauthorized())) {
    return api(path, { method, body, signal, retry: false, timeoutMs });
  }
  const text = await response.text();
  let data = null;
  if (text) {
    try {
      data = JSON.parse(text);
    } catch {
      data = { detail: text.slice(0, 300) };
    }
  }
  if (!response.ok) throw describe(response.status, data);
  return data;
}

/** Stop, e-stop, pause, resume, success: POST /api/episodes/{id}/{command}. */
export function control(id, command, body) {
  return api(`/api/episodes/${encodeURIComponent(id)}/${command}`, { method: "POST", body });
}

let openapi = null;
/** Paths the service offers (from its OpenAPI document), to light up optional views. */
export async function servicePaths() {
  if (!openapi) {
    openapi = api("/openapi.json").then((doc) => Object.keys(doc.paths || {})).catch(() => []);
  }
  return openapi;
}
