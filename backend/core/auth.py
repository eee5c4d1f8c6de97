"""Tokens, roles, browser sessions and the failed-login limiter.

A token is ``lru_<id>_<secret>``: the id finds its row, the secret (32 random bytes) is checked
against a salted SHA-256. A fast hash is right here: the secret has 256 bits of entropy, so
there is nothing for a slow password KDF to protect, and the REST poller of the gangway
control must not pay for one on each request. Only the hash is stored; the token is shown
once, by ``lru console token add``.

Roles are ordered: ``viewer`` < ``operator`` < ``control``; a route names the least it needs.
"""

from __future__ import annotations

import enum
import hashlib
import hmac
import ipaddress
import secrets
import threading
import time
from collections import defaultdict, deque
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta

from .state_store import StateStore

TOKEN_PREFIX = "lru_"
SESSION_COOKIE = "lru_session"
LOOPBACK_NAMES = frozenset({"localhost", "ip6-localhost"})


class Role(enum.IntEnum):
    """What a caller may do. Higher includes lower."""

    viewer = 1    # read status, pose, stream, boxes, recordings, events
    operator = 2  # + boxes, recordings, replay, notes
    control = 3   # + the output gate (the gangway control or its operator)


@dataclass(frozen=True)
class Principal:
    """Who is calling: a token's name (``actor`` in the event log) and role, or anonymous."""

    actor: str | None
    role: Role | None
    via: str  # "token" | "cookie" | "anonymous"

    def at_least(self, role: Role) -> bool:
        return self.role is not None and self.role >= role


ANONYMOUS = Principal(actor=None, role=None, via="anonymous")


def is_loopback(host: str) -> bool:
    """True for a bind address only this machine can reach."""
    if host in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _digest(salt: bytes, secret: str) -> bytes:
    return hashlib.sha256(salt + secret.encode()).digest()


def create_token(store: StateStore, name: str, role: Role | str) -> str:
    """Store a new token's salted hash and return the token (the only time it exists)."""
    role = Role[role] if isinstance(role, str) else role
    name = name.strip()
    if not name or len(name) > 64 or not name.isprintable():
        raise ValueError("a token name is 1 to 64 printable characters")
    token_id = secrets.token_hex(6)
    secret = secrets.token_urlsafe(32)
    salt = secrets.token_bytes(16)
    store.add_token(token_id=token_id, name=name, role=role.name, salt=salt,
                    hash=_digest(salt, secret))
    return f"{TOKEN_PREFIX}{token_id}_{secret}"


def verify_token(store: StateStore, token: str) -> Principal | None:
    """The principal of a valid token, else None (constant-time comparison)."""
    if not token.startswith(TOKEN_PREFIX):
        return None
    token_id, sep, secret = token[len(TOKEN_PREFIX):].partition("_")
    if not sep:
        return None
    record = store.token(token_id)
    if record is None or not hmac.compare_digest(record.hash, _digest(record.salt, secret)):
        return None
    return Principal(actor=record.name, role=Role[record.role], via="token")


def _session_hash(value: str) -> bytes:
    return hashlib.sha256(value.encode()).digest()


def create_session(store: StateStore, principal: Principal, ttl_s: float) -> tuple[str, datetime]:
    """A browser session for a logged-in principal: (cookie value, expiry)."""
    assert principal.role is not None and principal.actor is not None
    value = secrets.token_urlsafe(32)
    expires = datetime.now(UTC) + timedelta(seconds=ttl_s)
    token = next((t for t in store.tokens() if t.name == principal.actor), None)
    store.add_session(hash=_session_hash(value), token_id=token.id if token else "",
                      role=principal.role.name, actor=principal.actor,
                      expires_utc=expires.isoformat(timespec="microseconds"))
    return value, expires


def verify_session(store: StateStore, value: str) -> Principal | None:
    """The principal of a live session cookie; None when unknown or expired."""
    record = store.session(_session_hash(value))
    if record is None:
        return None
    if datetime.fromisoformat(record.expires_utc) <= datetime.now(UTC):
        store.delete_session(_session_hash(value))
        return None
    return Principal(actor=record.actor, role=Role[record.role], via="cookie")


def end_session(store: StateStore, value: str) -> None:
    store.delete_session(_session_hash(value))


class LoginLimiter:
    """Failed logins per client address in a sliding minute; over the limit means 429."""

    def __init__(self, per_minute: int, window_s: float = 60.0) -> None:
        self.per_minute = per_minute
        self.window_s = window_s
        self._failures: dict[str, deque[float]] = defaultdict(deque)
        self._lock = threading.Lock()

    def _recent(self, client: str, now: float) -> deque[float]:
        q = self._failures[client]
        while q and now - q[0] > self.window_s:
            q.popleft()
        return q

    def blocked_for(self, client: str) -> float:
        """Seconds until ``client`` may try again (0: it may now)."""
        now = time.monotonic()
        with self._lock:
            q = self._recent(client, now)
            if len(q) < self.per_minute:
                return 0.0
            return max(0.0, self.window_s - (now - q[0]))

    def failed(self, client: str) -> None:
        now = time.monotonic()
        with self._lock:
            self._recent(client, now).append(now)
            if len(self._failures) > 10_000:  # bound the memory a scan of addresses can take
                for key in [k for k, q in self._failures.items() if not q]:
                    del self._failures[key]
