// The run view (live over the WebSocket, or a replayed tick): car, estimate + covariance, path, traffic,
// lights, a +-7 m zoom on the car, speed against the zone maximum, energy, control reason, events.
import L from 'leaflet';
import { liveSocket, post, get, toast, setStatus } from './api.js';
import { carCorners, ellipse, LIGHT_COLOURS } from './geo.js';

const $ = (id) => document.getElementById(id);
const ZOOM_HALF_M = 7;
const ARRIVALS_KEPT = 5000;
const LIGHT_OFF = '#808080';   // a light zone SUMO reported no state for
const PANE_LIGHTS = 'run-lights', PANE_RUN = 'run', PANE_LAMPS = 'run-lamps';
const PACE_TEXT = { pause: 'paused', realtime: 'real time', fast: 'fast' };
const EVENT_TEXT = { red_light: 'Red light detected', crosswalk: 'Crosswalk detected', stop_sign: 'Stop sign detected',
  person: 'Person detected', vehicle_ahead: 'Vehicle ahead', gps_lost: 'GPS lost', energy_empty: 'Battery empty' };

// Draws frames on one Leaflet map (the run's own layers).
export class RunPainter {
  constructor(map, getFrame) {
    this.map = map; this.getFrame = getFrame;
    // the run's own panes, above the drawing's polygons (overlay pane, 400): light zones, the run, the lamps
    for (const [name, z] of [[PANE_LIGHTS, 410], [PANE_RUN, 420], [PANE_LAMPS, 430]]) if (!map.getPane(name)) map.createPane(name).style.zIndex = String(z);
    const pane = PANE_RUN;
    this.g = L.layerGroup().addTo(map);
    this.pathLine = L.polyline([], { color: '#f0d000', weight: 3, dashArray: '8 6', interactive: false, pane }).addTo(this.g);
    this.car = L.polygon([], { color: '#0040ff', fillOpacity: 0.7, weight: 1, interactive: false, pane }).addTo(this.g);
    this.cov = L.polygon([], { color: '#ff00ff', fill: false, weight: 1, interactive: false, pane }).addTo(this.g);
    this.est = L.circleMarker([0, 0], { radius: 3, color: '#ff00ff', interactive: false, pane });  // shown with the first frame
    this.others = L.layerGroup().addTo(this.g);
    this.lightLayer = L.layerGroup().addTo(this.g);
    this.lightShapes = {};
    this.path = [];
  }
  // A light zone in its state's colour, opaque (over the drawing's own orange light polygon, a translucent red
  // read as orange), outlined in black, and a lamp (a round marker) at its centre: the state reads at any zoom.
  setZones(zones) {
    this.lightLayer.clearLayers(); this.lightShapes = {};
    const f = this.getFrame();
    for (const z of zones || []) {
      if (z.code !== 3 || !z.polygon_xy_m) continue;
      const ring = z.polygon_xy_m.map((xy) => f.worldToLL(xy));
      const zone = L.polygon(ring, { color: '#000', weight: 2, fillColor: LIGHT_OFF, fillOpacity: 0.85, interactive: false, className: 'light-zone', pane: PANE_LIGHTS });
      const lamp = L.circleMarker(zone.getBounds().getCenter(), { radius: 7, color: '#000', weight: 2, fillColor: LIGHT_OFF, fillOpacity: 1, interactive: false, className: 'light-lamp', pane: PANE_LAMPS });
      zone.addTo(this.lightLayer); lamp.addTo(this.lightLayer);
      this.lightShapes[z.index] = { zone, lamp };
    }
  }
  setPath(xy) { this.path = xy; const f = this.getFrame(); this.pathLine.setLatLngs(xy.map((p) => f.worldToLL(p))); }
  draw(fr) {
    const f = this.getFrame(), ll = (p) => f.worldToLL(p);
    this.car.setLatLngs(carCorners(fr.pose, fr.car).map(ll));
    if (fr.est) {
      this.est.setLatLng(ll(fr.est));
      if (!this.g.hasLayer(this.est)) this.est.addTo(this.g);
      if (fr.cov_xy) this.cov.setLatLngs(ellipse(fr.est, fr.cov_xy, 2).map(ll));
    }
    this.others.clearLayers();
    for (const v of fr.vehicles || []) L.polygon(v.map(ll), { color: '#404040', fillOpacity: 0.7, weight: 1, interactive: false, pane: PANE_RUN }).addTo(this.others);
    for (const p of fr.persons || []) L.circle(ll(p), { radius: 0.4 / f.r, color: '#ff8000', fillOpacity: 0.9, interactive: false, pane: PANE_RUN }).addTo(this.others);
    for (const [idx, { zone, lamp }] of Object.entries(this.lightShapes)) {
      const colour = LIGHT_COLOURS[(fr.lights || {})[idx]] || LIGHT_OFF;
      zone.setStyle({ fillColor: colour }); lamp.setStyle({ fillColor: colour });
    }
  }
}

// The +-7 m window around the car, drawn on a canvas from the map image and the frame.
export function drawZoom(canvas, image, frame, fr, path) {
  const ctx = canvas.getContext('2d'), W = canvas.width, H = canvas.height;
  const k = W / (2 * ZOOM_HALF_M);                         // canvas px per metre
  const [x, y, th] = fr.pose;
  const toC = ([px, py]) => [W / 2 + (px - x) * k, H / 2 - (py - y) * k];
  ctx.fillStyle = '#222'; ctx.fillRect(0, 0, W, H);
  if (image && image.complete && image.naturalWidth) {
    const [c, r] = frame.toPx([x, y]);
    const halfPx = ZOOM_HALF_M / frame.r;
    ctx.imageSmoothingEnabled = false;
    ctx.drawImage(image, c - halfPx, r - halfPx, 2 * halfPx, 2 * halfPx, 0, 0, W, H);
  }
  const poly = (pts, stroke, fill) => {
    ctx.beginPath(); pts.map(toC).forEach(([u, v], i) => (i ? ctx.lineTo(u, v) : ctx.moveTo(u, v))); ctx.closePath();
    if (fill) { ctx.fillStyle = fill; ctx.fill(); }
    ctx.strokeStyle = stroke; ctx.stroke();
  };
  if (path && path.length) {
    ctx.setLineDash([6, 4]); ctx.strokeStyle = '#f0d000'; ctx.lineWidth = 2; ctx.beginPath();
    path.forEach((p, i) => { const [u, v] = toC(p); i ? ctx.lineTo(u, v) : ctx.moveTo(u, v); }); ctx.stroke(); ctx.setLineDash([]);
  }
  for (const v of fr.vehicles || []) poly(v, '#000', 'rgba(60,60,60,0.8)');
  for (const p of fr.persons || []) { const [u, v] = toC(p); ctx.fillStyle = '#ff8000'; ctx.beginPath(); ctx.arc(u, v, 0.4 * k, 0, 7); ctx.fill(); }
  ctx.lineWidth = 1;
  poly(carCorners(fr.pose, fr.car), '#fff', 'rgba(0,64,255,0.8)');
  if (fr.est && fr.cov_xy) poly(ellipse(fr.est, fr.cov_xy, 2), '#ff00ff', null);
  ctx.fillStyle = '#fff'; ctx.font = '11px sans-serif'; ctx.fillText('+-7 m', 6, 14);
}

export function showGauges(fr) {
  const kmh = fr.v * 3.6, zmax = fr.zone_max_kmh || 1;
  $('speed-bar').style.width = `${Math.min(1, kmh / zmax) * 100}%`;
  $('speed-text').textContent = `${kmh.toFixed(1)} / ${zmax.toFixed(0)} km/h`;
  const share = fr.energy0_J ? fr.energy_J / fr.energy0_J : 1;
  $('energy-bar').style.width = `${Math.max(0, Math.min(1, share)) * 100}%`;
  $('energy-text').textContent = `${(share * 100).toFixed(1)} %`;
  $('reason').textContent = fr.reason;
}

export class LiveView {
  constructor(studio) {
    this.s = studio;
    this.painter = new RunPainter(studio.map, () => this.s.current.frame);
    this.ws = null; this.prev = null; this.latest = null; this.pending = false; this.arrivals = [];
  }
  init() {
    $('run-start').onclick = () => this.start();
    $('run-attach').onclick = () => this.attach($('live-list').value);
    // the pace clicked last is also asked of the next run attached to (Pause, then Run: it holds at its first ticks)
    // (#run-pace says what was asked until the run answers with the pace it holds)
    const pace = (mode) => { this.mode = mode; $('run-pace').textContent = `asked: ${PACE_TEXT[mode]}`; this.send({ mode }); };
    $('ctl-pause').onclick = () => pace('pause');
    $('ctl-realtime').onclick = () => pace('realtime');
    $('ctl-fast').onclick = () => pace('fast');
    $('ctl-step').onclick = () => { $('run-pace').textContent = 'asked: one step'; this.send({ step: 1 }); };
  }
  fill(info) {
    $('run-scenario').innerHTML = info.scenarios.map((p) => `<option>${p}</option>`).join('');
    $('live-list').innerHTML = info.runs.filter((r) => r.live).map((r) => `<option value="${r.run}">${r.name}</option>`).join('');
  }
  send(req) { if (this.ws && this.ws.readyState === 1) this.ws.send(JSON.stringify(req)); }
  async start() {
    try {
      const r = await post('/api/runs/start', { scenario: $('run-scenario').value, transport: $('run-transport').value });
      toast(`started ${r.run}`);
      this.attach(r.run);
    } catch (e) { toast(e.message, 'error'); }
  }
  async attach(run) {
    if (!run) { toast('no live run to attach to', 'error'); return; }
    if (this.ws) this.ws.close();
    $('events').innerHTML = ''; this.prev = null; this.run = run; this.arrivals = [];
    $('run-pace').textContent = this.mode ? `asked: ${PACE_TEXT[this.mode]}` : '-';
    $('run-status').textContent = `${run}: waiting for its live bus ...`;
    this.ws = liveSocket(run);
    // one message after the other: 'attached' opens the map (awaits), and must not overwrite the ticks after it
    this.queue = Promise.resolve();
    const ws = this.ws;
    ws.onmessage = (m) => { this.queue = this.queue.then(() => ws === this.ws && this.onMessage(JSON.parse(m.data))).catch((e) => toast(e.message, 'error')); };
    this.ws.onclose = () => { if (!/ended|goal/.test($('run-status').textContent)) $('run-status').textContent += ' (disconnected)'; };
  }
  event(text, kind = 'info') {
    const li = document.createElement('li');
    li.textContent = text; li.className = kind;
    $('events').prepend(li);
    toast(text, kind);
  }
  async onMessage(m) {
    if (m.kind === 'waiting') return;
    if (m.kind === 'attached') {
      if (this.mode) this.send({ mode: this.mode });
      const st = await get('/api/runs/status', { run: this.run });
      if (st.map && (!this.s.current || this.s.current.path !== st.map)) await this.s.editor.open(st.map);
      this.painter.setZones(this.s.current.zones);
      $('run-status').textContent = `${this.run}: live`;
      return;
    }
    if (m.kind === 'error') { $('run-status').textContent = m.error; this.event(m.error, 'error'); return; }
    if (m.kind === 'path') { this.painter.setPath(m.xy); return; }
    if (m.kind === 'pace') { $('run-pace').textContent = `${PACE_TEXT[m.mode] || m.mode} at tick ${m.tick}`; return; }
    if (m.kind === 'end') {
      $('run-status').textContent = `${this.run}: ended, ${m.end_reason}${m.reached_goal ? ' (goal reached)' : ''}`;
      this.event(m.reached_goal ? 'Goal reached' : `Run ended: ${m.end_reason}`, m.reached_goal ? 'info' : 'error');
      return;
    }
    if (m.kind !== 'tick') return;
    // when each tick arrived (page clock, ms): the pace as the browser saw it, for the eye and the tests
    this.arrivals.push([m.tick, performance.now()]);
    if (this.arrivals.length > ARRIVALS_KEPT) this.arrivals.splice(0, this.arrivals.length - ARRIVALS_KEPT);
    this.events(m);
    this.latest = m;
    if (!this.pending) { this.pending = true; requestAnimationFrame(() => this.paint()); }
  }
  events(fr) {
    const p = this.prev;
    for (const [k, text] of Object.entries(EVENT_TEXT)) if (fr.flags[k] && !(p && p.flags[k])) this.event(`${text} (t ${fr.t.toFixed(1)} s)`);
    if (p && Math.abs(fr.zone_max_kmh - p.zone_max_kmh) > 0.01) this.event(`Speed limit = ${fr.zone_max_kmh.toFixed(0)} km/h`);
    if (p && fr.collisions > p.collisions) this.event(`Contact (${fr.contact_kind || 'road_edge'}), ${fr.collisions} so far`, 'error');
    if (fr.event) this.event(`${fr.event} at t ${fr.t.toFixed(1)} s`);
    if (fr.done && !(p && p.done)) $('run-status').textContent = `${this.run}: goal reached at t ${fr.t.toFixed(1)} s`;
    this.prev = fr;
  }
  paint() {
    this.pending = false;
    const fr = this.latest;
    if (!fr || !this.s.current) return;
    this.painter.draw(fr);
    drawZoom($('zoom'), this.s.image, this.s.current.frame, fr, this.painter.path);
    showGauges(fr);
    if (!fr.done) $('run-status').textContent = `${this.run}: t ${fr.t.toFixed(1)} s, tick ${fr.tick}`;
    setStatus(`live: t ${fr.t.toFixed(1)} s`);
  }
}
