"""Configuration of bounding boxes, de-skew and levelling of scan points (thesis 4.2)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Annotated, Any, Literal

import tomli_w
from pydantic import Field, TypeAdapter, ValidationError, field_validator, model_validator

from ._base import ConfigError, StrictModel

BOX_LIMIT_M = 80.0
"""No box bound lies farther than the LMS511's range from the scanner, m."""
BOX_MIN_EXTENT_M = 0.3
"""A box side shorter than this holds no usable landmark (and is a typo), m."""
MAX_BOXES = 16
"""Boxes per scanner (include and exclude together)."""


class ScanBox(StrictModel):
    """One axis-aligned box in a scanner's levelled 2-D plane.

    The first axis is x (forward); the second is y for a horizontal scanner and z for a
    vertical one. ``frame = "vessel"``: relative to the scanner's levelled plane, turning with
    the vessel's heading (the static box of thesis 4.2.2). ``frame = "target"``: fixed in L
    (relative to the reference position), so it follows the target as the vessel moves (the
    thesis's dynamic box). A point is kept when it lies in at least one ``include`` box and in
    no ``exclude`` ("blanking") box. Default: the 20 m requirement of table 2.2,
    ``[6.5, 20] × [−15, 15]`` m, vessel-fixed include.
    """

    kind: Literal["include", "exclude"] = Field(
        "include", description="'include' keeps the points inside; 'exclude' blanks them."
    )
    frame: Literal["vessel", "target"] = Field(
        "vessel",
        description="'vessel': fixed to the scanner's levelled plane; 'target': fixed in L.",
    )
    x_min_m: float = Field(6.5, description="Lower bound of x (forward), m.")
    x_max_m: float = Field(20.0, description="Upper bound of x (forward), m.")
    second_min_m: float = Field(-15.0, description="Lower bound of the second axis (y or z), m.")
    second_max_m: float = Field(15.0, description="Upper bound of the second axis (y or z), m.")
    name: str | None = Field(None, max_length=64, description="Operator's label, optional.")

    @field_validator("x_min_m", "x_max_m", "second_min_m", "second_max_m")
    @classmethod
    def _finite_within_range(cls, value: float) -> float:
        if not math.isfinite(value):
            raise ValueError("must be a finite number of metres")
        if abs(value) > BOX_LIMIT_M:
            raise ValueError(f"must lie within ±{BOX_LIMIT_M:g} m (the scanner's range)")
        return value

    @model_validator(mode="after")
    def _ordered(self) -> "ScanBox":
        for lo, hi in (("x_min_m", "x_max_m"), ("second_min_m", "second_max_m")):
            a, b = getattr(self, lo), getattr(self, hi)
            if not a < b:
                raise ValueError(f"{lo} ({a:g}) must be smaller than {hi} ({b:g})")
            if b - a < BOX_MIN_EXTENT_M:
                raise ValueError(
                    f"{lo}..{hi} spans {b - a:g} m; a box side must be at least "
                    f"{BOX_MIN_EXTENT_M:g} m"
                )
        return self

    def as_tuple(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, second_min, second_max)`` in metres."""
        return (self.x_min_m, self.x_max_m, self.second_min_m, self.second_max_m)


class BoundingBox(StrictModel):
    """Deprecated single box (the key ``box``): read as one vessel-fixed include
    :class:`ScanBox`. Its defaults are the thesis's ``[6.5, 13] × [−15, 15]`` m (table 4.1),
    so an old file that sets only some bounds keeps its meaning."""

    x_min_m: float = Field(6.5, description="Lower bound of x (forward), m.")
    x_max_m: float = Field(13.0, description="Upper bound of x (forward), m.")
    second_min_m: float = Field(-15.0, description="Lower bound of the second axis (y or z), m.")
    second_max_m: float = Field(15.0, description="Upper bound of the second axis (y or z), m.")

    def to_scan_box(self) -> ScanBox:
        return ScanBox(
            x_min_m=self.x_min_m, x_max_m=self.x_max_m,
            second_min_m=self.second_min_m, second_max_m=self.second_max_m,
        )

    def as_tuple(self) -> tuple[float, float, float, float]:
        return self.to_scan_box().as_tuple()


def _check_box_list(boxes: list[ScanBox]) -> list[ScanBox]:
    if not any(b.kind == "include" for b in boxes):
        raise ValueError("needs at least one include box (without one every point is dropped)")
    return boxes


BoxList = Annotated[list[ScanBox], Field(min_length=1, max_length=MAX_BOXES)]


def _box_alias(data: Any) -> Any:
    """Map the deprecated ``box`` key to ``boxes = [that box]``."""
    if not isinstance(data, Mapping) or data.get("box") is None:
        return data
    data = dict(data)
    old = data.pop("box")
    if data.get("boxes") is not None:
        raise ValueError("give either 'boxes' or the deprecated 'box', not both")
    if isinstance(old, BoundingBox):
        old = old.model_dump()
    try:
        data["boxes"] = [BoundingBox.model_validate(old).to_scan_box()]
    except ValidationError as err:
        msg = str(err.errors()[0]["msg"]).removeprefix("Value error, ")
        raise ValueError(f"box (deprecated, read as one include box): {msg}") from None
    return data


class ScannerPreprocessConfig(StrictModel):
    """Per-scanner overrides, keyed by the scanner's name in the rig."""

    boxes: BoxList | None = Field(
        None, description="This scanner's boxes; None uses the common `boxes`."
    )
    projection: Literal["auto", "xy", "xz"] = Field(
        "auto",
        description=(
            "Levelled plane the scanner's points are projected to: 'xy' (horizontal scanner), "
            "'xz' (vertical scanner), or 'auto' to derive it from the mount (scan-plane normal "
            "closest to B's z gives 'xy', closest to y gives 'xz')."
        ),
    )

    @model_validator(mode="before")
    @classmethod
    def _read_old_box(cls, data: Any) -> Any:
        return _box_alias(data)

    @field_validator("boxes")
    @classmethod
    def _has_include(cls, value: list[ScanBox] | None) -> list[ScanBox] | None:
        return value if value is None else _check_box_list(value)


class PreprocessConfig(StrictModel):
    """Settings for bounding boxes, de-skew and levelling of scan points."""

    boxes: BoxList = Field(
        default_factory=lambda: [ScanBox()],
        description=(
            "Include and exclude boxes (thesis 4.2.2) used by every scanner without its own, "
            f"at most {MAX_BOXES}. The deprecated key `box` (one table) is read as one "
            "vessel-fixed include box."
        ),
    )
    scanners: dict[str, ScannerPreprocessConfig] = Field(
        default_factory=dict, description="Per-scanner overrides (boxes, projection)."
    )
    min_range_m: float = Field(
        0.3, ge=0.0, description="Returns closer than this are dropped (window dirt), m."
    )
    max_range_m: float = Field(
        80.0, gt=0.0, description="Returns farther than this are dropped (LMS511 limit), m."
    )
    deskew: bool = Field(
        True,
        description=(
            "Move each beam to the scan's first-beam time using the estimated velocity and "
            "angular rate (the ~21 ms mirror sweep; ~2 cm at 1 m/s)."
        ),
    )
    level: bool = Field(
        True,
        description=(
            "Rotate points by the estimated roll/pitch/yaw before projecting to the plane. "
            "False reproduces the thesis (points used as measured in the scanner plane)."
        ),
    )
    dynamic_box: bool = Field(
        False,
        description=(
            "Also keep only points inside a box fixed to the target (thesis 4.2.2): the "
            "reference landmarks' extent in L grown by `dynamic_box_margin_m`, so that the "
            "box follows the estimated vessel motion."
        ),
    )
    dynamic_box_margin_m: float = Field(
        1.0, gt=0.0, description="Margin added around the landmark map for the dynamic box, m."
    )

    @model_validator(mode="before")
    @classmethod
    def _read_old_box(cls, data: Any) -> Any:
        return _box_alias(data)

    @field_validator("boxes")
    @classmethod
    def _has_include(cls, value: list[ScanBox]) -> list[ScanBox]:
        return _check_box_list(value)

    def boxes_for(self, scanner: str) -> tuple[ScanBox, ...]:
        """The boxes in effect for ``scanner``."""
        override = self.scanners.get(scanner)
        if override is not None and override.boxes is not None:
            return tuple(override.boxes)
        return tuple(self.boxes)

    def projection_for(self, scanner: str) -> str:
        """'auto', 'xy' or 'xz' for ``scanner``."""
        override = self.scanners.get(scanner)
        return override.projection if override is not None else "auto"


_BOX_LIST_ADAPTER = TypeAdapter(BoxList)


def validate_boxes(boxes: Sequence[ScanBox | Mapping[str, Any]], key: str = "boxes") -> tuple[
    ScanBox, ...
]:
    """``boxes`` (ScanBox or dicts, e.g. from a request) checked like the config file's.

    Raises :class:`ConfigError` whose lines name the key (``boxes.2.x_max_m: ...``).
    """
    items = [b.model_dump() if isinstance(b, ScanBox) else b for b in boxes]
    try:
        return tuple(_check_box_list(_BOX_LIST_ADAPTER.validate_python(items)))
    except ValidationError as err:
        lines = [f"invalid {key}:"]
        for e in err.errors():
            loc = ".".join(str(p) for p in (key, *e["loc"]))
            lines.append(f"  {loc}: {e['msg']}")
        raise ConfigError("\n".join(lines)) from None
    except ValueError as err:
        raise ConfigError(f"invalid {key}: {err}") from None


def boxes_to_toml(boxes: Mapping[str, Sequence[ScanBox]]) -> str:
    """The boxes per scanner as a TOML override file in the config format
    (``[[pipeline.preprocess.scanners.<name>.boxes]]`` tables), loadable with ``--config``."""
    scanners = {
        name: {"boxes": [b.model_dump(mode="json", exclude_none=True) for b in bs]}
        for name, bs in boxes.items()
    }
    return tomli_w.dumps({"pipeline": {"preprocess": {"scanners": scanners}}})
