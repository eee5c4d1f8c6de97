"""Recordings from the console: list, start, stop, download, delete (see
:mod:`backend.core.recordings` for the rules)."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Path
from fastapi.responses import FileResponse

from ...core.recordings import RecordingRefused
from ...models import RECORDING_ID_PATTERN, Recording, RecordingIn, Recordings
from ..deps import OperatorDep, RecordingsDep, ViewerDep

router = APIRouter(prefix="/recordings", tags=["recordings"])

RecordingId = Annotated[str, Path(pattern=RECORDING_ID_PATTERN, max_length=24,
                                  description="Server-made id (UTC start time).")]


def _refused(err: RecordingRefused) -> HTTPException:
    return HTTPException(err.status, str(err))


@router.get("", response_model=Recordings)
def list_recordings(recordings: RecordingsDep, _who: ViewerDep) -> Any:
    items = recordings.list()
    active = next((i.record.id for i in items if i.record.status == "recording"), None)
    return {"recordings": [i.as_dict() for i in items], "active": active,
            "free_gb": recordings.free_gb(), "min_free_gb": recordings.min_free_gb}


@router.post("", response_model=Recording, status_code=201,
             responses={409: {"description": "one is running already"},
                        507: {"description": "below console.min_free_gb"}})
def start_recording(body: RecordingIn, who: OperatorDep, recordings: RecordingsDep) -> Any:
    try:
        return recordings.start(name=body.name, note=body.note, actor=who.actor).as_dict()
    except RecordingRefused as err:
        raise _refused(err) from None


@router.post("/{rec_id}/stop", response_model=Recording)
def stop_recording(rec_id: RecordingId, who: OperatorDep, recordings: RecordingsDep) -> Any:
    try:
        return recordings.stop(rec_id, actor=who.actor).as_dict()
    except RecordingRefused as err:
        raise _refused(err) from None


@router.get("/{rec_id}/download", response_class=FileResponse,
            responses={409: {"description": "still recording"}})
def download_recording(rec_id: RecordingId, recordings: RecordingsDep,
                       _who: ViewerDep) -> FileResponse:
    try:
        rec = recordings.get(rec_id)
    except RecordingRefused as err:
        raise _refused(err) from None
    if rec.status == "recording":
        raise HTTPException(409, f"recording {rec_id} is running; stop it to download it")
    path = recordings.path_of(rec)
    if not path.is_file():
        raise HTTPException(410, f"the file of recording {rec_id} is gone")
    return FileResponse(path, media_type="application/vnd.sqlite3",
                        filename=f"lru-{rec_id}.sqlite")


@router.delete("/{rec_id}", status_code=204,
               responses={409: {"description": "still recording"}})
def delete_recording(rec_id: RecordingId, who: OperatorDep, recordings: RecordingsDep) -> None:
    try:
        recordings.delete(rec_id, actor=who.actor)
    except RecordingRefused as err:
        raise _refused(err) from None
