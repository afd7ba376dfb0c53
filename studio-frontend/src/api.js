// Talking to the studio's server: every state-changing request carries the page's token.
const TOKEN = document.querySelector('meta[name="cosim-token"]').content;

export async function get(path, params = {}) {
  const q = new URLSearchParams(params).toString();
  const r = await fetch(path + (q ? '?' + q : ''));
  const body = await r.json();
  if (!r.ok) throw new Error(body.error || r.statusText);
  return body;
}

export async function post(path, data, params = {}) {
  const q = new URLSearchParams(params).toString();
  const isBytes = data instanceof Blob || data instanceof ArrayBuffer;
  const r = await fetch(path + (q ? '?' + q : ''), {
    method: 'POST',
    headers: { 'X-Cosim-Token': TOKEN, 'Content-Type': isBytes ? 'application/octet-stream' : 'application/json' },
    body: isBytes ? data : JSON.stringify(data),
  });
  const body = await r.json();
  if (!r.ok) throw new Error(body.error || r.statusText);
  return body;
}

export function fileUrl(rel) {
  return '/api/file?' + new URLSearchParams({ path: rel, t: Date.now() }).toString();
}

export function liveSocket(run) {
  const proto = location.protocol === 'https:' ? 'wss:' : 'ws:';
  return new WebSocket(`${proto}//${location.host}/ws/live?` + new URLSearchParams({ run, token: TOKEN }));
}

export function toast(text, kind = 'info') {
  const box = document.getElementById('toasts');
  const el = document.createElement('div');
  el.className = 'toast ' + kind;
  el.textContent = text;
  box.appendChild(el);
  setTimeout(() => el.remove(), 4000);
}

export function setStatus(text) {
  document.getElementById('status').textContent = text;
}
