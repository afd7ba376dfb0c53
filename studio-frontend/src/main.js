// cosim studio: one Leaflet map (CRS.Simple over the map's image) shared by the editor, the run and replay views.
import L from 'leaflet';
import 'leaflet/dist/leaflet.css';
import '@geoman-io/leaflet-geoman-free';
import '@geoman-io/leaflet-geoman-free/dist/leaflet-geoman.css';
import './style.css';
import { get, fileUrl, toast } from './api.js';
import { MapEditor } from './mapEditor.js';
import { ScenarioEditor } from './scenarioEditor.js';
import { LiveView } from './liveView.js';
import { Replay } from './replay.js';

class Studio {
  constructor() {
    this.map = L.map('map', { crs: L.CRS.Simple, minZoom: -6, maxZoom: 4, zoomSnap: 0.25, doubleClickZoom: false });
    this.map.pm.setGlobalOptions({ snappable: false });
    this.lanesPane = this.map.createPane('lanes');
    this.current = null;
    this.tab = 'map';
    this.editor = new MapEditor(this);
    this.scenario = new ScenarioEditor(this);
    this.live = new LiveView(this);
    this.replay = new Replay(this);
  }
  activeTab(t) { return this.tab === t; }
  async start() {
    document.querySelectorAll('.tab').forEach((b) => b.addEventListener('click', () => this.setTab(b.dataset.tab)));
    this.info = await get('/api/info');
    this.editor.init(this.info);
    await this.scenario.init();
    this.live.init();
    this.replay.init();
    this.fill();
    window.studio = this;   // tests read positions from it (pxToPage); every action goes through real events
  }
  async refresh() { this.info = await get('/api/info'); this.fill(); }
  fill() {
    this.editor.fillList(this.info.maps);
    this.scenario.fillList(this.info.scenarios);
    this.live.fill(this.info);
    this.replay.fill(this.info);
  }
  setTab(t) {
    this.tab = t;
    this.map.pm.disableDraw();
    document.querySelectorAll('.tab').forEach((b) => b.classList.toggle('active', b.dataset.tab === t));
    document.querySelectorAll('[data-panel]').forEach((p) => { p.hidden = p.dataset.panel !== t; });
    if (t !== 'replay') { document.getElementById('map-b').hidden = true; this.map.invalidateSize(); }
    // the live run's drawing on the run tab only, the replayed one on the replay tab only (else both show, stale)
    const show = (painter, on) => { if (painter) { if (on) painter.g.addTo(this.map); else painter.g.remove(); } };
    show(this.live && this.live.painter, t === 'run');
    show(this.replay && this.replay.pa, t === 'replay');
    // the junction hints on the map tab only (elsewhere they would take the clicks meant for the map)
    if (t === 'map') this.editor.junctions.addTo(this.map); else this.editor.junctions.remove();
    if (t === 'run' || t === 'replay') this.refresh();
  }
  showImage(rel, frame) {
    if (this.imageLayer) this.imageLayer.remove();
    this.imageLayer = L.imageOverlay(fileUrl(rel), frame.bounds(), { pmIgnore: true }).addTo(this.map);
    this.imageLayer.bringToBack();
    this.image = new Image();
    this.image.src = fileUrl(rel);
    this.map.fitBounds(frame.bounds());
  }
  drawLanes(group, lanes, frame) {
    for (const l of lanes) {
      L.polyline(l.xy.map((xy) => frame.worldToLL(xy)), { color: '#00a0ff', weight: 1.5, opacity: 0.9, pane: 'lanes', pmIgnore: true, interactive: false }).addTo(group);
    }
  }
  onMapOpened() { this.scenario.onMapOpened(); }
  // page coordinates of an image pixel (for tests that click on the map with the mouse)
  pxToPage(c, r) {
    const p = this.map.latLngToContainerPoint(L.latLng(-r, c));
    const box = this.map.getContainer().getBoundingClientRect();
    return [box.left + p.x, box.top + p.y];
  }
  worldToPage(x, y) { const [c, r] = this.current.frame.toPx([x, y]); return this.pxToPage(c, r); }
}

const studio = new Studio();
studio.start().catch((e) => toast(e.message, 'error'));
