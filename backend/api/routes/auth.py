"""Browser login: POST /auth/login {token} sets an HttpOnly, SameSite=Strict cookie with an
expiry; POST /auth/logout ends it; GET /auth/me says who this browser is. Failed logins are
limited per client address (429 with Retry-After)."""

from __future__ import annotations

import math

from fastapi import APIRouter, HTTPException, Request, Response

from ...core.auth import SESSION_COOKIE, create_session, end_session, verify_token
from ...models import LoginIn, Me
from ..deps import ContextDep, PrincipalDep

router = APIRouter(prefix="/auth", tags=["auth"])


@router.post("/login", response_model=Me,
             responses={401: {"description": "unknown token"},
                        429: {"description": "too many failed logins"}})
def login(body: LoginIn, request: Request, response: Response, ctx: ContextDep) -> Me:
    client = request.client.host if request.client else "?"
    wait_s = ctx.limiter.blocked_for(client)
    if wait_s > 0:
        raise HTTPException(429, f"too many failed logins from {client}; try again in "
                            f"{math.ceil(wait_s)} s",
                            headers={"Retry-After": str(math.ceil(wait_s))})
    who = verify_token(ctx.store, body.token.strip())
    if who is None:
        ctx.limiter.failed(client)
        ctx.events.record("login", f"failed login from {client}", actor=None,
                          data={"client": client, "failed": True}, to_recording=False)
        raise HTTPException(401, "unknown or revoked token")
    ttl_s = ctx.settings.config.console.auth.session_ttl_s
    value, expires = create_session(ctx.store, who, ttl_s)
    response.set_cookie(
        SESSION_COOKIE, value, max_age=max(1, int(ttl_s)), expires=expires, path="/",
        httponly=True, samesite="strict", secure=request.url.scheme == "https",
    )
    ctx.events.record("login", f"{who.actor} logged in ({who.role.name}) from {client}",
                      actor=who.actor, to_recording=False)
    return Me(name=who.actor, role=who.role.name, via="cookie",
              expires_utc=expires.isoformat(timespec="seconds"),
              anonymous_read=ctx.anonymous_read)


@router.post("/logout", status_code=204)
def logout(request: Request, response: Response, ctx: ContextDep) -> None:
    value = request.cookies.get(SESSION_COOKIE)
    if value:
        end_session(ctx.store, value)
    response.delete_cookie(SESSION_COOKIE, path="/", httponly=True, samesite="strict")


@router.get("/me", response_model=Me)
def me(who: PrincipalDep, ctx: ContextDep) -> Me:
    return Me(name=who.actor, role=who.role.name if who.role else None, via=who.via,
              anonymous_read=ctx.anonymous_read)
