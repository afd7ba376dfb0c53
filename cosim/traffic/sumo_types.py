"""The ids and vehicle types this bridge gives SUMO: the ego, other traffic, scripted walkers' shadows."""

from __future__ import annotations

from typing import Any

EGO_ID = "ego"
EGO_TYPE = "ego"
TRAFFIC_TYPE = "traffic"
SCRIPTED_PREFIX = "scripted_"
#: a scripted walker is also a tiny SUMO vehicle ("shadow") on the car lane it stands on
SHADOW_TYPE = "scripted_person_shadow"
SHADOW_SUFFIX = "_shadow"


def add_vehicle_types(api: Any, *, ego_length_m: float, ego_width_m: float) -> None:
    """Add the traffic, ego and shadow types (copies of SUMO's default car) to a running SUMO."""
    api.vehicletype.copy("DEFAULT_VEHTYPE", TRAFFIC_TYPE)
    api.vehicletype.copy("DEFAULT_VEHTYPE", EGO_TYPE)
    api.vehicletype.setLength(EGO_TYPE, ego_length_m)
    api.vehicletype.setWidth(EGO_TYPE, ego_width_m)
    api.vehicletype.setColor(EGO_TYPE, (255, 0, 0, 255))
    api.vehicletype.setMaxSpeed(EGO_TYPE, 60.0)
    api.vehicletype.copy("DEFAULT_VEHTYPE", SHADOW_TYPE)
    api.vehicletype.setLength(SHADOW_TYPE, 0.5)
    api.vehicletype.setWidth(SHADOW_TYPE, 0.5)
    api.vehicletype.setMinGap(SHADOW_TYPE, 0.0)
    api.vehicletype.setColor(SHADOW_TYPE, (255, 0, 255, 255))


def traci_exception(api: Any):
    """The exception SUMO's API raises for a refused call (libsumo and traci name it alike)."""
    return getattr(api, "TraCIException", Exception)
