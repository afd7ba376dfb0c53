// The scenario editor: checkpoints (snapped to lanes) with heading arrows, scripted pedestrians, kidnaps,
// GPS breakups and wet spells on the map; the rest in a form generated from the scenario schema.
import L from 'leaflet';
import { get, post, toast, setStatus } from './api.js';
import { speedColour } from './geo.js';

const $ = (id) => document.getElementById(id);
const ARROW_M = 5;
const deg = (r) => (r * 180) / Math.PI;
const rad = (d) => (d * Math.PI) / 180;

export class ScenarioEditor {
  constructor(studio) {
    this.s = studio;
    this.map = studio.map;
    this.layer = L.layerGroup().addTo(this.map);
    this.planLayer = L.layerGroup().addTo(this.map);
    this.clicks = Promise.resolve();
    this.route = { checkpoints: [], start_heading_deg: 0, end_heading_deg: 0 };
    this.events = { pedestrians: [], kidnap: [], gps_breakup_zones: [], wet_road: [] };
    this.values = {};   // form field name -> value the user set
    this.sections = [];
  }

  async init() {
    const { sections } = await get('/api/schema');
    this.sections = sections;
    this.renderForm();
    $('plan').onclick = () => this.plan();
    $('scenario-save').onclick = () => this.save();
    $('scenario-open').onclick = () => this.open($('scenario-list').value);
    $('add-wet').onclick = () => { this.events.wet_road.push({ start_time_s: 0, end_time_s: 30, mu: 0.5 }); this.redraw(); };
    $('clear-route').onclick = () => { this.route.checkpoints = []; this.redraw(); };
    this.map.on('click', (e) => this.onClick(e));
    this.map.on('pm:create', (e) => {
      if (!this.s.activeTab('scenario')) return;
      const ring = e.layer.getLatLngs()[0].map((ll) => this.w(ll));
      e.layer.remove();
      this.events.gps_breakup_zones.push(ring);
      this.redraw();
    });
    document.querySelectorAll('input[name="tool"]').forEach((r) => r.addEventListener('change', () => {
      if (this.tool() === 'breakup' && this.s.activeTab('scenario')) this.map.pm.enableDraw('Polygon', { snappable: false });
    }));
  }

  tool() { return document.querySelector('input[name="tool"]:checked').value; }
  w(ll) { const [x, y] = this.s.current.frame.llToWorld(ll); return [Math.round(x * 1000) / 1000, Math.round(y * 1000) / 1000]; }
  ll(xy) { return this.s.current.frame.worldToLL(xy); }

  fillList(list) { $('scenario-list').innerHTML = list.map((p) => `<option>${p}</option>`).join(''); }

  // -- the form -------------------------------------------------------------
  renderForm() {
    const field = (f) => {
      if (f.on_map) return '';
      if (f.kind === 'section') return section(f);
      const def = f.default === null ? 'none' : JSON.stringify(f.default);
      let input;
      if (f.kind === 'choice') {
        input = `<select data-field="${f.name}"><option value="">default (${def})</option>${f.choices.map((c) => `<option>${c}</option>`).join('')}</select>`;
      } else if (f.kind === 'boolean') {
        input = `<select data-field="${f.name}"><option value="">default (${def})</option><option>true</option><option>false</option></select>`;
      } else {
        input = `<input data-field="${f.name}" placeholder="${def.replace(/"/g, '&quot;')}">`;
      }
      return `<label class="field">${f.name.split('.').pop()} <small>default ${def.replace(/</g, '&lt;')}</small>${input}<span class="error" data-error="${f.name}"></span></label>`;
    };
    const section = (sec) => `<details><summary>${sec.name} <small>${sec.doc}</small></summary>${sec.fields.map(field).join('')}</details>`;
    const top = this.sections.filter((f) => f.kind !== 'section' && !['name', 'map'].includes(f.name));
    $('form').innerHTML = top.map(field).join('') + this.sections.filter((f) => f.kind === 'section').map(section).join('');
    $('form').querySelectorAll('[data-field]').forEach((el) => el.addEventListener('change', () => this.formChanged(el)));
  }

  kindOf(name, fields = this.sections) {
    for (const f of fields) {
      if (f.name === name) return f;
      const g = f.fields && this.kindOf(name, f.fields);
      if (g) return g;
    }
    return null;
  }

  formChanged(el) {
    const name = el.dataset.field, f = this.kindOf(name), raw = el.value.trim();
    if (raw === '') { delete this.values[name]; this.validate(); return; }
    let v = raw;
    if (f.kind === 'number' || f.kind === 'integer') v = (f.also && f.also.includes(raw)) ? raw : Number(raw);
    else if (f.kind === 'boolean') v = raw === 'true';
    else if (f.kind === 'choice') v = f.choices.find((c) => String(c) === raw);
    else if (f.kind === 'json') { try { v = JSON.parse(raw); } catch { v = raw; } }
    if (Number.isNaN(v)) v = raw; // the server's validation names it
    this.values[name] = v;
    this.validate();
  }

  data() {
    const d = { name: $('scenario-name').value.trim() || 'scenario', map: this.mapRef };
    for (const [name, v] of Object.entries(this.values)) {
      const parts = name.split('.');
      let o = d;
      for (const p of parts.slice(0, -1)) o = o[p] = o[p] || {};
      o[parts[parts.length - 1]] = v;
    }
    d.route = { ...(d.route || {}), ...this.route };
    d.events = { ...(d.events || {}) };
    for (const [k, v] of Object.entries(this.events)) if (v.length) d.events[k] = v;
    return d;
  }

  async validate() {
    const r = await post('/api/scenario/validate', { data: this.data(), where: `scenarios/${$('scenario-name').value.trim() || 'scenario'}.toml` });
    document.querySelectorAll('[data-error]').forEach((el) => { el.textContent = r.fields[el.dataset.error] || ''; });
    $('scenario-errors').textContent = r.text;
    return r.ok;
  }

  async onMapOpened() {
    const { map } = await get('/api/scenario/mapref', { path: this.s.current.path });
    this.mapRef = map;
    this.redraw();
  }

  async open(path) {
    try {
      const { data } = await get('/api/scenario', { path });
      $('scenario-name').value = data.name || path.split('/').pop().replace('.toml', '');
      const mapPath = (this.s.info.maps.find((m) => m.name === String(data.map).split('/').pop()) || {}).path;
      if (mapPath) await this.s.editor.open(mapPath);
      this.mapRef = data.map;
      this.route = { checkpoints: [], start_heading_deg: 0, end_heading_deg: 0, ...(data.route || {}) };
      const ev = data.events || {};
      this.events = { pedestrians: ev.pedestrians || [], kidnap: ev.kidnap || [], gps_breakup_zones: ev.gps_breakup_zones || [], wet_road: ev.wet_road || [] };
      this.values = {};
      const walk = (o, prefix) => {
        for (const [k, v] of Object.entries(o)) {
          const name = prefix + k;
          if (['name', 'map', 'route', 'events.pedestrians', 'events.kidnap', 'events.gps_breakup_zones', 'events.wet_road'].includes(name)) continue;
          if (v && typeof v === 'object' && !Array.isArray(v)) walk(v, name + '.');
          else this.values[name] = v;
        }
      };
      walk(data, '');
      document.querySelectorAll('[data-field]').forEach((el) => {
        const v = this.values[el.dataset.field];
        el.value = v === undefined ? '' : (typeof v === 'object' ? JSON.stringify(v) : String(v));
      });
      this.redraw();
      this.validate();
    } catch (e) { toast(e.message, 'error'); }
  }

  // -- the map --------------------------------------------------------------
  // clicks are handled one after the other: a checkpoint's snap answer must not overtake the one before
  onClick(e) {
    if (!this.s.activeTab('scenario') || !this.s.current) return;
    this.clicks = (this.clicks || Promise.resolve()).then(() => this.place(e)).catch((err) => toast(err.message, 'error'));
  }

  async place(e) {
    const xy = this.w(e.latlng), t = this.tool();
    if (t === 'checkpoint') {
      const cps = this.route.checkpoints;
      // no heading asked for: the nearest lane gives it (the default 0 deg refused every lane not running east)
      const r = await post('/api/scenario/snap', { data: this.data(), xy, heading_deg: null });
      if (r.error) toast(r.error, 'error');
      cps.push(r.xy);
      if (r.snapped) {
        if (cps.length === 1) this.route.start_heading_deg = r.heading_deg;
        else this.route.end_heading_deg = r.heading_deg;
        setStatus(`checkpoint ${cps.length - 1} snapped to lane ${r.lane} (${r.distance_m} m)`);
      }
    } else if (t === 'pedestrian') {
      this.events.pedestrians.push({ start: xy, heading_deg: 180, start_time_s: 30, duration_s: 5 });
    } else if (t === 'kidnap') {
      this.events.kidnap.push({ time_s: 20, to: xy, heading_deg: 0 });
    } else return;
    this.redraw();
    this.validate();
  }

  arrow(origin, headingDeg, colour, onTurn) {
    const tip = [origin[0] + ARROW_M * Math.cos(rad(headingDeg)), origin[1] + ARROW_M * Math.sin(rad(headingDeg))];
    const line = L.polyline([this.ll(origin), this.ll(tip)], { color: colour, weight: 3 }).addTo(this.layer);
    const handle = L.marker(this.ll(tip), { draggable: true, pmIgnore: true,
      icon: L.divIcon({ className: 'arrow-handle', iconSize: [12, 12] }) }).addTo(this.layer);
    handle.on('drag', (ev) => line.setLatLngs([this.ll(origin), ev.latlng]));
    handle.on('dragend', (ev) => {
      const p = this.w(ev.target.getLatLng());
      onTurn(Math.round(deg(Math.atan2(p[1] - origin[1], p[0] - origin[0])) * 10) / 10);
      this.redraw(); this.validate();
    });
  }

  redraw() {
    this.layer.clearLayers();
    if (!this.s.current) return;
    const cps = this.route.checkpoints;
    cps.forEach((xy, i) => {
      const m = L.marker(this.ll(xy), { draggable: true, pmIgnore: true,
        icon: L.divIcon({ className: 'cp', html: `${i}`, iconSize: [18, 18] }) }).addTo(this.layer);
      m.on('dragend', async (ev) => {
        const r = await post('/api/scenario/snap', { data: this.data(), xy: this.w(ev.target.getLatLng()), heading_deg: null });
        cps[i] = r.xy; this.redraw(); this.validate();
      });
      m.on('contextmenu', () => { cps.splice(i, 1); this.redraw(); });
    });
    if (cps.length) this.arrow(cps[0], this.route.start_heading_deg, '#00a000', (h) => { this.route.start_heading_deg = h; });
    if (cps.length > 1) this.arrow(cps[cps.length - 1], this.route.end_heading_deg, '#d00000', (h) => { this.route.end_heading_deg = h; });
    this.events.pedestrians.forEach((p) => {
      L.circleMarker(this.ll(p.start), { radius: 6, color: '#ff8000' }).bindTooltip('pedestrian').addTo(this.layer);
      this.arrow(p.start, p.heading_deg ?? 180, '#ff8000', (h) => { p.heading_deg = h; });
    });
    this.events.kidnap.forEach((k) => {
      L.circleMarker(this.ll(k.to), { radius: 6, color: '#000' }).bindTooltip(`kidnap at ${k.time_s} s`).addTo(this.layer);
      this.arrow(k.to, k.heading_deg ?? 0, '#000', (h) => { k.heading_deg = h; });
    });
    this.events.gps_breakup_zones.forEach((ring) => L.polygon(ring.map((xy) => this.ll(xy)), { color: '#a040c0', pmIgnore: true }).addTo(this.layer));
    this.renderLists();
  }

  renderLists() {
    const rows = [];
    const num = (list, i, key, v) => `<input class="ev" data-list="${list}" data-i="${i}" data-key="${key}" value="${v ?? ''}" size="5">`;
    $('checkpoints').innerHTML = this.route.checkpoints.length
      ? `checkpoints: ${this.route.checkpoints.map((c, i) => `${i}: (${c[0].toFixed(1)}, ${c[1].toFixed(1)})`).join(', ')}; start ${this.route.start_heading_deg} deg, end ${this.route.end_heading_deg} deg` : 'click the map to place checkpoints';
    this.events.pedestrians.forEach((p, i) => rows.push(`<div>pedestrian ${i}: start ${num('pedestrians', i, 'start_time_s', p.start_time_s)} s, for ${num('pedestrians', i, 'duration_s', p.duration_s)} s, heading ${num('pedestrians', i, 'heading_deg', p.heading_deg)} deg <button data-del="pedestrians" data-i="${i}">x</button></div>`));
    this.events.kidnap.forEach((k, i) => rows.push(`<div>kidnap ${i}: at ${num('kidnap', i, 'time_s', k.time_s)} s, heading ${num('kidnap', i, 'heading_deg', k.heading_deg)} deg <button data-del="kidnap" data-i="${i}">x</button></div>`));
    this.events.wet_road.forEach((w, i) => rows.push(`<div>wet ${i}: from ${num('wet_road', i, 'start_time_s', w.start_time_s)} to ${num('wet_road', i, 'end_time_s', w.end_time_s)} s, mu ${num('wet_road', i, 'mu', w.mu)} <button data-del="wet_road" data-i="${i}">x</button></div>`));
    this.events.gps_breakup_zones.forEach((z, i) => rows.push(`<div>GPS breakup ${i}: ${z.length} corners <button data-del="gps_breakup_zones" data-i="${i}">x</button></div>`));
    $('event-lists').innerHTML = rows.join('');
    $('event-lists').querySelectorAll('input.ev').forEach((el) => el.addEventListener('change', () => {
      const v = el.value.trim();
      this.events[el.dataset.list][+el.dataset.i][el.dataset.key] = v === 'inf' ? 'inf' : Number(v);
      this.redraw(); this.validate();
    }));
    $('event-lists').querySelectorAll('button[data-del]').forEach((b) => b.addEventListener('click', () => {
      this.events[b.dataset.del].splice(+b.dataset.i, 1); this.redraw(); this.validate();
    }));
  }

  // -- plan and save ----------------------------------------------------------
  async plan() {
    $('plan-table').textContent = 'planning ...';
    this.planLayer.clearLayers();
    try {
      const r = await post('/api/scenario/plan', { data: this.data() });
      for (let i = 0; i + 1 < r.xy.length; i++) {
        L.polyline([this.ll(r.xy[i]), this.ll(r.xy[i + 1])], { color: speedColour(r.speed_kmh[i], r.max_speed_kmh), weight: 4, pmIgnore: true, interactive: false }).addTo(this.planLayer);
      }
      $('plan-table').textContent = r.table + (r.warnings.length ? '\nwarnings:\n' + r.warnings.join('\n') : '');
      this.lastPlan = r;
      setStatus(`planned: ${r.figures.distance_m.toFixed(1)} m in ${r.figures.predicted_duration_s.toFixed(1)} s (${r.mode})`);
    } catch (e) { $('plan-table').textContent = e.message; toast('no plan', 'error'); }
  }

  async save() {
    const name = $('scenario-name').value.trim();
    if (!name) { toast('give the scenario a name', 'error'); return; }
    if (!(await this.validate())) { toast('the scenario has errors: see the form', 'error'); return; }
    try {
      const r = await post('/api/scenario/save', { name, data: this.data() });
      toast(`saved ${r.path}`);
      setStatus(`saved ${r.path}`);
      await this.s.refresh();
      $('run-scenario').value = r.path;
    } catch (e) { $('scenario-errors').textContent = e.message; }
  }
}
