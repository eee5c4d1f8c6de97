"""Typed configuration: pydantic models per stage, with defaults that run with no file.

``config/*.toml`` files only override these defaults. :func:`load_config` reads one,
rejects unknown keys and bad values with a message naming the key, and returns a frozen
:class:`LruConfig`. Each area owns a module here:

* :mod:`.pipeline` — preprocess, landmarks (RANSAC), association, ICP, fusion, output;
* :mod:`.sim` — simulator defaults (sensor error models);
* :mod:`.drivers` — SICK, BNO055, IMU-over-UDP, motion telegrams, live runner;
* :mod:`.console` — the operator console (web service, auth, output gate, scene);
* :mod:`.assist` — landing and park assist (gangway model, warning horizon, sea state).

Angles in config files are degrees (the edge); code converts them once when reading a field.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import tomli_w
from pydantic import ValidationError

from ._base import ConfigError, StrictModel
from .assist import AssistConfig
from .console import ConsoleConfig
from .drivers import DriversConfig
from .pipeline import PipelineConfig
from .sim import SimConfig


class LruConfig(StrictModel):
    """Everything the LRU can be told. Every field has a working default."""

    pipeline: PipelineConfig = PipelineConfig()
    sim: SimConfig = SimConfig()
    drivers: DriversConfig = DriversConfig()
    console: ConsoleConfig = ConsoleConfig()
    assist: AssistConfig = AssistConfig()


def _format_validation_error(err: ValidationError, source: str) -> str:
    lines = [f"invalid configuration in {source}:"]
    for e in err.errors():
        key = ".".join(str(p) for p in e["loc"]) or "<root>"
        lines.append(f"  {key}: {e['msg']}")
    return "\n".join(lines)


def config_from_dict(data: dict[str, Any], source: str = "<dict>") -> LruConfig:
    """Validate a nested dict (as read from TOML) into an :class:`LruConfig`."""
    try:
        return LruConfig.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_validation_error(err, source)) from None


def load_config(path: str | Path | None = None) -> LruConfig:
    """Defaults, overridden by the TOML file at ``path`` if given."""
    if path is None:
        return LruConfig()
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise ConfigError(f"cannot read config file {p}: {err.strerror}") from None
    return config_from_toml(text, source=str(p))


def config_from_toml(text: str, source: str = "<toml>") -> LruConfig:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{source} is not valid TOML: {err}") from None
    return config_from_dict(data, source)


def config_to_toml(cfg: LruConfig) -> str:
    """The full settings in effect, as TOML (stored in recordings' ``meta.config``)."""
    return tomli_w.dumps(cfg.model_dump(mode="json", exclude_none=True))


__all__ = [
    "ConfigError",
    "LruConfig",
    "PipelineConfig",
    "SimConfig",
    "DriversConfig",
    "ConsoleConfig",
    "AssistConfig",
    "load_config",
    "config_from_dict",
    "config_from_toml",
    "config_to_toml",
]
