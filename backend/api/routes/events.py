"""GET /events?since=: the audit and event log; POST /events: an operator's note."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated

from fastapi import APIRouter, HTTPException, Query

from ...models import Event, Events, NoteIn
from ..deps import ContextDep, OperatorDep, StateStoreDep, ViewerDep

router = APIRouter(tags=["events"])


@router.get("/events", response_model=Events)
def get_events(
    store: StateStoreDep,
    _who: ViewerDep,
    since: Annotated[str | None, Query(
        max_length=40,
        description="An event id (newer events only) or an ISO-8601 UTC time.")] = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 500,
) -> Events:
    since_id = since_utc = None
    if since is not None:
        if since.isdigit():
            since_id = int(since)
        else:
            try:
                parsed = datetime.fromisoformat(since.replace("Z", "+00:00"))
            except ValueError:
                raise HTTPException(422, [{"loc": ["query", "since"], "type": "value_error",
                                           "msg": "since must be an event id or an ISO-8601 "
                                           "time"}]) from None
            if parsed.tzinfo is None:
                raise HTTPException(422, [{"loc": ["query", "since"], "type": "value_error",
                                           "msg": "since needs a time zone (e.g. Z)"}])
            since_utc = parsed.isoformat(timespec="microseconds")
    records = store.events(since_id=since_id, since_utc=since_utc, limit=limit)
    events = [Event(**r.as_dict()) for r in records]
    last = events[-1].id if events else since_id
    return Events(events=events, last_id=last)


@router.post("/events", response_model=Event, status_code=201)
def add_note(body: NoteIn, who: OperatorDep, ctx: ContextDep) -> Event:
    record = ctx.events.record("note", body.message, actor=who.actor, data=body.data)
    return Event(**record.as_dict())
