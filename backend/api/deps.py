"""Annotated dependencies of the routes: the context, the session, the store, the caller.

A route states the least role it needs::

    @router.put("/boxes")
    def put_boxes(body: BoxesIn, who: OperatorDep, session: SessionDep): ...

Credentials: ``Authorization: Bearer <token>``, the browser's login cookie, or (WebSocket
only, where browsers cannot set headers) ``?token=``. No credentials: anonymous, which may
read on a loopback bind or with ``console.auth.anonymous_read``. Wrong credentials are 401
even where anonymous reads are allowed: a client with a bad token should hear about it.
"""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import Depends, HTTPException, Request, WebSocket, status
from starlette.requests import HTTPConnection

from ..core.auth import ANONYMOUS, SESSION_COOKIE, Principal, Role, verify_session, verify_token
from ..core.context import ConsoleContext
from ..core.recordings import Recordings
from ..core.state_store import StateStore


def get_context(conn: HTTPConnection) -> ConsoleContext:
    return conn.app.state.console


ContextDep = Annotated[ConsoleContext, Depends(get_context)]


def get_session(ctx: ContextDep) -> Any:
    if ctx.session is None:
        raise HTTPException(status.HTTP_503_SERVICE_UNAVAILABLE, "the console is starting")
    return ctx.session


SessionDep = Annotated[Any, Depends(get_session)]


def get_store(ctx: ContextDep) -> StateStore:
    return ctx.store


StateStoreDep = Annotated[StateStore, Depends(get_store)]


def get_recordings(ctx: ContextDep) -> Recordings:
    return ctx.recordings


RecordingsDep = Annotated[Recordings, Depends(get_recordings)]


def _unauthorized(message: str) -> HTTPException:
    return HTTPException(status.HTTP_401_UNAUTHORIZED, message,
                         headers={"WWW-Authenticate": "Bearer"})


def principal_of(conn: HTTPConnection, ctx: ConsoleContext) -> Principal:
    """Who is calling (401 for credentials that are wrong or expired)."""
    header = conn.headers.get("authorization")
    if header:
        scheme, _, token = header.partition(" ")
        if scheme.lower() != "bearer" or not token.strip():
            raise _unauthorized("Authorization must be 'Bearer <token>'")
        who = verify_token(ctx.store, token.strip())
        if who is None:
            raise _unauthorized("unknown or revoked token")
        return who
    if isinstance(conn, WebSocket) and (token := conn.query_params.get("token")):
        who = verify_token(ctx.store, token)
        if who is None:
            raise _unauthorized("unknown or revoked token")
        return who
    cookie = conn.cookies.get(SESSION_COOKIE)
    if cookie:
        who = verify_session(ctx.store, cookie)
        if who is None:
            raise _unauthorized("the login has expired or was ended; log in again")
        return who
    return ANONYMOUS


def get_principal(request: Request, ctx: ContextDep) -> Principal:
    return principal_of(request, ctx)


PrincipalDep = Annotated[Principal, Depends(get_principal)]


def require(role: Role):
    """A dependency that lets ``role`` and above through (viewer: anonymous too where
    anonymous reads are allowed)."""

    def check(request: Request, ctx: ContextDep) -> Principal:
        who = principal_of(request, ctx)
        return check_role(who, role, ctx)

    check.__name__ = f"require_{role.name}"
    return check


def check_role(who: Principal, role: Role, ctx: ConsoleContext) -> Principal:
    if who.at_least(role):
        return who
    if who.role is None:
        if role == Role.viewer and ctx.anonymous_read:
            return who
        raise _unauthorized(f"this needs the {role.name} role: send a token "
                            "(Authorization: Bearer ...) or log in")
    raise HTTPException(status.HTTP_403_FORBIDDEN,
                        f"{who.actor} has the {who.role.name} role; this needs {role.name}")


ViewerDep = Annotated[Principal, Depends(require(Role.viewer))]
OperatorDep = Annotated[Principal, Depends(require(Role.operator))]
ControlDep = Annotated[Principal, Depends(require(Role.control))]
