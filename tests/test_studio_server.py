"""cosim studio's server without a browser: folder confinement, CSRF token + Origin, Host check, body limits,
the scenario form's schema and validation text, the map editor's mark check, saving a drawing (the import)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from starlette.testclient import TestClient

from cosim.studio.confine import DataRoots, PathRefused
from cosim.studio.serve import build_app, is_loopback

PROJECT = Path(__file__).resolve().parent.parent
HOST, PORT = "127.0.0.1", 8765
ORIGIN = f"http://{HOST}:{PORT}"
TOKEN = "t" * 43


@pytest.fixture()
def root(tmp_path):
    r = tmp_path / "root"
    for d in ("maps", "scenarios", "runs", "sumo_nets"):
        (r / d).mkdir(parents=True)
    (r / "maps" / "m").mkdir()
    (r / "maps" / "m" / "note.txt").write_text("inside")
    (tmp_path / "outside.txt").write_text("secret")
    return r


@pytest.fixture()
def client(root):
    app, _ = build_app(HOST, PORT, root, token=TOKEN, max_body_mb=0.1)
    with TestClient(app, base_url=ORIGIN) as c:
        yield c


def _post(client, path, body, token=TOKEN, origin=ORIGIN, **kw):
    headers = {"X-Cosim-Token": token} if token else {}
    if origin:
        headers["Origin"] = origin
    return client.post(path, content=json.dumps(body) if not isinstance(body, bytes) else body, headers=headers, **kw)


def test_paths_are_confined_to_the_data_folders(root, tmp_path):
    roots = DataRoots(root)
    assert roots.resolve("maps/m/note.txt") == (root / "maps/m/note.txt").resolve()
    for bad in ("maps/../../outside.txt", "/etc/passwd", "../outside.txt", "fmu/../maps", "elsewhere/x", "",
                "maps\\..\\x", "maps/m/\x00"):
        with pytest.raises(PathRefused):
            roots.resolve(bad)
    (root / "maps" / "link").symlink_to(tmp_path)  # a symlink that leads out is refused too
    with pytest.raises(PathRefused, match="leads outside"):
        roots.resolve("maps/link/outside.txt")
    extra = tmp_path / "mine"
    extra.mkdir()
    roots = DataRoots(root, [extra])
    assert roots.resolve("extra/mine/a.toml") == extra.resolve() / "a.toml"


def test_file_endpoint_refuses_traversal_and_secrets(client, root):
    assert client.get("/api/file", params={"path": "maps/m/note.txt"}).text == "inside"
    r = client.get("/api/file", params={"path": "maps/../../outside.txt"})
    assert r.status_code == 403 and "'..' are refused" in r.json()["error"]
    run = root / "runs" / "r1"
    run.mkdir()
    (run / "bus.secret").write_text("ab" * 32)
    r = client.get("/api/file", params={"path": "runs/r1/bus.secret"})
    assert r.status_code == 403 and "never served" in r.json()["error"]


def test_state_changing_requests_need_the_token_and_our_origin(client):
    body = {"data": {"name": "x"}}
    assert _post(client, "/api/scenario/validate", body).status_code == 200
    r = _post(client, "/api/scenario/validate", body, token=None)
    assert r.status_code == 403 and "X-Cosim-Token" in r.json()["error"]
    assert _post(client, "/api/scenario/validate", body, token="wrong").status_code == 403
    r = _post(client, "/api/scenario/validate", body, origin="http://evil.example")
    assert r.status_code == 403 and "cross-origin" in r.json()["error"]
    assert _post(client, "/api/scenario/validate", body, origin=None).status_code == 403
    # another site's name for 127.0.0.1 (DNS rebinding) is refused by Host
    r = client.get("/api/info", headers={"Host": "evil.example:8765"})
    assert r.status_code == 421
    # the page carries the token; a GET changes nothing and needs none
    assert TOKEN in client.get("/").text


def test_websocket_needs_token_and_origin(client):
    from starlette.websockets import WebSocketDisconnect

    for params, origin in (({"run": "runs/x"}, ORIGIN), ({"run": "runs/x", "token": TOKEN}, "http://evil.example")):
        with pytest.raises(WebSocketDisconnect) as e:
            with client.websocket_connect("/ws/live", params=params, headers={"Origin": origin}) as ws:
                ws.receive_json()
        assert e.value.code == 4403


def test_bodies_over_the_limit_are_refused(client):
    r = _post(client, "/api/image", b"\x89PNG\r\n\x1a\n" + b"0" * 200000, params={"name": "big"})
    assert r.status_code == 413 and "limit" in r.json()["error"]


def test_form_schema_and_the_clis_validation_text(client):
    sections = client.get("/api/schema").json()["sections"]
    by_name = {f["name"]: f for s in sections for f in s.get("fields", [s])}
    assert by_name["vehicle.max_speed_kmh"]["default"] == 20.0 and by_name["vehicle.max_speed_kmh"]["kind"] == "number"
    assert by_name["planner.mode"]["choices"][:3] == ["auto", "lanes", "grid"]
    assert by_name["route.checkpoints"]["on_map"] is True
    r = _post(client, "/api/scenario/validate", {"data": {"vehicle": {"max_speed_kmh": -3}, "bogus": 1},
                                                 "where": "scenarios/x.toml"}).json()
    from cosim.scenario import ScenarioError, scenario_from_dict
    with pytest.raises(ScenarioError) as e:
        scenario_from_dict({"vehicle": {"max_speed_kmh": -3}, "bogus": 1}, where="scenarios/x.toml")
    assert r["ok"] is False and r["text"] == str(e.value)
    assert r["fields"]["vehicle.max_speed_kmh"].startswith("Input should be greater than 0")
    assert "unknown field" in r["fields"]["bogus"]


def test_marks_outside_every_road_are_flagged(client):
    drawing = {"format": "gnc-cosim-drawing", "format_version": 1, "name": "d", "size_px": {"width": 100, "height": 50},
               "scale": {"metres_per_pixel": 0.2},
               "roads": [{"id": "road_1", "polygon": [[0, 20], [99, 20], [99, 30], [0, 30]]}],
               "crosswalks": [{"id": "cw_on", "polygon": [[40, 18], [45, 18], [45, 32], [40, 32]]}],
               "stop_signs": [{"id": "stop_off", "polygon": [[5, 2], [9, 2], [9, 6], [5, 6]]}]}
    r = _post(client, "/api/marks/check", {"drawing": drawing}).json()
    assert r["covers_road"] == {"cw_on": True, "stop_off": False}


@pytest.mark.slow
def test_saving_a_drawing_runs_the_import(client, root):
    shutil.copy(PROJECT / "maps/track/map.png", root / "maps/m/map.png")
    drawing = json.loads((PROJECT / "maps/track/drawing.json").read_text())
    drawing["name"] = "m"
    r = _post(client, "/api/map/save", {"path": "maps/m", "drawing": drawing})
    assert r.status_code == 200, r.text
    out = r.json()
    assert any(line.startswith("lane coverage:") for line in out["lines"])
    assert out["lint"]["traffic_lights"] == 1 and out["net"] == "sumo_nets/m/m.net.xml"
    assert (root / "maps/m/grid.json").is_file() and (root / "sumo_nets/m/m.net.xml").is_file()
    lanes = client.get("/api/lanes", params={"path": "maps/m"}).json()["lanes"]
    assert len(lanes) >= 4 and all(len(l["xy"]) >= 2 for l in lanes)
    # a malformed drawing is refused by the format's own parser before anything is written
    bad = {**drawing, "roads": [{"id": "r", "polygon": [[0, 0]]}]}
    r = _post(client, "/api/map/save", {"path": "maps/m", "drawing": bad})
    assert r.status_code == 400 and "roads" in r.json()["error"]
    assert json.loads((root / "maps/m/drawing.json").read_text())["roads"] == json.loads(
        (PROJECT / "maps/track/drawing.json").read_text())["roads"]


def test_loopback_by_default_and_a_warning_elsewhere(capsys, monkeypatch, root):
    import uvicorn

    from cosim.studio import serve

    assert is_loopback("127.0.0.1") and is_loopback("localhost") and is_loopback("::1")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.2")
    monkeypatch.setattr(uvicorn, "run", lambda app, host, port, **kw: print(f"serving {host}:{port}"))
    serve.studio_command(port=8799, root=root, open_browser=True)  # under pytest: no browser is opened
    out = capsys.readouterr()
    assert "loopback only" in out.out and "serving 127.0.0.1:8799" in out.out and "warning" not in out.err
    serve.studio_command(host="0.0.0.0", port=8799, root=root, open_browser=False)
    out = capsys.readouterr()
    assert "warning: cosim studio listens on 0.0.0.0, reachable from other machines" in out.err
    assert not serve.browser_available()
    from cosim.studio.guard import server_names
    origins, hosts = server_names("127.0.0.1", 8799)
    assert hosts == {"127.0.0.1:8799", "localhost:8799"} and "http://localhost:8799" in origins
    import socket
    assert f"{socket.gethostname()}:8799" in server_names("0.0.0.0", 8799)[1]  # reached by the machine's name
