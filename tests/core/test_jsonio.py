"""core.jsonio: malformed, empty, non-finite, deep and overlong JSON is a ``JSONFormatError`` naming
line and column; files that are absent, directories or not UTF-8 are named."""

from __future__ import annotations

import json

import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import MANY, json_values, only_typed_errors
from core import jsonio
from core.errors import InputError, JSONFormatError


# ====================================================================== JSON
@pytest.mark.parametrize("text, line, column", [
    ('{"a": 1,}', 1, 9),
    ('{\n  "name": "x",\n  "joints": ["a" "b"]\n}', 3, 18),
    ('[1, 2\n', 2, 1),
    ('{"a": tru}', 1, 7),
    ('\n\n   }', 3, 4),
    ('{"a": 1} extra', 1, 10),
    ("{'a': 1}", 1, 2),
])
def test_malformed_json_names_line_and_column(text, line, column):
    with pytest.raises(JSONFormatError) as info:
        jsonio.loads(text, "pose.json")
    message = str(info.value)
    assert message.startswith("pose.json: ")
    assert f"line {line}" in message and f"column {column}" in message
    assert (info.value.line, info.value.column) == (line, column)
    assert info.value.source == "pose.json"


@pytest.mark.parametrize("text", ["", "   \n\t ", "NaN", '{"a": Infinity}', "[-Infinity]"])
def test_empty_and_non_finite_json(text):
    with pytest.raises(JSONFormatError) as info:
        jsonio.loads(text, "x.json")
    assert str(info.value).startswith("x.json: ")


def test_json_files(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        jsonio.load(tmp_path / "absent.json")
    with pytest.raises(InputError, match="is a directory"):
        jsonio.load(tmp_path)
    latin = tmp_path / "latin.json"
    latin.write_bytes(b'{"name": "caf\xe9"}')
    with pytest.raises(JSONFormatError, match="not UTF-8"):
        jsonio.load(latin)
    broken = tmp_path / "broken.json"
    broken.write_text('{\n "a": [1, 2,\n}')
    with pytest.raises(JSONFormatError, match=r"broken\.json: line 3, column 1"):
        jsonio.load(broken)
    good = tmp_path / "good.json"
    good.write_text(jsonio.dumps({"a": [1, 2.5, None]}))
    assert jsonio.load(good) == {"a": [1, 2.5, None]}


@pytest.mark.parametrize("value", ["3", None, True, float("nan"), [1]])
def test_finite_number_names_what(value):
    with pytest.raises(InputError, match="focal"):
        jsonio.finite_number(value, "focal")


def test_deeply_nested_json():
    with pytest.raises(JSONFormatError):
        jsonio.loads("[" * 100_000)


def test_overlong_integer_json_names_line_and_column():
    with pytest.raises(JSONFormatError) as info:
        jsonio.loads('{"u": ' + "7" * 5000 + "}")
    assert "line 1" in str(info.value) and "NaN" not in str(info.value)


JSONISH = st.text(alphabet='{}[]":,0123456789.-+eE truefalsnulNaIiy\n\t\\/u', max_size=60)


@MANY
@given(text=JSONISH | st.text(max_size=40) | json_values.map(json.dumps))
def test_fuzz_jsonio_loads(text):
    out = only_typed_errors(jsonio.loads, text, "fuzz.json")
    if isinstance(out, JSONFormatError):
        assert str(out).startswith("fuzz.json: ")
    else:
        assert out == json.loads(text)
