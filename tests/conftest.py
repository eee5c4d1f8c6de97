"""Fixtures every test folder may use: the rig, the default configs and standard scenes.

The helpers they are built on live in the ``tests.helpers`` package (imported by its full
name; ``pythonpath = ["."]`` in pyproject.toml puts the repository root on the path)."""

from __future__ import annotations

import pytest

from lru_core.config.pipeline import PipelineConfig
from lru_core.types import Mount, Rig, default_rig
from tests.helpers.scan_scenes import Pillar, Scene, Wall, pillar_field_scene


@pytest.fixture(scope="session")
def rig() -> Rig:
    """The default rig (horizontal and vertical LMS511, one IMU)."""
    return default_rig()


@pytest.fixture(scope="session")
def horizontal_mount(rig: Rig) -> Mount:
    return rig.scanners["horizontal"]


@pytest.fixture(scope="session")
def pipeline_config() -> PipelineConfig:
    """The built-in pipeline defaults (no TOML)."""
    return PipelineConfig()


@pytest.fixture(scope="session")
def pillar_field() -> Scene:
    """Pillars in front of a wall (:func:`~tests.helpers.scan_scenes.pillar_field_scene`)."""
    return pillar_field_scene()


@pytest.fixture(scope="session")
def wall_and_pillars() -> Scene:
    """A 16 m wall at 11 m and two thesis-size pillars in front of it."""
    return Scene([Wall(11.0, -8.0, 11.0, 8.0), Pillar(8.3, 1.4, 0.19), Pillar(8.5, -1.2, 0.165)])
