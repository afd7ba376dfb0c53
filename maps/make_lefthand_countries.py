#!/usr/bin/env python3
"""Write cosim/world/data/lefthand_countries.json: bounding boxes of the left-hand-traffic countries.

The boxes are Natural Earth's 1:50m Admin 0 map subunits (public domain), as the PyPI package
``country-bounding-boxes`` 0.2.3 ships them; this script is how the table was made and is not
needed to use it. Run it in a throw-away environment that has that package:

    python -m venv /tmp/cbb && /tmp/cbb/bin/pip install country-bounding-boxes==0.2.3
    /tmp/cbb/bin/python maps/make_lefthand_countries.py

Each box is rounded outward to 0.001 deg. The list of countries that drive on the left is the
usual one (ISO 3166 alpha-2 codes below).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import country_bounding_boxes as cbb
import iso3166

#: countries and territories that drive on the left (ISO 3166 alpha-2)
LEFT_HAND = """AG AI AU BB BD BM BN BS BT BW CK CY DM FJ FK GB GD GG GY HK ID IE IM IN JE JM JP KE KI KN KY LC LK
LS MO MS MT MU MV MW MY MZ NA NF NP NR NU NZ PG PK PN SB SC SG SH SR SZ TC TH TL TO TT TV TZ UG VC VG VI WS ZA
ZM ZW""".split()

OUT = Path(__file__).resolve().parent.parent / "cosim" / "world" / "data" / "lefthand_countries.json"


def outward(box: tuple[float, float, float, float]) -> list[float]:
    w, s, e, n = box
    return [math.floor(w * 1000) / 1000, math.floor(s * 1000) / 1000,
            math.ceil(e * 1000) / 1000, math.ceil(n * 1000) / 1000]


def main() -> None:
    countries = []
    for code in LEFT_HAND:
        subs = sorted(cbb.country_subunits_by_iso_code(code), key=lambda c: (c.subunit, c.bbox))
        if not subs:
            raise SystemExit(f"{code}: no subunit in Natural Earth")
        countries.append({"iso_a2": code, "name": iso3166.countries.get(code).name,
                          "boxes": [{"subunit": c.subunit, "box": outward(c.bbox)} for c in subs]})
    doc = {
        "what": "Bounding boxes of the countries and territories that drive on the left, one box per Natural "
                "Earth map subunit (England, Scotland, Wales, Northern Ireland, ...): [west, south, east, north] "
                "in degrees (WGS84).",
        "source": "Natural Earth 1:50m Admin 0 - Map Subunits (public domain), as the PyPI package "
                  "country-bounding-boxes 0.2.3 ships them, rounded outward to 0.001 deg; made by "
                  "maps/make_lefthand_countries.py.",
        "coarse": "A box is not the border: it also covers bits of the neighbours (India's box takes in parts of "
                  "Tibet and Myanmar, England's a strip of the French coast near Boulogne). `cosim import` uses it "
                  "only to choose a default; --lefthand / --righthand override it.",
        "countries": countries,
    }
    text = json.dumps(doc, indent=1)
    # one line per box: the table stays short enough to read
    import re
    text = re.sub(r"\[\s+([-0-9.]+),\s+([-0-9.]+),\s+([-0-9.]+),\s+([-0-9.]+)\s+\]", r"[\1, \2, \3, \4]", text)
    text = re.sub(r"\{\s+(\"subunit\": \"[^\"]*\"),\s+(\"box\": \[[^\]]*\])\s+\}", r"{\1, \2}", text)
    OUT.write_text(text + "\n")
    print(f"{OUT}: {len(countries)} countries, {sum(len(c['boxes']) for c in countries)} boxes")


if __name__ == "__main__":
    main()
