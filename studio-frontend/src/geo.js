// Pixel <-> Leaflet (CRS.Simple: lat = -row, lng = col) <-> world metres (the grid's transform).
import L from 'leaflet';

export const pxToLL = ([c, r]) => L.latLng(-r, c);
export const llToPx = (ll) => [Math.round(ll.lng * 10) / 10, Math.round(-ll.lat * 10) / 10];

// Metres per pixel of a two-point scale: haversine distance / pixel distance (cosim.world.georef's rule).
export function twoPointsMpp([a, b]) {
  const R = 6371000, r = (d) => (d * Math.PI) / 180;
  const h = Math.sin(r(b.lat_deg - a.lat_deg) / 2) ** 2
    + Math.cos(r(a.lat_deg)) * Math.cos(r(b.lat_deg)) * Math.sin(r(b.lon_deg - a.lon_deg) / 2) ** 2;
  return (2 * R * Math.asin(Math.sqrt(h))) / Math.hypot(b.px[0] - a.px[0], b.px[1] - a.px[1]);
}

// A map frame: resolution r (m per pixel) and the world position of pixel (0, 0)'s centre.
export class Frame {
  constructor(width, height, resolution, origin) {
    this.width = width; this.height = height; this.r = resolution; this.origin = origin;
  }
  static ofDrawing(d) {
    const sc = d.scale || {};
    const s = sc.metres_per_pixel || (sc.two_points ? twoPointsMpp(sc.two_points) : 0.1);
    return new Frame(d.size_px.width, d.size_px.height, s, [0, (d.size_px.height - 1) * s]);
  }
  static ofGrid(g) { return new Frame(g.width, g.height, g.resolution_m, g.origin_xy_m); }
  toWorld([c, r]) { return [this.origin[0] + c * this.r, this.origin[1] - r * this.r]; }
  toPx([x, y]) { return [(x - this.origin[0]) / this.r, (this.origin[1] - y) / this.r]; }
  worldToLL(xy) { return pxToLL(this.toPx(xy)); }
  llToWorld(ll) { return this.toWorld([ll.lng, -ll.lat]); }
  bounds() { return L.latLngBounds([[-(this.height - 0.5), -0.5], [0.5, this.width - 0.5]]); }
}

// The car's footprint corners (rear axle pose), world metres.
export function carCorners([x, y, th], car) {
  const c = Math.cos(th), s = Math.sin(th), w = car.width_m / 2;
  const back = -car.rear_m, front = car.wheelbase_m + car.front_m;
  return [[back, -w], [front, -w], [front, w], [back, w]].map(([u, v]) => [x + u * c - v * s, y + u * s + v * c]);
}

// The 2-sigma ellipse of a 2x2 covariance, as world points.
export function ellipse([x, y], P, sigmas = 2, n = 36) {
  const a = P[0][0], b = P[0][1], d = P[1][1];
  const tr = (a + d) / 2, det = Math.sqrt(Math.max(0, ((a - d) / 2) ** 2 + b * b));
  const l1 = tr + det, l2 = Math.max(0, tr - det);
  const ang = 0.5 * Math.atan2(2 * b, a - d);
  const r1 = sigmas * Math.sqrt(l1), r2 = sigmas * Math.sqrt(l2);
  const out = [];
  for (let i = 0; i < n; i++) {
    const t = (2 * Math.PI * i) / n, u = r1 * Math.cos(t), v = r2 * Math.sin(t);
    out.push([x + u * Math.cos(ang) - v * Math.sin(ang), y + u * Math.sin(ang) + v * Math.cos(ang)]);
  }
  return out;
}

// Predicted speed -> colour (blue slow ... red at the maximum).
export function speedColour(v, vmax) {
  const t = Math.max(0, Math.min(1, v / Math.max(vmax, 1e-6)));
  const hue = 240 - 240 * t;
  return `hsl(${hue}, 90%, 45%)`;
}

export const CLASS_COLOURS = {
  roads: '#555555', crosswalks: '#ffffff', traffic_lights: '#e0a000', stop_signs: '#d02020',
  speed_limits: '#2070e0', gps_breakups: '#a040c0', buildings: '#806040',
};
export const CODE_COLOURS = { 2: '#ffffff', 3: '#e0a000', 4: '#d02020', 6: '#a040c0', 7: '#2070e0' };
export const LIGHT_COLOURS = { r: '#ff2020', y: '#ffd000', g: '#20d040' };
