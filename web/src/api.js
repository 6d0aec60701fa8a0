// The twin's HTTP API as the page uses it: JSON requests with the bearer token of the login
// field (kept in sessionStorage only), and errors as the API's problem+json documents.

// sessionStorage key of the token.
const tokenKey = 'isac-api-token';

// The token the user gave this tab ('' = none).
export function token() {
  return sessionStorage.getItem(tokenKey) || '';
}

// Keeps `value` as the token for this tab only ('' forgets it).
export function setToken(value) {
  if (value) sessionStorage.setItem(tokenKey, value);
  else sessionStorage.removeItem(tokenKey);
}

// Headers of every request (the token when there is one).
export function authHeaders(extra = {}) {
  const t = token();
  return t ? { ...extra, Authorization: `Bearer ${t}` } : { ...extra };
}

// An API answer that is not 2xx: its status and problem document (title, detail, field, ...).
export class ApiError extends Error {
  constructor(status, problem) {
    super(problem.detail || problem.title || `HTTP ${status}`);
    this.status = status;
    this.problem = problem;
  }
}

// `method path` with JSON `body`; resolves to { status, json, text } or rejects with ApiError
// (a network failure is an ApiError with status 0).
export async function request(method, path, body) {
  const init = { method, headers: authHeaders(body === undefined ? {} : { 'Content-Type': 'application/json' }) };
  if (body !== undefined) init.body = JSON.stringify(body);
  let res;
  try {
    res = await fetch(path, init);
  } catch (e) {
    throw new ApiError(0, { title: 'network error', detail: `${method} ${path}: ${e.message}` });
  }
  const text = await res.text();
  let json = null;
  try {
    json = text ? JSON.parse(text) : null;
  } catch {
    json = null;
  }
  if (!res.ok) throw new ApiError(res.status, json && typeof json === 'object' ? json : { detail: text });
  return { status: res.status, json, text };
}

// GET `path` as JSON.
export async function get(path) {
  return (await request('GET', path)).json;
}

// A 64-bit id of `key` from the raw JSON text (JSON.parse would round it above 2^53).
export function exactId(text, key) {
  const m = new RegExp(`"${key}"\\s*:\\s*(\\d+)`).exec(text);
  return m ? m[1] : null;
}
