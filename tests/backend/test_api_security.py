"""Security rules of the console API (issue 8): 401, 403, 413, 422, 429, bad Origin, path
traversal in a recording id, an expired cookie, loopback anonymous reads, and the refusal to
serve a network bind without tokens. All against the real app and real-time process."""

from __future__ import annotations

import subprocess

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from backend.core.auth import SESSION_COOKIE
from backend.core.session import SourceSpec
from backend.core.settings import ConsoleSettings
from backend.main import ConsoleStartError, create_app
from lru_core.config import load_config

from tests.helpers.console import API, LRU, TEST_ORIGIN, bearer, write_config

GOOD_BOX = {"kind": "include", "frame": "vessel", "x_min_m": 6.5, "x_max_m": 20.0,
            "second_min_m": -15.0, "second_max_m": 15.0}


def test_reads_need_a_token_off_loopback(client, tokens):
    r = client.get(f"{API}/status")
    assert r.status_code == 401 and r.headers["www-authenticate"] == "Bearer"
    assert "viewer" in r.json()["detail"]
    assert client.get(f"{API}/status", headers=bearer(tokens["viewer"])).status_code == 200
    assert client.get(f"{API}/health").status_code == 200  # no role needed


def test_a_wrong_token_is_401_even_where_reads_are_anonymous(client, attach_app):
    assert client.get(f"{API}/pose", headers=bearer("lru_00_nope")).status_code == 401
    local = attach_app("127.0.0.1")
    assert local.get(f"{API}/pose").status_code == 200
    assert local.get(f"{API}/pose", headers=bearer("lru_00_nope")).status_code == 401
    r = local.get(f"{API}/status", headers={"Authorization": "Basic abc"})
    assert r.status_code == 401 and "Bearer" in r.json()["detail"]


def test_writes_need_their_role_even_on_loopback(client, tokens, attach_app):
    body = {"scanner": "horizontal", "boxes": [GOOD_BOX]}
    r = client.put(f"{API}/boxes", json=body, headers=bearer(tokens["viewer"]))
    assert r.status_code == 403 and "operator" in r.json()["detail"]
    r = client.post(f"{API}/output", json={"enabled": False}, headers=bearer(tokens["operator"]))
    assert r.status_code == 403 and "control" in r.json()["detail"]
    local = attach_app("127.0.0.1")
    assert local.put(f"{API}/boxes", json=body).status_code == 401
    assert local.post(f"{API}/recordings", json={}).status_code == 401


def test_a_body_over_64_kb_is_413(client, tokens):
    big = {"scanner": "horizontal", "boxes": [GOOD_BOX], "pad": "x" * 70_000}
    r = client.put(f"{API}/boxes", json=big, headers=bearer(tokens["operator"]))
    assert r.status_code == 413
    # chunked, without a Content-Length: counted as it streams
    chunks = (b"x" * 16_384 for _ in range(6))
    r = client.post(f"{API}/events", content=chunks, headers={
        **bearer(tokens["operator"]), "Content-Type": "application/json"})
    assert r.status_code == 413


@pytest.mark.parametrize("body,field", [
    ({"scanner": "horizontal", "boxes": [{**GOOD_BOX, "x_min_m": 30.0}]}, "x_min_m"),
    ({"scanner": "horizontal", "boxes": [{**GOOD_BOX, "x_max_m": 95.0}]}, "x_max_m"),
    ({"scanner": "horizontal", "boxes": [{**GOOD_BOX, "kind": "exclude"}]}, "boxes"),
    ({"scanner": "horizontal", "boxes": [GOOD_BOX] * 17}, "boxes"),
    ({"scanner": "horizontal", "boxes": [{**GOOD_BOX, "colour": "red"}]}, "colour"),
    ({"scanner": "nosuch", "boxes": [GOOD_BOX]}, "scanner"),
])
def test_a_bad_box_field_is_422_naming_it(client, tokens, body, field):
    r = client.put(f"{API}/boxes", json=body, headers=bearer(tokens["operator"]))
    assert r.status_code == 422, r.text
    # the field is in the error's location, or (a rule over two fields) in its message
    named = [".".join(str(p) for p in e["loc"]) + ": " + e["msg"] for e in r.json()["detail"]]
    assert any(field in text for text in named), named


def test_a_nan_in_the_body_is_422_naming_the_field_not_a_500(client, tokens):
    # Python's JSON reader takes NaN; the 422 that echoes it must still encode.
    text = ('{"scanner": "horizontal", "boxes": [{"kind": "include", "frame": "vessel", '
            '"x_min_m": NaN, "x_max_m": 20.0, "second_min_m": -15.0, "second_max_m": 15.0}]}')
    r = client.put(f"{API}/boxes", content=text, headers={
        **bearer(tokens["operator"]), "Content-Type": "application/json"})
    assert r.status_code == 422, r.text
    locs = [".".join(str(p) for p in e["loc"]) for e in r.json()["detail"]]
    assert any("x_min_m" in loc for loc in locs), locs


@pytest.mark.parametrize("path,body,field", [
    ("/output", {"enabled": "yes"}, "enabled"),
    ("/output", {"enabeld": True}, "enabeld"),
    ("/recordings", {"name": "x" * 200}, "name"),
    ("/replay", {"action": "rewind"}, "action"),
])
def test_other_bad_fields_are_422_naming_them(client, tokens, path, body, field):
    r = client.post(f"{API}{path}", json=body, headers=bearer(tokens["control"]))
    assert r.status_code == 422, r.text
    locs = [".".join(str(p) for p in e["loc"]) for e in r.json()["detail"]]
    assert any(field in loc for loc in locs), locs


def test_failed_logins_are_limited_with_429(console):
    # A client address of its own, so that other login tests are not limited.
    other = TestClient(console.app, client=("10.20.30.40", 5555))
    for _ in range(3):
        assert other.post(f"{API}/auth/login", json={"token": "lru_00_wrong"}).status_code == 401
    r = other.post(f"{API}/auth/login", json={"token": console.tokens["viewer"]})
    assert r.status_code == 429 and int(r.headers["retry-after"]) > 0
    # others are not affected
    fresh = TestClient(console.app, client=("10.20.30.41", 5555))
    assert fresh.post(f"{API}/auth/login",
                      json={"token": console.tokens["viewer"]}).status_code == 200


def test_login_cookie_is_httponly_strict_and_expires(console):
    c = TestClient(console.app, client=("10.1.1.1", 1000))
    r = c.post(f"{API}/auth/login", json={"token": console.tokens["operator"]})
    assert r.status_code == 200 and r.json()["role"] == "operator"
    cookie = r.headers["set-cookie"]
    assert "HttpOnly" in cookie and "SameSite=strict" in cookie.replace("Strict", "strict")
    assert "Max-Age=" in cookie and "expires=" in cookie.lower()
    value = r.cookies[SESSION_COOKIE]
    raw = {"Cookie": f"{SESSION_COOKIE}={value}"}  # sent by hand: the server must judge expiry
    assert c.get(f"{API}/status", headers=raw).status_code == 200
    assert c.get(f"{API}/auth/me", headers=raw).json()["name"] == "test-operator"
    import time

    time.sleep(1.7)  # the test config's session_ttl_s is 1.5 s
    r = c.get(f"{API}/status", headers=raw)
    assert r.status_code == 401 and "expired" in r.json()["detail"]


def test_logout_ends_the_browser_session(console):
    c = TestClient(console.app, client=("10.1.1.2", 1000))
    value = c.post(f"{API}/auth/login", json={"token": console.tokens["viewer"]}).cookies[
        SESSION_COOKIE]
    raw = {"Cookie": f"{SESSION_COOKIE}={value}"}
    assert c.post(f"{API}/auth/logout", headers=raw).status_code == 204
    assert c.get(f"{API}/status", headers=raw).status_code == 401


def test_a_foreign_origin_may_not_change_state(client, tokens):
    h = bearer(tokens["control"])
    r = client.post(f"{API}/output", json={"enabled": False},
                    headers={**h, "Origin": "http://evil.example"})
    assert r.status_code == 403 and "origin" in r.json()["detail"]
    r = client.post(f"{API}/auth/login", json={"token": tokens["viewer"]},
                    headers={"Origin": "null"})
    assert r.status_code == 403
    # its own origin and a configured one pass
    for origin in ("http://testserver", TEST_ORIGIN):
        r = client.post(f"{API}/events", json={"message": f"from {origin}"},
                        headers={**bearer(tokens["operator"]), "Origin": origin})
        assert r.status_code == 201, r.text
    # reads are not state-changing
    assert client.get(f"{API}/status", headers={**h, "Origin": "http://evil.example"}
                      ).status_code == 200


def test_a_foreign_origin_may_not_open_the_stream(client, tokens):
    with pytest.raises(WebSocketDisconnect) as err:
        with client.websocket_connect(f"{API}/stream", headers={
                **bearer(tokens["viewer"]), "Origin": "http://evil.example"}) as ws:
            ws.receive_text()
    assert err.value.code == 1008
    with client.websocket_connect(f"{API}/stream?rate_hz=5", headers={
            **bearer(tokens["viewer"]), "Origin": "http://testserver"}) as ws:
        assert '"lru.state"' in ws.receive_text()


@pytest.mark.parametrize("rec_id", [
    "..%2F..%2Fstate%2Fconsole.sqlite", "..%2Fconsole.sqlite", "%2Fetc%2Fpasswd",
    "20260101T000000Z%2F..%2F..%2Fx", "..", "20260101T000000Z.sqlite",
])
def test_path_traversal_in_a_recording_id_finds_nothing(client, tokens, rec_id):
    h = bearer(tokens["operator"])
    for method, path in (("GET", f"/recordings/{rec_id}/download"),
                         ("DELETE", f"/recordings/{rec_id}"),
                         ("POST", f"/recordings/{rec_id}/stop")):
        r = client.request(method, f"{API}{path}", headers=h)
        assert r.status_code in (404, 405, 422), (method, path, r.status_code)
        assert not r.content.startswith(b"SQLite format 3")


def test_a_network_bind_without_tokens_refuses_to_start(tmp_path):
    config_path = write_config(tmp_path)
    settings = ConsoleSettings(config=load_config(config_path),
                               source=SourceSpec(kind="simulate", scenario="default"),
                               config_path=str(config_path), host="0.0.0.0", port=8000)
    with pytest.raises(ConsoleStartError, match="lru console token add"):
        create_app(settings)
    r = subprocess.run([LRU, "console", "--config", str(config_path), "--host", "0.0.0.0",
                        "--port", "0", "--simulate", "default"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert "lru console token add" in r.stderr and "--role" in r.stderr
