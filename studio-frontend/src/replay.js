// Replay a finished run with a slider; a second run side by side on its own map, at the same time.
import L from 'leaflet';
import { get, fileUrl, toast } from './api.js';
import { Frame } from './geo.js';
import { RunPainter, drawZoom, showGauges } from './liveView.js';

const $ = (id) => document.getElementById(id);

function frameAt(run, i) {
  const lg = run.log, v = run.vehicle || {};
  const tick = lg.tick[i];
  const tr = run.traffic[String(tick)] || { vehicles: [], persons: [] };
  return {
    tick, t: lg.time_s[i], pose: [lg.x_m[i], lg.y_m[i], lg.theta_rad[i]], v: lg.v_mps[i],
    est: [lg.est_x_m[i], lg.est_y_m[i]], cov_xy: [[lg.cov_xx[i], 0], [0, lg.cov_yy[i]]],
    energy_J: lg.energy_J[i], energy0_J: lg.energy_J[0], reason: lg.reason[i], zone_max_kmh: v.max_speed_kmh || 20,
    vehicles: tr.vehicles, persons: tr.persons, lights: lightsAt(run, tick),
    car: { wheelbase_m: v.wheelbase_m || 2.2, rear_m: v.rear_overhang_m || 0.566, front_m: v.front_overhang_m || 0.566, width_m: v.width_m || 1.508 },
  };
}

// The lights' colours at a tick: the last change at or before it (the run folder keeps them where they change).
function lightsAt(run, tick) {
  if (!run.lightTicks) run.lightTicks = Object.keys(run.lights || {}).map(Number).sort((a, b) => a - b);
  let shown = {};
  for (const t of run.lightTicks) { if (t > tick) break; shown = run.lights[String(t)]; }
  return shown;
}

function pathAt(run, tick) {
  let p = run.paths[0];
  for (const q of run.paths) if (q.tick <= tick) p = q;
  return p ? p.xy : [];
}

export class Replay {
  constructor(studio) { this.s = studio; this.a = null; this.b = null; this.timer = null; }
  init() {
    $('replay-load').onclick = () => this.load();
    $('replay-slider').oninput = () => this.show(+$('replay-slider').value);
    $('replay-play').onclick = () => this.play();
  }
  fill(info) {
    const opts = info.runs.filter((r) => r.finished).map((r) => `<option value="${r.run}">${r.name}</option>`).join('');
    $('replay-a').innerHTML = opts;
    $('replay-b').innerHTML = '<option value="">(no second run)</option>' + opts;
  }
  async load() {
    try {
      this.a = await get('/api/replay', { run: $('replay-a').value });
      if (this.a.map) await this.s.editor.open(this.a.map);
      this.pa = this.pa || new RunPainter(this.s.map, () => this.s.current.frame);
      this.pa.setZones(this.s.current.zones);
      const bRun = $('replay-b').value;
      this.b = bRun ? await get('/api/replay', { run: bRun }) : null;
      $('map-b').hidden = !this.b;
      this.s.map.invalidateSize();
      this.s.map.fitBounds(this.s.current.frame.bounds());
      if (this.b) await this.openB();
      const n = this.a.log.tick.length;
      $('replay-slider').max = String(n - 1);
      $('replay-slider').value = '0';
      this.show(0);
    } catch (e) { toast(e.message, 'error'); }
  }
  async openB() {
    const info = await get('/api/map', { path: this.b.map });
    const frame = info.drawing ? Frame.ofDrawing(info.drawing) : Frame.ofGrid(info.grid);
    if (!this.mapB) this.mapB = L.map('map-b', { crs: L.CRS.Simple, minZoom: -6, maxZoom: 4, zoomSnap: 0.25 });
    this.mapB.invalidateSize();
    if (this.imgB) this.imgB.remove();
    this.imgB = L.imageOverlay(fileUrl(info.image), frame.bounds()).addTo(this.mapB);
    this.mapB.fitBounds(frame.bounds());
    this.frameB = frame;
    this.pb = this.pb || new RunPainter(this.mapB, () => this.frameB);
    this.pb.setZones(info.zones);
  }
  show(i) {
    const fa = frameAt(this.a, i);
    this.pa.setPath(pathAt(this.a, fa.tick));
    this.pa.draw(fa);
    drawZoom($('zoom'), this.s.image, this.s.current.frame, fa, this.pa.path);
    showGauges(fa);
    let text = `${this.a.run}\nt ${fa.t.toFixed(1)} s  v ${(fa.v * 3.6).toFixed(1)} km/h  ${fa.reason}`;
    if (this.b) {
      const lb = this.b.log;
      let j = lb.time_s.findIndex((t) => t >= fa.t);
      if (j < 0) j = lb.time_s.length - 1;
      const fb = frameAt(this.b, j);
      this.pb.setPath(pathAt(this.b, fb.tick));
      this.pb.draw(fb);
      text += `\n${this.b.run}\nt ${fb.t.toFixed(1)} s  v ${(fb.v * 3.6).toFixed(1)} km/h  ${fb.reason}`;
    }
    const s = this.a.summary;
    text += `\n\nreached goal ${s.reached_goal}, ${s.sim_time_s} s, ${s.distance_driven_m} m, collisions ${s.collisions}`;
    if (this.b) text += `\nB: reached goal ${this.b.summary.reached_goal}, ${this.b.summary.sim_time_s} s, ${this.b.summary.distance_driven_m} m`;
    $('replay-info').textContent = text;
  }
  play() {
    if (this.timer) { clearInterval(this.timer); this.timer = null; $('replay-play').textContent = 'Play'; return; }
    $('replay-play').textContent = 'Stop';
    this.timer = setInterval(() => {
      const sl = $('replay-slider'), i = +sl.value + 1;
      if (i > +sl.max) { this.play(); return; }
      sl.value = String(i); this.show(i);
    }, 100);
  }
}
