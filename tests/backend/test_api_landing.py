"""The landing assist in the console: GET /landing, PUT|DELETE /landing/point, POST
/gangway/state, the ``landing`` stream channel, on the real session (default simulator)."""

from __future__ import annotations

import json

import pytest
from tests.helpers.console import API, bearer, wait_for


def _landing(client, tokens):
    return client.get(f"{API}/landing", headers=bearer(tokens["viewer"])).json()


def test_setting_the_point_needs_an_operator_and_is_validated(client, tokens):
    body = {"x": 7.8, "y": 1.25, "z": 3.0}
    assert client.put(f"{API}/landing/point", json=body).status_code == 401
    r = client.put(f"{API}/landing/point", json=body, headers=bearer(tokens["viewer"]))
    assert r.status_code == 403
    for bad in ({"x": "north", "y": 0, "z": 0}, {"x": 1e9, "y": 0, "z": 0},
                {"x": 1, "y": 0}, {"x": 1, "y": 0, "z": 0, "snap": True, "extra": 1}):
        r = client.put(f"{API}/landing/point", json=bad, headers=bearer(tokens["operator"]))
        assert r.status_code == 422, bad


def test_a_point_is_stored_logged_snapped_and_assessed(console, client, tokens):
    # Near the left boat-landing tube (r 0.18 m at x 8, y 1.25) in the horizontal scan plane.
    r = client.put(f"{API}/landing/point", json={"x": 7.6, "y": 1.25, "z": 0.0},
                   headers=bearer(tokens["operator"]))
    assert r.status_code == 200, r.text
    record = r.json()["point"]
    assert record["requested"] == [7.6, 1.25, 0.0]
    assert record["actor"] == "test-operator"
    stored = console.ctx.store.landing_point()
    assert stored["point"] == record["point"]
    if record["landmark"] is not None:  # the map has the tube by now (it should)
        assert record["landmark"].startswith("arc")
        assert 0.0 < record["snap_distance_m"] <= 1.0
    events = client.get(f"{API}/events", headers=bearer(tokens["viewer"])).json()["events"]
    assert any(e["kind"] == "landing_point" and e["actor"] == "test-operator" for e in events)

    def assessed():
        body = _landing(client, tokens)
        return body if body.get("point") and len(body.get("joints", [])) == 4 else None

    body = wait_for(assessed, 20.0, "a landing solution")
    assert [j["name"] for j in body["joints"]] == ["telescope", "luff", "slew", "roll"]
    tele = body["joints"][0]
    assert tele["lower"] == 6.5 and tele["upper"] == 11.5 and tele["unit"] == "m"
    assert 6.0 < tele["value"] < 10.0
    assert body["verdict"] in ("LANDING POSSIBLE", "MARGINAL", "NOT POSSIBLE")
    assert body["reasons"] or body["verdict"] == "LANDING POSSIBLE"
    # The gate is off at start: not possible, and that event is named.
    status = client.get(f"{API}/status", headers=bearer(tokens["viewer"])).json()
    if not status.get("output_enabled"):
        assert body["verdict"] == "NOT POSSIBLE" and "output gate off" in body["instant_events"]
    assert set(body["sea_state"]) >= {"hs_m", "tp_s", "max_roll_deg", "max_pitch_deg"}


def test_the_gangway_reports_its_state_with_the_control_role(client, tokens):
    client.put(f"{API}/landing/point", json={"x": 7.8, "y": 1.25, "z": 3.0, "snap": False},
               headers=bearer(tokens["operator"]))
    state = {"telescope_m": 9.0, "luff_deg": 12.0, "slew_deg": 8.0, "roll_deg": 0.5,
             "mode": "manoeuvring"}
    assert client.post(f"{API}/gangway/state", json=state,
                       headers=bearer(tokens["operator"])).status_code == 403
    bad = {**state, "mode": "flying"}
    assert client.post(f"{API}/gangway/state", json=bad,
                       headers=bearer(tokens["control"])).status_code == 422
    r = client.post(f"{API}/gangway/state", json=state, headers=bearer(tokens["control"]))
    assert r.status_code == 200

    def reported():
        g = _landing(client, tokens).get("gangway")
        return g if g and g["mode"] == "manoeuvring" else None

    g = wait_for(reported, 10.0, "the reported gangway in the solution")
    assert g["joints"]["telescope"] == pytest.approx(9.0)
    assert g["tip_distance_m"] is not None and g["tip_distance_m"] >= 0.0
    assert g["difference"]["telescope"] is not None


def test_the_landing_channel_streams_the_solution(client, tokens):
    client.put(f"{API}/landing/point", json={"x": 7.8, "y": 1.25, "z": 3.0, "snap": False},
               headers=bearer(tokens["operator"]))
    with client.websocket_connect(f"{API}/stream?channels=landing", headers={
            **bearer(tokens["viewer"]), "Origin": "http://testserver"}) as ws:
        frame = json.loads(ws.receive_text())
    assert frame["type"] == "lru.landing"
    assert frame["point"]["point"] == [7.8, 1.25, 3.0]
    assert len(frame["joints"]) == 4


def test_clearing_the_point(client, tokens):
    assert client.delete(f"{API}/landing/point",
                         headers=bearer(tokens["operator"])).status_code == 204

    def cleared():
        body = _landing(client, tokens)
        return body if body.get("point") is None else None

    body = wait_for(cleared, 10.0, "no landing point")
    assert body["verdict"] == "NOT POSSIBLE"
    assert "no landing point set" in body["reasons"]


def test_the_landing_pick_is_armed_by_an_operator_and_one_click_sets_the_point(
        console, client, tokens):
    from types import SimpleNamespace

    import numpy as np

    from backend.scene.server import PICK_RADIUS_M

    arm = {"armed": True}
    assert client.post(f"{API}/landing/pick", json=arm).status_code == 401
    assert client.post(f"{API}/landing/pick", json=arm,
                       headers=bearer(tokens["viewer"])).status_code == 403
    for bad in ({}, {"armed": "soon"}, {"armed": True, "timeout_s": 5}):
        r = client.post(f"{API}/landing/pick", json=bad, headers=bearer(tokens["operator"]))
        assert r.status_code == 422, bad
    r = client.post(f"{API}/landing/pick", json=arm, headers=bearer(tokens["operator"]))
    assert r.status_code == 200, r.text
    assert r.json()["armed"] and r.json()["actor"] == "test-operator"
    status = client.get(f"{API}/landing/pick", headers=bearer(tokens["viewer"])).json()
    assert status["armed"] and status["message"] == "click the structure in the 3-D view"
    events = client.get(f"{API}/events", headers=bearer(tokens["viewer"])).json()["events"]
    assert any(e["kind"] == "landing_pick" and e["actor"] == "test-operator" for e in events)

    # viser's click (what the browser sends, without the browser): a ray onto a scan point.
    scene = console.ctx.scene
    shown = wait_for(lambda: next(([n.shown_points] for n in scene._scanners.values()
                                   if len(n.shown_points)), None), 20.0, "scan points shown")[0]
    target = np.asarray(shown[len(shown) // 2], float)
    origin = target + np.array([-6.0, -4.0, 5.0])
    scene._on_pick_click(SimpleNamespace(client=None, ray_origin=origin,
                                         ray_direction=target - origin))
    status = client.get(f"{API}/landing/pick", headers=bearer(tokens["viewer"])).json()
    assert not status["armed"] and status["message"].startswith("landing point set at x")
    record = console.ctx.store.landing_point()
    assert record["actor"] == "test-operator"
    # The point nearest the ray: the clicked one, unless a newer scan replaced the cloud
    # between the snapshot and the click; then a point of it as close to the ray.
    requested = np.asarray(record["requested"], float)
    ray = (target - origin) / np.linalg.norm(target - origin)
    off_ray = np.linalg.norm(np.cross(requested - origin, ray))
    assert off_ray <= PICK_RADIUS_M + 1e-6, (requested, target)
    np.testing.assert_allclose(status["point"], record["point"], atol=1e-6)

    # Cancelled: no point, an event; cancelling a pick that is not armed logs nothing.
    client.post(f"{API}/landing/pick", json=arm, headers=bearer(tokens["operator"]))
    r = client.post(f"{API}/landing/pick", json={"armed": False},
                    headers=bearer(tokens["operator"]))
    assert r.status_code == 200 and not r.json()["armed"] and r.json()["message"] == "cancelled"

    def picks():
        events = client.get(f"{API}/events", headers=bearer(tokens["viewer"])).json()["events"]
        return [e["message"] for e in events if e["kind"] == "landing_pick"]

    before = picks()
    assert before[-1] == "landing pick cancelled"
    client.post(f"{API}/landing/pick", json={"armed": False}, headers=bearer(tokens["operator"]))
    assert picks() == before
