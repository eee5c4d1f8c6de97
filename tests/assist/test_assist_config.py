"""[assist] config: thesis ranges by default, amber at 10 % of range, errors name the key."""

from __future__ import annotations

import pytest

from lru_core.config import ConfigError, LruConfig, config_from_toml


def test_defaults_are_the_l_type_v4_ranges():
    g = LruConfig().assist.gangway
    assert (g.telescope_m, g.luff_deg, g.slew_deg, g.roll_deg) == (
        (6.5, 11.5), (-30.0, 30.0), (-45.0, 45.0), (-20.0, 20.0)
    )
    assert [g.amber(j) for j in ("telescope", "luff", "slew", "roll")] == [0.5, 6.0, 9.0, 4.0]
    assert LruConfig().assist.warn_s == 10.0 and LruConfig().assist.sea_window_s == 1200.0
    for field in ("slew_axis_position_m", "luff_pivot_height_m", "telescope_rate_m_s",
                  "luff_rate_deg_s", "slew_rate_deg_s", "roll_rate_deg_s"):
        assert "Assumed" in type(g).model_fields[field].description


def test_toml_overrides_and_explicit_amber():
    cfg = config_from_toml('[assist]\nwarn_s = 15\n[assist.gangway]\nslew_amber_deg = 5.0\n')
    assert cfg.assist.warn_s == 15.0 and cfg.assist.gangway.amber("slew") == 5.0


@pytest.mark.parametrize(
    "toml, key",
    [
        ("[assist.gangway]\nluff_deg = [10, -10]\n", "luff_deg"),
        ("[assist.gangway]\ntelescope_m = [0.0, 11.5]\n", "telescope_m"),
        ("[assist.gangway]\nroll_amber_deg = 25.0\n", "roll_amber_deg"),
        ("[assist.gangway]\nslew_rate_deg_s = 0\n", "assist.gangway.slew_rate_deg_s"),
        ("[assist]\nwarn_s = -1\n", "assist.warn_s"),
        ("[assist]\npredictor = 'crystal_ball'\n", "assist.predictor"),
        ("[assist]\nwarm_s = 10\n", "assist.warm_s"),
    ],
)
def test_bad_values_are_rejected_naming_the_key(toml, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        config_from_toml(toml)
