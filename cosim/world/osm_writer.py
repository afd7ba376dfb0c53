"""Small OSM extracts written from local metres: the maps our scripts make and the extracts tests import.

Local (x east, y north) metres go to latitude/longitude on a tangent plane at ``origin`` (a flat-earth
approximation, fine for a campus), so netconvert's projection brings them back to about the same metres.
"""

from __future__ import annotations

import math

#: the tangent point used unless one is given (Lisbon)
DEFAULT_ORIGIN_LATLON = (38.7368, -9.1398)

#: OSM node id -> (x_m, y_m, tags)
OsmNodes = dict[int, tuple[float, float, dict[str, str]]]


def local_to_latlon(x: float, y: float, origin: tuple[float, float] = DEFAULT_ORIGIN_LATLON) -> tuple[float, float]:
    """(lat, lon) in degrees of a point ``x`` m east and ``y`` m north of ``origin``."""
    lat0, lon0 = origin
    return lat0 + y / 111320.0, lon0 + x / (111320.0 * math.cos(math.radians(lat0)))


def osm_xml(nodes: OsmNodes, ways, origin: tuple[float, float] = DEFAULT_ORIGIN_LATLON,
            generator: str = "gnc-cosim tests") -> str:
    """An OSM 0.6 document of ``nodes`` and ``ways`` ((id, [node ids], tags) each), with its bounds."""
    lat_lon = {i: local_to_latlon(x, y, origin) for i, (x, y, _) in nodes.items()}
    lats = [v[0] for v in lat_lon.values()]
    lons = [v[1] for v in lat_lon.values()]
    out = ['<?xml version="1.0" encoding="UTF-8"?>', f'<osm version="0.6" generator="{generator}">',
           f'<bounds minlat="{min(lats):.7f}" minlon="{min(lons):.7f}" maxlat="{max(lats):.7f}" maxlon="{max(lons):.7f}"/>']
    for i, (_, _, tags) in nodes.items():
        la, lo = lat_lon[i]
        t = "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags.items())
        out.append(f'<node id="{i}" version="1" lat="{la:.8f}" lon="{lo:.8f}">{t}</node>')
    for i, nds, tags in ways:
        body = "".join(f'<nd ref="{n}"/>' for n in nds) + "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags.items())
        out.append(f'<way id="{i}" version="1">{body}</way>')
    out.append("</osm>")
    return "\n".join(out) + "\n"
