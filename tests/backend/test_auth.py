"""Tokens (salted hashes only), roles, browser sessions with expiry, the login limiter."""

from __future__ import annotations

import time

import pytest

from backend.core import auth
from backend.core.auth import Role
from backend.core.state_store import StateStore


def test_a_token_is_stored_only_as_a_salted_hash(tmp_path):
    store = StateStore(tmp_path)
    token = auth.create_token(store, "gangway", "control")
    other = auth.create_token(store, "bridge", Role.viewer)
    store.close()
    raw = b"".join(p.read_bytes() for p in tmp_path.iterdir() if p.is_file())
    secret = token.removeprefix(auth.TOKEN_PREFIX).partition("_")[2]  # it may hold "_" too
    assert secret.encode() not in raw and token.encode() not in raw
    store = StateStore(tmp_path)
    who = auth.verify_token(store, token)
    assert (who.actor, who.role, who.via) == ("gangway", Role.control, "token")
    assert auth.verify_token(store, other).role == Role.viewer
    assert auth.verify_token(store, token[:-1] + ("A" if token[-1] != "A" else "B")) is None
    assert auth.verify_token(store, "lru_nothing") is None
    assert auth.verify_token(store, "Bearer x") is None
    records = store.tokens()
    assert records[0].salt != records[1].salt


def test_names_must_be_unique_and_sane(tmp_path):
    store = StateStore(tmp_path)
    auth.create_token(store, "a", "viewer")
    with pytest.raises(ValueError, match="exists already"):
        auth.create_token(store, "a", "operator")
    with pytest.raises(ValueError, match="1 to 64"):
        auth.create_token(store, "", "operator")


def test_roles_are_ordered():
    assert Role.viewer < Role.operator < Role.control
    who = auth.Principal("x", Role.operator, "token")
    assert who.at_least(Role.viewer) and who.at_least(Role.operator)
    assert not who.at_least(Role.control)
    assert not auth.ANONYMOUS.at_least(Role.viewer)


def test_a_browser_session_expires(tmp_path):
    store = StateStore(tmp_path)
    who = auth.verify_token(store, auth.create_token(store, "op", "operator"))
    value, _ = auth.create_session(store, who, ttl_s=0.2)
    assert auth.verify_session(store, value).actor == "op"
    time.sleep(0.3)
    assert auth.verify_session(store, value) is None
    assert auth.verify_session(store, "made-up") is None


def test_logout_ends_the_session(tmp_path):
    store = StateStore(tmp_path)
    who = auth.verify_token(store, auth.create_token(store, "op", "operator"))
    value, _ = auth.create_session(store, who, ttl_s=60)
    auth.end_session(store, value)
    assert auth.verify_session(store, value) is None


def test_login_limiter_counts_failures_per_client_in_a_window():
    limiter = auth.LoginLimiter(per_minute=3, window_s=0.3)
    for _ in range(3):
        assert limiter.blocked_for("10.0.0.1") == 0.0
        limiter.failed("10.0.0.1")
    assert limiter.blocked_for("10.0.0.1") > 0.0
    assert limiter.blocked_for("10.0.0.2") == 0.0
    time.sleep(0.35)
    assert limiter.blocked_for("10.0.0.1") == 0.0


@pytest.mark.parametrize("host,loop", [("127.0.0.1", True), ("127.0.0.5", True),
                                       ("::1", True), ("[::1]", True), ("localhost", True),
                                       ("0.0.0.0", False), ("192.168.1.20", False),
                                       ("::", False), ("lru.vessel.lan", False)])
def test_loopback_binds(host, loop):
    assert auth.is_loopback(host) is loop
