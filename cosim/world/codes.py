"""Occupancy codes shared by guidance and the sensors (the seed's codes)."""

from __future__ import annotations

from enum import IntEnum


class Code(IntEnum):
    OFF_ROAD = 0
    ROAD = 1
    CROSSWALK = 2
    TRAFFIC_LIGHT = 3
    STOP_SIGN = 4
    PERSON = 5
    GPS_BREAKUP = 6
    SPEED_LIMIT = 7


#: Seed display colours (RGB) per code, used by `cosim show` and the reports.
CODE_COLOURS_RGB: dict[int, tuple[int, int, int]] = {
    Code.OFF_ROAD: (0, 0, 0),
    Code.ROAD: (128, 128, 128),
    Code.CROSSWALK: (255, 255, 255),
    Code.TRAFFIC_LIGHT: (0, 0, 255),
    Code.STOP_SIGN: (255, 0, 0),
    Code.PERSON: (255, 0, 255),
    Code.GPS_BREAKUP: (255, 165, 0),
    Code.SPEED_LIMIT: (0, 255, 255),
}

#: What each code means, in words, for legends and reports.
CODE_LABELS: dict[int, str] = {
    Code.OFF_ROAD: "off road",
    Code.ROAD: "road",
    Code.CROSSWALK: "crosswalk",
    Code.TRAFFIC_LIGHT: "traffic-light zone",
    Code.STOP_SIGN: "stop-sign zone",
    Code.PERSON: "person",
    Code.GPS_BREAKUP: "GPS breakup zone",
    Code.SPEED_LIMIT: "speed-limit zone",
}
