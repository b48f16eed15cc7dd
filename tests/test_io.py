"""Atomic file output (trackopt.io).

Reference: POSIX open(2), whose new files get the mode 0o666 & ~umask.
"""

from __future__ import annotations

import os
import stat

import pytest

from trackopt import io as tio


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield 0o022
    os.umask(old)


def test_write_text_gives_the_file_the_mode_of_a_new_file(tmp_path, umask_022):
    path = tmp_path / "out" / "a.txt"
    tio.write_text(str(path), "hello\n")
    assert stat.S_IMODE(os.stat(path).st_mode) == 0o666 & ~umask_022
    assert path.read_text() == "hello\n"


def test_write_text_follows_the_umask_and_restores_it(tmp_path):
    old = os.umask(0o027)
    try:
        tio.write_text(str(tmp_path / "b.txt"), "x")
        assert os.umask(0o027) == 0o027  # the umask cli read is the one in force afterwards
    finally:
        os.umask(old)
    assert stat.S_IMODE(os.stat(tmp_path / "b.txt").st_mode) == 0o640


def test_write_text_leaves_no_temporary_file(tmp_path):
    tio.write_text(str(tmp_path / "c.json"), "{}")
    assert os.listdir(tmp_path) == ["c.json"]


def test_json_outputs_are_standard_json_with_null_for_undefined_values(tmp_path):
    """Reliability review H3: NaN/Infinity tokens are not JSON; undefined values are written as null."""
    import json
    import math

    from trackopt.io import write_json

    path = tmp_path / "r.json"
    write_json(str(path), {"f_d": float("nan"), "peak": math.inf, "rows": [(1.0, -math.inf)], "ok": 2.5})
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    assert json.loads(text) == {"f_d": None, "peak": None, "rows": [[1.0, None]], "ok": 2.5}


@pytest.mark.parametrize("make, message", [
    (lambda tmp: tmp / "file.txt", "exists and is not a folder"),
    (lambda tmp: tmp / "file.txt" / "sub", "is not a folder"),
])
def test_an_unusable_out_is_refused_before_any_work(tmp_path, capsys, make, message):
    """Reliability review M3: optimize checks --out before optimising (the optimum would be lost)."""
    from conftest import config_path
    from trackopt.cli import main_wrapper
    from trackopt.optimize import main

    (tmp_path / "file.txt").write_text("a user's file")
    out = make(tmp_path)
    assert main_wrapper(main, [config_path("paper_wagon.yaml"), "--starts", "1", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and message in err and len(err.strip().splitlines()) == 1
    assert "optimising" not in err  # refused before the work started
    assert (tmp_path / "file.txt").read_text() == "a user's file"


# ------------------------------------------------------------------------------ traced-program cache
def _scaled(c):
    """x ↦ Σ c·x² + 1, with c a constant inside a nested jitted function (where jaxpr text does not show it)."""
    import jax
    import jax.numpy as jnp

    inner = jax.jit(lambda x: jnp.sum(jnp.asarray(c) * x**2))
    return lambda x: inner(x) + 1.0


def test_cached_program_is_traced_once_per_machine_and_gives_jit_values_bit_for_bit(tmp_path, monkeypatch):
    # Reference: jax.jit of the same function. The second cached_program (as a later process would build it)
    # loads the kept program instead of tracing the function: the Python body does not run again.
    import jax
    import numpy as np

    monkeypatch.setattr(tio, "program_cache_dir", lambda: str(tmp_path))
    f = _scaled(np.array([1.0, 2.0, 3.0]))
    traces = []

    def value_and_grad(x):
        traces.append(1)
        return jax.value_and_grad(f)(x)

    x = np.array([0.5, -1.0, 2.0])
    identity = jax.make_jaxpr(f)(x)
    first = tio.cached_program(value_and_grad, (x,), identity)(x)
    assert len(traces) == 1 and len(list(tmp_path.glob("*.jax"))) == 1
    second = tio.cached_program(value_and_grad, (x,), identity)(x)
    assert len(traces) == 1  # loaded, not traced
    expected = jax.jit(jax.value_and_grad(f))(x)
    for a, b in ((first, expected), (second, expected)):
        np.testing.assert_array_equal(np.asarray(a[0]), np.asarray(b[0]))
        np.testing.assert_array_equal(np.asarray(a[1]), np.asarray(b[1]))
    assert float(expected[0]) == 0.25 + 2.0 + 12.0 + 1.0  # Σ c x² + 1 by hand


@pytest.mark.slow
def test_cached_program_keys_on_the_constants_of_nested_jaxprs_and_the_shapes(tmp_path, monkeypatch):
    # Same jaxpr text, other constant (or other argument shape): another program, never the kept one.
    import jax
    import numpy as np

    monkeypatch.setattr(tio, "program_cache_dir", lambda: str(tmp_path))
    x = np.array([0.5, -1.0, 2.0])
    f1, f2 = _scaled(np.array([1.0, 2.0, 3.0])), _scaled(np.array([1.0, 2.0, 4.0]))
    j1, j2 = jax.make_jaxpr(f1)(x), jax.make_jaxpr(f2)(x)
    assert str(j1) == str(j2)
    assert float(tio.cached_program(f1, (x,), j1)(x)) == 15.25
    assert float(tio.cached_program(f2, (x,), j2)(x)) == 0.25 + 2.0 + 16.0 + 1.0
    def h(x):
        return (x**2).sum()

    assert float(tio.cached_program(h, (np.ones(2),), "same identity")(np.ones(2))) == 2.0
    assert float(tio.cached_program(h, (np.ones(3),), "same identity")(np.ones(3))) == 3.0
    assert len(list(tmp_path.glob("*.jax"))) == 4


def test_cached_program_without_a_compilation_cache_is_plain_jit(monkeypatch):
    import jax
    import numpy as np

    monkeypatch.setattr(tio, "program_cache_dir", lambda: None)
    x = np.array([1.0, 2.0])
    f = _scaled(np.array([1.0, 1.0]))
    assert float(tio.cached_program(f, (x,), jax.make_jaxpr(f)(x))(x)) == 6.0


@pytest.mark.slow
def test_minimize_with_its_program_kept_gives_the_plain_run_bit_for_bit(tmp_path, monkeypatch):
    # Reference: the same minimisation without the cache (jax.jit of the same evaluation), and the closed
    # form of the problem: min (t − 2)² subject to t <= 1.5 is t = 1.5.
    import jax.numpy as jnp
    import numpy as np

    from trackopt.design.optimizer import Box, minimize

    monkeypatch.setattr(tio, "program_cache_dir", lambda: str(tmp_path))
    box = Box(np.array([0.1, 0.1]), np.array([10.0, 10.0]), np.array([True, False]))

    def fun(t):
        return (t[0] - 2.0) ** 2 + (t[1] - 3.0) ** 2, jnp.array([t[0] - 1.5, t[1] - 2.5])

    starts = np.array([[5.0, 1.0], [0.5, 8.0]])
    plain = minimize(fun, box, starts)
    first = minimize(fun, box, starts, program_cache=True)  # traces, keeps the program
    assert len(list(tmp_path.glob("*.jax"))) == 1
    second = minimize(fun, box, starts, program_cache=True)  # loads it
    for r in (first, second):
        np.testing.assert_array_equal(r.thetas, plain.thetas)
        assert r.evaluations == plain.evaluations
    np.testing.assert_allclose(plain.theta, [1.5, 2.5], rtol=1e-6)
    # named by the caller (a problem's identity): fun is not traced at all when its program is kept
    named = minimize(fun, box, starts, program_cache=True, identity=("test two-variable problem", 2))
    traced = []

    def fun_untraced(t):
        traced.append(1)
        return fun(t)

    again = minimize(fun_untraced, box, starts, program_cache=True, identity=("test two-variable problem", 2))
    assert traced == [] and len(list(tmp_path.glob("*.jax"))) == 2
    for r in (named, again):
        np.testing.assert_array_equal(r.thetas, plain.thetas)
    # another box is another program: the identity names fun, the box is in the key
    wider = Box(np.array([0.1, 0.1]), np.array([20.0, 10.0]), np.array([True, False]))
    minimize(fun, wider, starts, program_cache=True, identity=("test two-variable problem", 2))
    assert len(list(tmp_path.glob("*.jax"))) == 3


class _Local:  # a class of this test module: not trackopt's, so no fingerprint may name it
    pass


def test_value_fingerprint_tells_values_apart_and_refuses_what_it_cannot_describe():
    # Reference: what the fingerprint must separate, by construction (one bit of an array, the order of a
    # dict, the type of a number, a dataclass field), and what it cannot vouch for (code outside trackopt,
    # a traced value, a cycle).
    import jax
    import numpy as np

    from trackopt.network import Expr

    a = np.array([1.0, 2.0, 3.0])
    base = {"a": a, "b": (1, "x", None), "e": Expr(2.0, (("k", 1.5),))}
    fp = tio.value_fingerprint(base)
    assert fp is not None and fp == tio.value_fingerprint({"a": a.copy(), "b": (1, "x", None),
                                                          "e": Expr(2.0, (("k", 1.5),))})
    b = a.copy()
    b[2] = np.nextafter(3.0, 4.0)
    others = [{**base, "a": b}, {"b": base["b"], "a": a, "e": base["e"]}, {**base, "b": (1.0, "x", None)},
              {**base, "b": (True, "x", None)}, {**base, "a": a.astype(np.float32)}, {**base, "e": Expr(2.0, (("k", 1.25),))}]
    fps = [tio.value_fingerprint(o) for o in others]
    assert None not in fps and len({fp, *fps}) == 1 + len(others)
    cycle: list = []
    cycle.append(cycle)
    assert tio.value_fingerprint(_Local()) is None
    assert tio.value_fingerprint({"f": lambda x: x}) is None  # a function of this module
    assert tio.value_fingerprint(cycle) is None
    seen = []
    jax.jit(lambda x: seen.append(tio.value_fingerprint(x)) or x)(a)
    assert seen == [None]  # a tracer has no value
    assert tio.value_fingerprint(np.add, tio.write_text) is not None  # NumPy's and trackopt's code, by name


def test_a_program_returning_complex_modes_is_kept_and_loaded_bit_for_bit(tmp_path, monkeypatch):
    # Reference: jax.jit of the same function. ComplexModes (a NamedTuple) is registered for jax.export, so
    # the program is kept (one file) rather than silently falling back to tracing in every process.
    import jax
    import numpy as np

    from trackopt import modal

    monkeypatch.setattr(tio, "program_cache_dir", lambda: str(tmp_path))
    M, C, K = np.diag([2.0, 1.0]), np.array([[0.3, -0.1], [-0.1, 0.1]]), np.array([[3.0, -1.0], [-1.0, 1.0]])
    traces = []

    def modes(M, C, K):
        traces.append(1)
        return modal.complex_modes(M, C, K)

    first = tio.identified_program(modes, "test two-DOF modes")(M, C, K)
    second = tio.identified_program(modes, "test two-DOF modes")(M, C, K)  # as a later process: loaded
    assert len(traces) == 1 and len(list(tmp_path.glob("*.jax"))) == 1
    expected = jax.jit(modal.complex_modes)(M, C, K)
    for got in (first, second):
        assert isinstance(got, modal.ComplexModes)
        for x, y in zip(got, expected):
            np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


def test_a_program_file_that_is_not_its_keys_is_not_used(tmp_path, monkeypatch):
    # Two kept programs with their files swapped (a copied cache, a hand edit): each file names the key it
    # was written under, so neither is run for the other's key; both are traced again and give their values.
    import numpy as np

    monkeypatch.setattr(tio, "program_cache_dir", lambda: str(tmp_path))
    x = np.array([0.5, -1.0, 2.0])
    f1, f2 = _scaled(np.array([1.0, 2.0, 3.0])), _scaled(np.array([1.0, 2.0, 4.0]))
    assert float(tio.cached_program(f1, (x,), "program one")(x)) == 15.25
    assert float(tio.cached_program(f2, (x,), "program two")(x)) == 19.25
    (a, b) = sorted(tmp_path.glob("*.jax"))
    da, db = a.read_bytes(), b.read_bytes()
    a.write_bytes(db)
    b.write_bytes(da)
    assert float(tio.cached_program(f1, (x,), "program one")(x)) == 15.25  # by hand: Σ c x² + 1
    assert float(tio.cached_program(f2, (x,), "program two")(x)) == 19.25
