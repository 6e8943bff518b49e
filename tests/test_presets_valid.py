"""Every shipped preset obeys the preset schema: a load of one does not validate it (that would
import jsonschema into every command), so this test does, and a preset given by path still is."""

from __future__ import annotations

import tomllib

import pytest

from styletex_usd.config import available_presets, is_shipped_preset, load_preset, validate_with_schema
from styletex_usd.errors import InputError
from styletex_usd.paths import PIPELINES_DIR


@pytest.mark.parametrize("name", available_presets())
def test_each_shipped_preset_obeys_the_schema(name):
    path = PIPELINES_DIR / f"{name}.toml"
    assert is_shipped_preset(path)
    validate_with_schema(tomllib.loads(path.read_text(encoding="utf-8")), "preset.schema.json", what=name)


def test_a_preset_of_ones_own_is_validated_at_load(tmp_path):
    own = tmp_path / "mine.toml"
    own.write_text(
        (PIPELINES_DIR / "default.toml")
        .read_text(encoding="utf-8")
        .replace("resolution = 1024", "resolution = 'big'", 1)
    )
    assert not is_shipped_preset(own)
    with pytest.raises(InputError, match="field 'bake/resolution'"):
        load_preset(str(own))
