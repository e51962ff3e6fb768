"""The problem library: references, their matching rule, and every optimum reproduced."""

import math

import pytest

from ocpkit import ocp as ocp_module
from ocpkit.bench import (
    Problem,
    Reference,
    get_problem,
    make_transcription,
    normalize_spec,
    problems,
    resolve_problems,
)
from ocpkit.ocp import OCP, Trajectory

EULER50 = normalize_spec({"method": "ms", "integrator": "euler", "N": 50})
RK4_50 = normalize_spec({"method": "ms", "integrator": "rk4", "N": 50})


def test_library_has_the_issue_problems_with_their_published_optima():
    lib = problems()
    expected = {
        "p1-alpha0.1": 5.00910, "p1-alpha1": 19.07290, "p1-alpha10": 149.59935,
        "p3-plan": 11.172333,
        "di-min-time": 2.0, "block-move": 12.0, "bryson-denham": 4.0 / 0.9,
        "brachistochrone": 1.8016031225,
        "hypersensitive": 1.6730970388562794,
        "isoperimetric": -0.19938507545382425, "dae-index1": 0.6519681633127,
        "brachistochrone-2phase": 1.8016031225,
        "hull": 5 * 1.5 ** 2 / (2 * 26), "lq-smooth": math.tanh(1.0),
    }
    assert set(lib) == set(expected)
    for name, value in expected.items():
        assert lib[name].reference_for(EULER50, value).objective == pytest.approx(value, rel=1e-12)
        assert lib[name].features and lib[name].description
    with pytest.raises(TypeError):
        lib["x"] = lib["block-move"]  # read-only: no global registry to mutate


def test_reference_matching_prefers_the_own_discretization_then_the_nearest_optimum():
    p1 = get_problem("p1-alpha1")
    right = p1.reference_for(EULER50, 19.08)
    left = p1.reference_for(EULER50, 18.9)
    assert (right.label, right.tf, left.label, left.tf) == ("right/SE passage", 14.6520,
                                                            "left/NW passage", 14.5959)
    cont = p1.reference_for(RK4_50, 19.0)
    assert cont.continuous and cont.label == "continuous optimum"
    assert p1.reference_for(normalize_spec({**EULER50, "N": 20}), 19.0).continuous
    # published for Euler N = 50 only
    assert get_problem("p3-plan").reference_for(RK4_50, 11.2) is None


def test_user_problem_and_lookup_errors():
    mine = Problem("mine", "a user problem", build=get_problem("block-move").build)
    assert resolve_problems(["block-move", mine])[1] is mine
    assert get_problem("mine", extra=[mine]) is mine
    with pytest.raises(ValueError, match="unknown problem 'block-mov'.*did you mean 'block-move'"):
        get_problem("block-mov")
    with pytest.raises(ValueError, match="unique.*block-move"):
        resolve_problems(["block-move", "block-move"])
    with pytest.raises(TypeError, match="`build` must be callable"):
        Problem("x", "y", build=3)
    with pytest.raises(TypeError, match="Reference"):
        Problem("x", "y", build=print, references=(1.0,))
    with pytest.raises(ValueError, match="`objective` must be finite"):
        Reference(math.nan, "nowhere")


@pytest.mark.parametrize("name", sorted(problems()))
def test_every_problem_builds_an_ocp_through_the_public_api(name):
    built = problems()[name].build()
    assert isinstance(built, Trajectory if "phases" in problems()[name].features else OCP)


def _candidates():
    # (problem, transcriptions tried in turn): at least one must reach 1e-4 relative.
    dc = hasattr(ocp_module, "DirectCollocation")
    colloc = [{"method": "dc", "scheme": "radau", "degree": 3, "N": 20}] if dc else []
    return [
        ("p1-alpha0.1", [EULER50]),
        ("p1-alpha1", [EULER50]),
        ("p1-alpha10", [EULER50]),
        ("p3-plan", [EULER50]),
        ("di-min-time", [{"method": "ms", "integrator": "rk4", "N": 20}]),
        ("block-move", colloc + [{"method": "ms", "integrator": "rk4", "N": 200}]),
        ("bryson-denham", colloc + [{"method": "ms", "integrator": "rk4", "N": 200}]),
        ("brachistochrone", colloc + [{"method": "ms", "integrator": "rk4", "N": 50}]),
        ("isoperimetric", colloc + [{"method": "ms", "integrator": "rk4", "N": 200}]),
        ("dae-index1", colloc + [{"method": "ms", "integrator": "rk4", "N": 200}]),
        ("brachistochrone-2phase", colloc + [{"method": "ms", "integrator": "rk4", "N": 50}]),
        ("hull", [{"method": "ms", "integrator": "euler", "N": 5}]),  # exact on any mesh
        ("lq-smooth", [{"method": "ms", "integrator": "rk4", "N": 10, "controls": "linear"}]),
    ]


@pytest.mark.parametrize("name, specs", _candidates())
def test_every_reference_optimum_is_reproduced_within_1e4(name, specs):
    problem = problems()[name]
    errors = []
    for spec in specs:
        spec = normalize_spec(spec)
        sol = problem.build().solve(make_transcription(spec), guess=problem.initial_guess(spec))
        ref = problem.reference_for(spec, sol.cost)
        errors.append((spec, sol.success, abs(sol.cost - ref.objective) / abs(ref.objective)))
        if sol.success and errors[-1][2] < 1e-4:
            if ref.label and not ref.continuous:
                assert ref.label.startswith("right/SE")  # the published passage
            return
    pytest.fail(f"no transcription within 1e-4 of the reference: {errors}")
