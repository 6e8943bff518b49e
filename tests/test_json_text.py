"""styletex_usd.io.json_text.dumps writes exactly json.dumps(value, indent=2)."""

import json
import math

import pytest

from styletex_usd.io.json_text import dumps

VALUES = [
    {},
    [],
    (),
    "",
    0,
    None,
    True,
    {"a": [], "b": {}, "c": [{}], "d": [[], [[]]]},
    {"name": 'caf\u00e9 \u2603 "quoted" \\ tab\t nl\n \x00 \U0001f600', "n": -12, "big": 10**30},
    [0.1, -0.0, 1e300, 1.5e-7, 3.0, math.nan, math.inf, -math.inf],
    {7: "int key", 2.5: "float key", True: "bool key", None: "none key", "s": (1, (2, 3))},
    {"nested": {"deeper": {"deepest": [1, [2, [3, {"x": None, "y": False}]]]}}},
    [True, False, None, "x", 1, {"k": "v"}],
]


@pytest.mark.parametrize("value", VALUES, ids=range(len(VALUES)))
def test_same_text_as_json_dumps(value):
    assert dumps(value) == json.dumps(value, indent=2)


def test_int_and_float_subclasses_written_as_json_writes_them():
    import enum

    class Count(enum.IntEnum):
        ONE = 1

    class Ratio(float):
        def __repr__(self):  # json reads float.__repr__, not the subclass's
            return "ratio"

    value = {"count": Count.ONE, "ratio": Ratio(0.5), Count.ONE: "enum key"}
    assert dumps(value) == json.dumps(value, indent=2)


def test_what_json_cannot_encode_raises_as_json_does():
    with pytest.raises(TypeError):
        dumps({"path": object()})
    with pytest.raises(TypeError):
        dumps({(1, 2): "tuple key"})
