// The map editor: open an image or a map, set its scale, draw the drawing format's polygons, save + import.
import L from 'leaflet';
import { get, post, fileUrl, toast, setStatus } from './api.js';
import { Frame, pxToLL, llToPx, CLASS_COLOURS, CODE_COLOURS } from './geo.js';

const $ = (id) => document.getElementById(id);
const HOLE_COLOUR = '#00c0c0';

// Is pixel q inside the ring (crossing number; the import's own rule counts the edge in, this is for picking)?
function insideRing([x, y], ring) {
  let inside = false;
  for (let i = 0, j = ring.length - 1; i < ring.length; j = i++) {
    const [xi, yi] = ring[i], [xj, yj] = ring[j];
    if ((yi > y) !== (yj > y) && x < ((xj - xi) * (y - yi)) / (yj - yi) + xi) inside = !inside;
  }
  return inside;
}

export class MapEditor {
  constructor(studio) {
    this.s = studio;
    this.map = studio.map;
    this.layers = L.featureGroup().addTo(this.map);   // the drawing's polygons
    this.junctions = L.layerGroup().addTo(this.map);  // the drawing's junction hints (markers)
    this.pick = null;                                   // 'hole-delete' | 'junction-add' | 'junction-delete'
    this.drawingHole = false;                           // the polygon being drawn is a road's hole
    this.overlay = L.layerGroup().addTo(this.map);    // lanes, zones of a map without a drawing
    this.scalePick = null;                              // {mode, points: []} while picking scale points
    this.history = [];
    this.drawing = null;
    this.classes = [];
  }

  init(info) {
    this.classes = info.polygon_classes;
    $('poly-class').innerHTML = this.classes.map((c) => `<option>${c}</option>`).join('');
    $('map-open').onclick = () => this.open($('map-list').value);
    $('new-image').onchange = (e) => this.newImage(e.target.files[0]);
    $('draw').onclick = () => this.startDraw();
    $('draw-hole').onclick = () => this.startDraw(true);
    $('delete-hole').onclick = () => this.startPick('hole-delete', 'click inside the hole to delete');
    $('add-junction').onclick = () => this.startPick('junction-add', 'click where the junction is');
    $('delete-junction').onclick = () => this.startPick('junction-delete', 'click the junction to delete');
    $('edit').onclick = () => { this.map.pm.toggleGlobalEditMode(); };
    $('delete').onclick = () => { this.map.pm.toggleGlobalRemovalMode(); };
    $('undo').onclick = () => this.undo();
    $('map-save').onclick = () => this.save();
    $('scale-dist').onclick = () => this.pickScale('distance');
    $('scale-geo').onclick = () => this.pickScale('latlon');
    $('scale-apply').onclick = () => this.applyMpp(parseFloat($('mpp').value));
    this.map.on('pm:create', (e) => {
      if (!this.s.activeTab('map')) return;
      if (this.drawingHole) { this.drawingHole = false; this.addHole(e.layer); return; }
      const cls = $('poly-class').value;
      this.adopt(e.layer, { cls, id: this.newId(cls), limit_kmh: cls === 'speed_limits' ? parseFloat($('limit-kmh').value) || 10 : undefined });
      this.changed();
    });
    // Geoman takes the layer off the map only: the drawing is what this.layers holds
    this.map.on('pm:remove', (e) => { if (e.layer.cosim) { this.layers.removeLayer(e.layer); this.changed(); } });
    this.map.on('click', (e) => this.onClick(e));
  }

  fillList(maps) {
    $('map-list').innerHTML = maps.map((m) => `<option value="${m.path}">${m.name}${m.net ? ' (net)' : ''}${m.drawing ? ' (drawing)' : ''}</option>`).join('');
  }

  // -- opening ------------------------------------------------------------
  async open(path) {
    const info = await get('/api/map', { path });
    this.layers.clearLayers(); this.junctions.clearLayers(); this.overlay.clearLayers(); this.history = [];
    this.path = info.path;
    if (info.drawing) {
      this.drawing = info.drawing;
      this.frame = Frame.ofDrawing(this.drawing);
    } else {
      this.drawing = null;
      this.frame = Frame.ofGrid(info.grid);
    }
    this.s.showImage(info.image, this.frame);
    this.s.current = { path: info.path, name: info.name, frame: this.frame, zones: info.zones, net: info.net };
    if (this.drawing) this.loadPolygons(this.drawing);
    else this.drawZones(info.zones);
    if (info.net) {
      const { lanes } = await get('/api/lanes', { path });
      this.s.drawLanes(this.overlay, lanes, this.frame);
    }
    this.showScale();
    setStatus(`map ${info.name}${info.net ? ' (with a SUMO net)' : ''}`);
    this.snapshot();
    this.s.onMapOpened();
  }

  async newImage(file) {
    const name = $('new-name').value.trim();
    if (!name) { toast('give the new map a name first', 'error'); return; }
    try {
      const r = await post('/api/image', await file.arrayBuffer(), { name });
      this.layers.clearLayers(); this.junctions.clearLayers(); this.overlay.clearLayers(); this.history = [];
      this.path = r.path;
      this.drawing = { format: 'gnc-cosim-drawing', format_version: 1, name, image: r.image.split('/').pop(),
        size_px: { width: r.width, height: r.height }, scale: { metres_per_pixel: 0.1 } };
      this.frame = Frame.ofDrawing(this.drawing);
      this.s.showImage(r.image, this.frame);
      this.s.current = { path: r.path, name, frame: this.frame, zones: [], net: null };
      this.showScale();
      this.snapshot();
      setStatus(`new map ${name}: ${r.width} x ${r.height} px; set its scale, draw its roads`);
    } catch (e) { toast(e.message, 'error'); }
  }

  loadPolygons(d) {
    for (const cls of this.classes) {
      for (const p of d[cls] || []) {
        const layer = L.polygon([p.polygon.map(pxToLL), ...(p.holes || []).map((h) => h.map(pxToLL))]);
        const { id, polygon, holes, limit_kmh, ...extra } = p;
        this.adopt(layer, { cls, id, limit_kmh, extra });
        layer.addTo(this.layers);
      }
    }
    for (const j of d.junctions || []) this.addJunction(j);
    this.checkMarks();
  }

  drawZones(zones) {
    for (const z of zones) {
      if (!z.polygon_xy_m) continue;
      L.polygon(z.polygon_xy_m.map((xy) => this.frame.worldToLL(xy)), { color: CODE_COLOURS[z.code] || '#888', weight: 1, fillOpacity: 0.3, pmIgnore: true })
        .bindTooltip(z.name).addTo(this.overlay);
    }
  }

  // -- polygons -----------------------------------------------------------
  adopt(layer, meta) {
    layer.cosim = { extra: {}, ...meta };
    const colour = CLASS_COLOURS[meta.cls] || '#333';
    layer.setStyle({ color: colour, fillColor: colour, weight: 2, fillOpacity: meta.cls === 'roads' ? 0.45 : 0.6 });
    layer.bindTooltip(`${meta.cls}: ${meta.id}${meta.limit_kmh ? ' ' + meta.limit_kmh + ' km/h' : ''}`);
    layer.on('pm:edit', () => this.changed());
    if (!this.layers.hasLayer(layer)) layer.addTo(this.layers);
  }

  newId(cls) {
    const used = new Set(this.layers.getLayers().map((l) => l.cosim && l.cosim.id));
    const stem = { roads: 'road', crosswalks: 'cw', traffic_lights: 'light', stop_signs: 'stop', speed_limits: 'zone', gps_breakups: 'breakup', buildings: 'building' }[cls] || cls;
    let i = 1;
    while (used.has(`${stem}_${i}`)) i++;
    return `${stem}_${i}`;
  }

  startDraw(hole = false) {
    if (!this.drawing) { toast('open an image (new map) or a drawn map first', 'error'); return; }
    this.drawingHole = hole; this.pick = null;
    const colour = hole ? HOLE_COLOUR : CLASS_COLOURS[$('poly-class').value];
    if (hole) setStatus('draw the hole inside a road polygon');
    this.map.pm.enableDraw('Polygon', { snappable: false, templineStyle: { color: colour }, hintlineStyle: { color: colour, dashArray: '5 5' }, pathOptions: { color: colour } });
  }

  currentDrawing() {
    const d = { ...this.drawing };
    for (const cls of this.classes) d[cls] = [];
    for (const layer of this.layers.getLayers()) {
      const m = layer.cosim;
      if (!m) continue;
      const rings = layer.getLatLngs();
      const entry = { id: m.id, ...m.extra };
      if (m.limit_kmh !== undefined && m.limit_kmh !== null) entry.limit_kmh = m.limit_kmh;
      entry.polygon = rings[0].map(llToPx);
      if (rings.length > 1) entry.holes = rings.slice(1).map((r) => r.map(llToPx));
      d[m.cls].push(entry);
    }
    for (const cls of this.classes) if (!d[cls].length && !(this.drawing[cls] || []).length) delete d[cls];
    d.junctions = this.junctions.getLayers().map((m) => ({ id: m.cosim.id, px: llToPx(m.getLatLng()), ...m.cosim.extra }));
    if (!d.junctions.length && !(this.drawing.junctions || []).length) delete d.junctions;
    return d;
  }

  snapshot() { if (this.drawing) this.history.push(JSON.stringify(this.currentDrawing())); }

  changed() { this.snapshot(); this.checkMarks(); }

  undo() {
    if (this.history.length < 2) { toast('nothing to undo'); return; }
    this.history.pop();
    const d = JSON.parse(this.history[this.history.length - 1]);
    this.layers.clearLayers(); this.junctions.clearLayers();
    this.drawing = { ...this.drawing, scale: d.scale };
    this.loadPolygons(d);
  }

  // A mark that covers no road pixel is an error of the format: flagged as it is drawn.
  async checkMarks() {
    if (!this.drawing) return;
    const d = this.currentDrawing();
    let res;
    try { res = await post('/api/marks/check', { drawing: d }); } catch (e) { $('mark-flags').innerHTML = `<li class="error">${e.message}</li>`; return; }
    const bad = [];
    for (const layer of this.layers.getLayers()) {
      const m = layer.cosim;
      if (!m || m.cls === 'roads' || m.cls === 'buildings') continue;
      const ok = res.covers_road[m.id];
      layer.setStyle({ dashArray: ok ? null : '6 4', color: ok ? CLASS_COLOURS[m.cls] : '#ff0000' });
      if (!ok) bad.push(m.id);
    }
    $('mark-flags').innerHTML = bad.map((id) => `<li class="error mark-off-road">${id} lies outside every road</li>`).join('');
    if (bad.length) toast(`${bad[bad.length - 1]} lies outside every road`, 'error');
  }

  // -- holes and junction hints --------------------------------------------
  // A hole is one more ring of the road polygon that holds all its vertices (the format: roads only).
  addHole(drawn) {
    const ring = drawn.getLatLngs()[0];
    drawn.remove();
    const pts = ring.map(llToPx);
    const road = this.layers.getLayers().find((l) => l.cosim && l.cosim.cls === 'roads'
      && pts.every((q) => insideRing(q, l.getLatLngs()[0].map(llToPx)) && !l.getLatLngs().slice(1).some((h) => insideRing(q, h.map(llToPx)))));
    if (!road) { toast('a hole must lie inside one road polygon (and outside its other holes)', 'error'); return; }
    road.setLatLngs([...road.getLatLngs(), ring]);
    if (road.pm && road.pm.enabled()) { road.pm.disable(); road.pm.enable(); }   // Geoman's vertex handles for the new ring
    setStatus(`${road.cosim.id}: hole ${road.getLatLngs().length - 1} drawn`);
    this.changed();
  }

  startPick(mode, text) {
    if (!this.drawing) { toast('open an image (new map) or a drawn map first', 'error'); return; }
    this.map.pm.disableDraw(); this.scalePick = null;
    this.pick = mode;
    setStatus(text);
  }

  onPick(ll) {
    const mode = this.pick, q = llToPx(ll);
    this.pick = null;
    if (mode === 'junction-add') {
      const typed = $('junction-id').value.trim();
      const used = new Set(this.junctions.getLayers().map((m) => m.cosim.id));
      if (typed && used.has(typed)) { toast(`junction ${typed} exists: give another id`, 'error'); return; }
      let id = typed, i = 1;
      while (!id || used.has(id)) id = `J_${i++}`;
      this.addJunction({ id, px: q });
      $('junction-id').value = '';
      setStatus(`junction ${id} at [${q}]`);
      this.changed();
    } else if (mode === 'hole-delete') {
      for (const road of this.layers.getLayers().filter((l) => l.cosim && l.cosim.cls === 'roads')) {
        const rings = road.getLatLngs();
        const k = rings.findIndex((h, i) => i > 0 && insideRing(q, h.map(llToPx)));
        if (k > 0) {
          road.setLatLngs(rings.filter((_, i) => i !== k));
          setStatus(`${road.cosim.id}: hole ${k} deleted`);
          this.changed();
          return;
        }
      }
      toast('no hole there: click inside the hole', 'error');
    } else if (mode === 'junction-delete') {
      toast('click on a junction marker to delete it', 'error');
    }
  }

  // A junction hint: a draggable marker (not Geoman's: its own drag, and a click in delete mode removes it).
  addJunction(j) {
    const { id, px, ...extra } = j;
    const icon = L.divIcon({ className: 'junction-hint', iconSize: [14, 14], html: `<span>${id}</span>` });
    const m = L.marker(pxToLL(px), { icon, draggable: true, pmIgnore: true, title: `junction ${id}` });
    m.cosim = { id, extra };
    m.on('dragend', () => this.changed());
    m.on('click', () => {
      if (this.pick !== 'junction-delete') return;
      this.pick = null;
      this.junctions.removeLayer(m);
      setStatus(`junction ${id} deleted`);
      this.changed();
    });
    m.addTo(this.junctions);
    return m;
  }

  // -- scale --------------------------------------------------------------
  pickScale(mode) {
    if (!this.drawing) { toast('open an image first', 'error'); return; }
    this.scalePick = { mode, points: [] };
    this.scaleMarks && this.scaleMarks.remove();
    this.scaleMarks = L.layerGroup().addTo(this.map);
    setStatus('click the two scale points on the map');
  }

  onClick(e) {
    if (!this.s.activeTab('map')) return;
    if (this.pick) { this.onPick(e.latlng); return; }
    if (!this.scalePick) return;
    const p = llToPx(e.latlng).map(Math.round);   // a scale point is a pixel centre
    this.scalePick.points.push(p);
    L.circleMarker(e.latlng, { radius: 5, color: '#ff00ff' }).addTo(this.scaleMarks);
    if (this.scalePick.points.length < 2) return;
    const [a, b] = this.scalePick.points;
    const mode = this.scalePick.mode;
    this.scalePick = null;
    setTimeout(() => this.scaleMarks && this.scaleMarks.remove(), 1500);
    const px = Math.hypot(b[0] - a[0], b[1] - a[1]);
    if (mode === 'distance') {
      const dist = parseFloat($('scale-distance').value);
      if (!(dist > 0)) { toast('type the distance between the two points (m), then pick them again', 'error'); return; }
      this.applyMpp(dist / px);
    } else {
      const v = ['lat1', 'lon1', 'lat2', 'lon2'].map((id) => parseFloat($(id).value));
      if (v.some((x) => !Number.isFinite(x))) { toast('type both points\' lat/lon, then pick them again', 'error'); return; }
      this.drawing.scale = { two_points: [{ px: a, lat_deg: v[0], lon_deg: v[1] }, { px: b, lat_deg: v[2], lon_deg: v[3] }] };
      this.frame = Frame.ofDrawing(this.drawing);
      this.s.current.frame = this.frame;
      this.changed();
      this.showScale();
    }
  }

  applyMpp(mpp) {
    if (!(mpp > 0)) { toast('the scale must be a positive number of metres per pixel', 'error'); return; }
    this.drawing.scale = { metres_per_pixel: Math.round(mpp * 1e6) / 1e6 };
    this.frame = Frame.ofDrawing(this.drawing);
    this.s.current.frame = this.frame;
    this.changed();
    this.showScale();
  }

  showScale() {
    const sc = this.drawing ? this.drawing.scale : null;
    let text = `${this.frame.r} m per pixel (grid)`;
    if (sc && sc.metres_per_pixel) text = `${sc.metres_per_pixel} m per pixel`;
    else if (sc && sc.two_points) text = `two points with lat/lon: ${this.frame.r.toFixed(4)} m per pixel`;
    $('scale-now').textContent = text;
    setStatus(`scale: ${text}`);
  }

  // -- save -----------------------------------------------------------------
  async save() {
    if (!this.drawing) { toast('nothing drawn: open an image first', 'error'); return; }
    $('lint').textContent = 'saving and importing ...';
    try {
      const r = await post('/api/map/save', { path: this.path, drawing: this.currentDrawing() });
      $('lint').textContent = r.lines.join('\n');
      toast('saved and imported');
      await this.s.refresh();
      await this.open(this.path);
    } catch (e) {
      $('lint').textContent = e.message;
      toast('save failed', 'error');
    }
  }
}
