"""The design registry: objective and constraint types are registered functions; problems compile lazily.

References: a user-registered objective against the built-in it restates (the same band-rule RMS through
another path, to 1e-12), and a user-registered constraint against the static deflection m·g/k of the
seed wagon's secondary spring computed by hand.
"""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import jax.numpy as jnp
import numpy as np
import pytest

import trackopt
from trackopt.design import CONSTRAINTS, OBJECTIVES, problem, register_constraint, register_objective
from trackopt.design.constraints import StaticDeflection


def _design(objective, constraints=()):
    return {"variables": {"K_w": {"min": "750 kN/m", "max": "3000 kN/m"}}, "objective": objective,
            "constraints": list(constraints), "frequencies": {"min": "0.1 Hz", "max": "30 Hz", "points": 256}}


def test_builtin_types_are_registered():
    assert {"peak_transmissibility", "rms", "sperling", "wb_rms", "wd_rms", "wf_rms", "periodic_response",
            "parameter"} <= set(OBJECTIVES)
    assert {"resonance_avoidance", "frequency_window", "min_damping_ratio", "static_deflection", "rms_travel",
            "travel_envelope", "wheel_load_ratio", "stability", "critical_speed", "max_ratio"} <= set(CONSTRAINTS)


def test_building_a_problem_compiles_nothing(wagon):
    pr = problem(wagon, _design([{"type": "rms"}]))
    assert "_raw_compiled" not in pr.__dict__ and "baseline_terms" not in pr.__dict__
    assert pr.constraint_labels == []


def test_a_problem_identity_names_its_model_and_design(wagon):
    # Reference: by construction, the programs of a problem depend on the model's values and the design
    # section; two problems built alike share an identity, a changed parameter or bound gives another.
    design = _design([{"type": "rms"}], [{"type": "static_deflection", "element": "secondary", "max": "0.2 m"}])
    pr = problem(wagon, design)
    assert pr.identity is not None and pr.identity == problem(wagon, design).identity
    assert pr.program_identity == (f"{pr.identity} objective_and_constraints", 1)
    heavier = dataclasses.replace(wagon, params={**wagon.params, "M_w": wagon.params["M_w"] * (1 + 1e-12)})
    wider = {**design, "variables": {"K_w": {"min": "750 kN/m", "max": "3100 kN/m"}}}
    assert len({pr.identity, problem(heavier, design).identity, problem(wagon, wider).identity}) == 3


def test_a_kept_problem_program_is_loaded_untraced_and_gives_the_traced_values(wagon, tmp_path, monkeypatch):
    # Reference: the same evaluation compiled from its trace (no program cache); a second problem built
    # alike (as a later process would) loads the kept program instead of tracing its load cases.
    from trackopt import io as tio

    design = _design([{"type": "rms"}], [{"type": "static_deflection", "element": "secondary", "max": "0.2 m"}])
    theta = np.array([1.2e6])
    monkeypatch.setattr(tio, "program_cache_dir", lambda: None)
    expected = problem(wagon, design)._raw_now(theta)
    monkeypatch.setattr(tio, "program_cache_dir", lambda: str(tmp_path))
    first = problem(wagon, design)._raw_now(theta)
    assert len(list(tmp_path.glob("*.jax"))) == 1
    later = problem(wagon, design)
    assert later.identity is not None
    later._case_values = lambda p: pytest.fail("traced")  # after the identity: only a trace would call it
    second = later._raw_now(theta)
    for got in (first, second):
        assert got.keys() == expected.keys()
        for k in expected:
            np.testing.assert_array_equal(got[k], expected[k])


def test_a_user_objective_is_one_function_and_one_registration(wagon):
    @register_objective("test_weighted_travel", spectrum=True, quantities=("travel",))
    def weighted_travel(term, case):
        return 2.0 * case.rms(term.outs, term.speeds)[0]

    try:
        pr = problem(wagon, _design([{"type": "test_weighted_travel", "output": {"travel": "secondary"}},
                                     {"type": "rms", "output": {"travel": "secondary"}}]))
        a, b = pr.baseline_terms[0]
        assert a == pytest.approx(2.0 * b, rel=1e-12)
        assert pr.identity is None  # its code is not in the trackopt sources: no program kept under a name
        assert pr.terms[0].label == "test_weighted_travel travel secondary"
        with pytest.raises(trackopt.ConfigError, match="expected one of travel"):
            problem(wagon, _design([{"type": "test_weighted_travel", "output": {"acceleration": "car"}}]))
    finally:
        OBJECTIVES.pop("test_weighted_travel")


@pytest.mark.slow
def test_a_user_constraint_is_one_class_and_one_registration(wagon):
    @register_constraint
    @dataclasses.dataclass(frozen=True)
    class SecondarySag:
        """Static sag of the secondary spring under the car body below a limit (hand-made example)."""

        type: ClassVar[str] = "test_secondary_sag"
        keys: ClassVar[tuple] = ("type", "max")
        needs: ClassVar[frozenset] = frozenset({"static"})
        unit: ClassVar[str] = "m"
        labels: tuple
        inner: StaticDeflection

        @classmethod
        def from_config(cls, model, raw, path):
            inner = StaticDeflection.from_config(model, {"element": "secondary", "max": raw["max"]}, path)
            return cls(("secondary sag",), inner)

        def evaluate(self, case):
            return self.inner.evaluate(case)

    try:
        pr = problem(wagon, _design([{"type": "rms"}], [{"type": "test_secondary_sag", "max": "300 mm"}]))
        row = pr.report(pr.baseline_theta)["constraints"][0]
        # the car body (M_w, 40 t) hangs on the secondary spring K_w: δ = M_w g / K_w
        p = wagon.params
        assert row["value"] == pytest.approx(p["M_w"] * 9.80665 / p["K_w"], rel=1e-12)
        assert row["name"] == "secondary sag" and row["satisfied"]
        g = np.asarray(pr.constraints(jnp.asarray(pr.baseline_theta)))
        assert g[0] == pytest.approx(row["value"] / 0.3 - 1.0, rel=1e-12)
    finally:
        CONSTRAINTS.pop("test_secondary_sag")


def test_unknown_types_name_the_key_and_the_nearest_type(wagon):
    with pytest.raises(trackopt.ConfigError, match=r"design.objective.0.type: unknown objective 'wb_rm'.*wb_rms"):
        problem(wagon, _design([{"type": "wb_rm"}]))
    with pytest.raises(trackopt.ConfigError, match=r"design.constraints.0.type: unknown constraint 'stabilty'"):
        problem(wagon, _design([{"type": "rms"}], [{"type": "stabilty"}]))
