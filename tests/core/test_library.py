"""core.model.library: ``load_model`` by preset name or file; every preset survives JSON."""

from __future__ import annotations

import numpy as np
import pytest

from core import Model, load_model, preset_names
from core.errors import JSONFormatError, ModelError


def test_unknown_preset_or_file_is_named(tmp_path):
    with pytest.raises(ModelError, match="'stick_insect'"):
        load_model("stick_insect")
    bad = tmp_path / "model.json"
    bad.write_text('{"name": "x",\n "joints": [}\n')
    with pytest.raises(JSONFormatError) as info:
        load_model(str(bad))
    assert str(bad) in str(info.value) and "line 2" in str(info.value)


# ======================================================================= 11. model JSON
@pytest.mark.parametrize("name", preset_names())
def test_preset_json_round_trip(name, tmp_path):
    m = load_model(name)
    data = m.to_dict()
    assert Model.from_dict(data).to_dict() == data
    path = tmp_path / f"{name}.json"
    m.save(path)
    again = load_model(str(path))
    assert again.to_dict() == data
    np.testing.assert_array_equal(again.depth_matrix, m.depth_matrix)
    np.testing.assert_array_equal(again.image_matrix, m.image_matrix)
