"""Transcription specs: labels, defaults, grids and the errors for bad ones."""

import pytest

from ocpkit.bench import grid, make_transcription, method_label, normalize_spec, parse_method
from ocpkit.ocp import MultipleShooting


@pytest.mark.parametrize(
    "label, spec",
    [
        ("ms-euler", {"method": "ms", "integrator": "euler"}),
        ("ms-rk4x4", {"method": "ms", "integrator": "rk4", "substeps": 4}),
        ("ms", {"method": "ms"}),
        ("ss-rk4", {"method": "ss", "integrator": "rk4"}),
        ("dc-radau3", {"method": "dc", "scheme": "radau", "degree": 3}),
        ("dc-legendre5", {"method": "dc", "scheme": "legendre", "degree": 5}),
        ("dc4", {"method": "dc", "degree": 4}),
        ("MS-Euler", {"method": "ms", "integrator": "euler"}),
    ],
)
def test_parse_method(label, spec):
    assert parse_method(label) == spec


@pytest.mark.parametrize(
    "spec, label",
    [
        ({"method": "ms", "N": 5}, "ms-rk4"),
        ({"method": "ms", "integrator": "euler", "substeps": 3, "N": 5}, "ms-eulerx3"),
        ({"method": "dc", "N": 5}, "dc-radau3"),
        ({"method": "ss", "integrator": "cvodes", "N": 5}, "ss-cvodes"),
        ({"method": "dc", "degree": 2, "mesh": [0.5, 0.5], "N": 2}, "dc-radau2+mesh=[0.5, 0.5]"),
    ],
)
def test_method_label(spec, label):
    assert method_label(spec) == label
    base = {k: v for k, v in spec.items() if k not in ("N", "mesh")}
    if "mesh" not in spec:
        assert normalize_spec({**parse_method(label), "N": 5}) == normalize_spec({**base, "N": 5})


def test_normalize_fills_defaults_so_equal_choices_have_equal_specs():
    assert normalize_spec({"method": "ms", "N": 10}) == normalize_spec(
        {"N": 10, "substeps": 1, "integrator": "rk4", "method": "ms"}
    )
    assert normalize_spec({"method": "dc", "N": 3}) == {
        "method": "dc", "N": 3, "scheme": "radau", "degree": 3}


@pytest.mark.parametrize(
    "spec, exc, match",
    [
        ({"method": "xx", "N": 5}, ValueError, "`method`.*ms, ss, dc.*'xx'"),
        ({"method": "ms"}, ValueError, "no `N`"),
        ({"method": "ms", "N": 0}, ValueError, "`N` must be >= 1"),
        ({"method": "ms", "N": 2.5}, TypeError, "`N` must be an integer"),
        ({"method": "ms", "N": 5, "mesh": object()}, TypeError, "JSON"),
        ([("method", "ms")], TypeError, "mapping"),
    ],
)
def test_bad_specs(spec, exc, match):
    with pytest.raises(exc, match=match):
        normalize_spec(spec)


def test_bad_label():
    with pytest.raises(ValueError, match="`method` 'rk4' is not a method label"):
        parse_method("rk4")


def test_grid_is_methods_times_meshes_without_duplicates():
    specs = grid(["ms-euler", "ms-euler", {"method": "dc", "degree": 2}], [10, 20])
    assert [(s["method"], s.get("integrator", s.get("degree")), s["N"]) for s in specs] == [
        ("ms", "euler", 10), ("ms", "euler", 20), ("dc", 2, 10), ("dc", 2, 20)
    ]


def test_make_transcription_builds_the_named_class():
    tr = make_transcription({"method": "ms", "integrator": "euler", "N": 7})
    assert isinstance(tr, MultipleShooting)
    assert tr.N == 7


def test_make_transcription_passes_the_constructor_error_on():
    with pytest.raises((ValueError, TypeError), match="nope"):
        make_transcription({"method": "ms", "integrator": "nope", "N": 7})
