"""A signalling NaN in a model's float tables (a vertex position, a bone offset) is the reader's
own error naming the byte, not a numpy warning on the way there."""

import struct
import warnings

import pytest

from preview.errors import ModelFormatError
from preview.model.read import read_model
from support.gamefiles import hand_container, hand_mdb

SIGNALLING_NAN = struct.pack("<I", 0x7F800001)     # exponent all ones, quiet bit clear, payload 1
MARK = struct.pack("<f", 12345.0)


def with_signalling_nan(data: bytes) -> bytes:
    at = data.index(MARK)
    return data[:at] + SIGNALLING_NAN + data[at + 4:]


@pytest.mark.parametrize("where", ["vertex", "bone"])
def test_a_signalling_nan_is_the_readers_error(where):
    bones = [(0.0, 0.0, 0.0, -1), (12345.0 if where == "bone" else 0.0, 1.0, 0.0, 0)]
    vertices = [(12345.0 if where == "vertex" else 0.0, 0.0, 0.0, 0), (1.0, 0.0, 0.0, 0), (0.0, 1.0, 0.0, 0)]
    data = with_signalling_nan(hand_container([hand_mdb(bones, vertices)]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")               # a numpy RuntimeWarning here was the bug
        with pytest.raises(ModelFormatError, match="not finite") as caught:
            read_model(data, file="snan.md")
    assert caught.value.offset == data.index(SIGNALLING_NAN)            # the float itself
