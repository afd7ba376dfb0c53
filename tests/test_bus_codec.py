"""The wire format: lossless for float64 and arrays, typed, versioned, no pickle."""

from __future__ import annotations

import dataclasses
import math

import msgpack
import numpy as np
import pytest

from cosim.bus import codec
from cosim.bus.messages import ControlInput, Envelope, GridMessage, NodeSetup, SensorsInput
from cosim.world.grid import OccupancyGrid, Zone
from cosim.world.state import Estimate, EventFlags, ReferencePath, TrafficSnapshot, VehicleState


def test_floats_roundtrip_bit_for_bit():
    rng = np.random.default_rng(3)
    values = list(rng.normal(size=200) * 10.0 ** rng.integers(-300, 300, size=200))
    values += [0.1, 1 / 3, -0.0, 5e-324, math.inf, -math.inf, np.nextafter(1.0, 2.0)]
    back = codec.roundtrip(values)
    assert [v.hex() for v in back] == [float(v).hex() for v in values]
    nan = codec.roundtrip(math.nan)
    assert math.isnan(nan)


@pytest.mark.parametrize("dtype", ["<f8", "<f4", "<i8", "|u1", "<u2", "|b1", ">f8"])
def test_arrays_keep_dtype_shape_and_bytes(dtype):
    a = (np.arange(24).reshape(2, 3, 4) * 1.37).astype(dtype)
    b = codec.roundtrip(a)
    assert b.dtype == a.dtype and b.shape == a.shape and b.tobytes() == a.tobytes()
    b[0, 0, 0] = 1  # decoded arrays are writable copies


def test_non_contiguous_zero_d_and_empty_arrays():
    a = np.arange(12.0).reshape(3, 4).T
    assert np.array_equal(codec.roundtrip(a), a)
    s = codec.roundtrip(np.float64(1 / 3))
    assert isinstance(s, np.float64) and s == 1 / 3
    e = codec.roundtrip(np.zeros((0, 4, 2)))
    assert e.shape == (0, 4, 2)


def test_containers_keep_their_types():
    v = {"t": (1, "a", 2.5), "l": [1, [2, 3]], 7: "int key", "none": None, "b": True}
    back = codec.roundtrip(v)
    assert back == v and isinstance(back["t"], tuple) and isinstance(back[7], str)


def test_world_types_roundtrip():
    snap = TrafficSnapshot(time_s=0.1, light_states={3: "r", 5: "g"}, person_ids=("p0", "p1"),
                           persons_xy=np.array([[1.0, 2.0], [3.0, 4.0]]), persons_heading=np.array([0.1, 0.2]),
                           persons_speed=np.array([1.2, 1.3]), vehicle_ids=("v0",),
                           vehicle_footprints=np.ones((1, 4, 2)) / 3, vehicle_speed=np.array([5.5]))
    state = VehicleState(1 / 3, 2 / 3, -math.pi / 7, 0.01, 5.0, -0.3, 4.9e6, 1234.5)
    msg = SensorsInput(true_state=state, snapshot=snap)
    back = codec.roundtrip(msg)
    assert back.true_state == state
    assert back.snapshot.person_ids == ("p0", "p1") and back.snapshot.light_states == {3: "r", 5: "g"}
    assert back.snapshot.vehicle_footprints.tobytes() == snap.vehicle_footprints.tobytes()
    est = Estimate(1.0, 2.0, 0.5, covariance=np.diag([1e-4, 2e-4, 3e-6]), speed_cap_mps=math.inf)
    ci = codec.roundtrip(ControlInput(time_s=0.1, estimate=est, flags=EventFlags(red_light=True), v_mps=1.0,
                                      phi_rad=0.0, mu=0.7))
    assert ci.flags.red_light and ci.estimate.covariance.tobytes() == est.covariance.tobytes()


def test_the_parts_own_types_are_registered_by_the_message_module():
    """Sensor readings (navigation) and the controller's state (control) travel with no registration by hand."""
    import subprocess
    import sys

    from cosim.control import ControllerState
    from cosim.navigation import CameraDetection, LidarReturns, SensorReadings

    for cls in (SensorReadings, CameraDetection, LidarReturns, ControllerState):
        assert codec.type_key(cls) in codec.registered_types()
    state = ControllerState(kind="avatar", remaining_m=math.inf, reason="light")
    assert codec.roundtrip(state) == state
    # a fresh process that imports only the messages knows them too (what a node process does)
    probe = ("import cosim.bus.messages; from cosim.bus import codec; "
             "print(sorted(k.rsplit('.', 1)[1] for k in codec.registered_types()))")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    for name in ("SensorReadings", "CameraDetection", "LidarReturns", "ControllerState"):
        assert name in out


def test_grid_travels_by_value():
    codes = np.zeros((5, 7), np.uint8)
    codes[2, 1:6] = 1
    zi = np.zeros((5, 7), np.uint16)
    zi[2, 3] = 1
    g = OccupancyGrid(codes, 0.5, (10.0, 20.0), name="tiny", zones=[Zone(1, 3, "light", ((0.0, 0.0), (1.0, 1.0)),
                                                                         "tls0", 2)], zone_index=zi)
    path = ReferencePath(xy=np.zeros((3, 2)), heading=np.zeros(3), curvature=np.zeros(3), s_m=np.arange(3.0))
    setup = codec.roundtrip(NodeSetup(scenario={"name": "x"}, grid=GridMessage.from_grid(g), path=path,
                                      initial_pose=(1.0, 2.0, 3.0)))
    g2 = setup.grid.to_grid()
    assert np.array_equal(g2.codes, g.codes) and np.array_equal(g2.zone_index, g.zone_index)
    assert g2.zones == g.zones and g2.origin_xy_m == g.origin_xy_m and g2.resolution_m == 0.5
    assert setup.initial_pose == (1.0, 2.0, 3.0) and np.array_equal(setup.path.s_m, path.s_m)


def test_unregistered_type_is_refused_on_both_sides():
    @dataclasses.dataclass
    class Secret:
        x: int = 1

    with pytest.raises(codec.CodecError, match="not registered"):
        codec.encode(Secret())
    # a message naming a type this side does not know is refused, nothing is imported
    data = msgpack.packb([msgpack.ExtType(2, b"os.system;1;00000000"), "rm -rf /"], use_bin_type=True)
    with pytest.raises(codec.CodecError, match="unknown message type os.system"):
        codec.decode(data)


def test_schema_version_and_layout_mismatches_are_errors():
    env = codec.encode(Envelope(kind="step", node="n"))
    key = codec.type_key(Envelope).encode()
    assert key + b";1;" in env
    with pytest.raises(codec.CodecError, match="schema version 2"):
        codec.decode(env.replace(key + b";1;", key + b";2;"))
    i = env.index(key + b";1;") + len(key) + 3
    other_fields = env[:i] + b"ffffffff" + env[i + 8:]
    with pytest.raises(codec.CodecError, match="fields differ"):
        codec.decode(other_fields)


def test_corrupt_bytes_and_objects_are_errors():
    with pytest.raises(codec.CodecError):
        codec.decode(b"\xc1\xc1\xc1")
    with pytest.raises(codec.CodecError):
        codec.encode(np.array([object()], dtype=object))
    with pytest.raises(codec.CodecError):
        codec.encode({1, 2})
