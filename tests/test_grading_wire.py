"""The plain-data wire between the judge and the student kernel keeps shapes and types.

The judge's decoder trusts nothing: every failure is a ``WireError``, checked before
anything is allocated.
"""

import base64
import io
import json

import numpy as np
import pytest

from labkit.grading import _harness, _oracle_client, wire

ENC, DEC, REJECT = _harness._codec(np)


@pytest.mark.parametrize(
    "value",
    [
        np.float64(2.5),  # a numpy scalar (0-d), as `(a / b) * np.radians(x)` gives
        np.array(3.0),  # an explicit 0-d array
        np.arange(6.0).reshape(2, 3).T,  # a non-contiguous view
        (np.eye(3), 1.5, [1, 2]),
        {"K": np.eye(3), "rms": 0.25},
    ],
)
def test_kernel_encoding_round_trips_through_the_judge_decoder(value):
    got = wire.decode(ENC(value, 0, [10**6]))
    expected = value
    if isinstance(value, dict):
        assert set(got) == set(value)
        got, expected = list(got.values()), list(value.values())
    if isinstance(expected, (tuple, list)):
        assert type(got) is type(expected) and len(got) == len(expected)
        pairs = zip(got, expected, strict=True)
    else:
        pairs = [(got, expected)]
    for g, e in pairs:
        assert np.shape(g) == np.shape(e)
        np.testing.assert_array_equal(g, e)


def test_objects_are_rejected_in_the_kernel():
    class Liar:
        def __eq__(self, other):
            return True

    with pytest.raises(REJECT, match="not plain data"):
        ENC(Liar(), 0, [10**6])
    with pytest.raises(REJECT, match="dtype"):
        ENC(np.array([Liar()], dtype=object), 0, [10**6])


def _npy_header(shape, dtype="<f8"):
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": dtype, "fortran_order": False, "shape": shape}
    )
    return base64.b64encode(buf.getvalue()).decode()  # the header alone: no data


@pytest.mark.parametrize(
    ("node", "match"),
    [
        ({"t": "float", "v": 10**400}, "too large"),
        ({"t": "nd", "npy": _npy_header((2**45,))}, "too many elements"),
        ({"t": "nd", "npy": _npy_header((3,))}, "does not match its header"),
        ({"t": "nd", "npy": _npy_header((3,), "|O")}, "not a numeric"),
        ({"t": "nd", "npy": "!!!"}, "base64"),
        ({"t": "obj", "c": "os:system", "v": {}}, "malformed"),
    ],
)
def test_hostile_values_are_wire_errors(node, match):
    with pytest.raises(wire.WireError, match=match):
        wire.decode(node)


def test_hostile_json_is_a_wire_error():
    with pytest.raises(wire.WireError):
        wire.loads("[" * 100_000 + "]" * 100_000)
    with pytest.raises(wire.WireError):
        wire.loads(json.dumps({"t": "float", "v": 1}).replace("1", "1" * 5000))


def test_oracle_values_carry_labkit_objects_and_nothing_else():
    import datetime as dt

    from labkit.models import BrownConrady, PinholeCamera

    cam = PinholeCamera(500.0, 510.0, 320.0, 240.0, distortion=BrownConrady(k1=0.1))
    when = dt.datetime(2012, 2, 1, 10, tzinfo=dt.timezone.utc)
    value = (cam, when, np.array(["Vega", "Deneb"]), PinholeCamera)
    node = json.loads(json.dumps(wire.encode(value, objects=True)))
    got = wire.decode(node, objects=True)
    assert got[0] == cam and got[1] == when and list(got[2]) == ["Vega", "Deneb"]
    assert got[3] is PinholeCamera
    # the sandbox's encoder speaks the same language
    assert wire.decode(_oracle_client._enc(value), objects=True)[0] == cam
    with pytest.raises(wire.WireError):
        wire.decode(node)  # objects only where the caller allows them
    with pytest.raises(wire.WireError, match="not a labkit class"):
        wire.decode({"t": "cls", "c": "subprocess:Popen"}, objects=True)
