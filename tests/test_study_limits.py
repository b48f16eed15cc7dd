"""Studies at their limits: bounded-memory Latin hypercubes, limits with one-line errors,
physical checks of axes and designs, a full disk, interrupts, --distributed, exact axis ends.

References: the LHS definition (each of the n strata once per parameter), numpy's Philox stream read from
its start, the config's own validation (trackopt.config: the same values in a config), XLA's memory
accounting of the compiled evaluation (compiled.memory_analysis()), and an uninterrupted run of the same
study (resume after a full disk, byte for byte).
"""

from __future__ import annotations

import errno
import json
import os
import socket
import subprocess
import sys
import time
import tracemalloc

import numpy as np
import pytest
import yaml

import trackopt
from trackopt import study as st
from trackopt.cli import main_wrapper
from trackopt.errors import ConfigError
from trackopt.study import Axis, Design, store
from trackopt.study import doe
from trackopt.study.__main__ import main

from conftest import ROOT, config_path, write_study


def _study(tmp_path, name="s.yaml", **over):
    body = {
        "config": config_path("paper_wagon.yaml"),
        "design": {"type": "grid", "parameters": {
            "K_w": {"min": "750 kN/m", "max": "3000 kN/m", "points": 3},
            "D_w": {"min": "10 kN*s/m", "max": "150 kN*s/m", "points": 2}}},
        "outputs": ["frequencies"],
        "chunk_size": 2,
        "format": "both",
    }
    return write_study(tmp_path, name, body, **over)


def _cli(argv, capsys):
    """The study CLI in this process: (exit code, stderr lines)."""
    rc = main_wrapper(main, [str(a) for a in argv] + ["--quiet"])
    return rc, capsys.readouterr().err.strip().splitlines()


def _errors(lines):
    return [line for line in lines if line.startswith("error:")]


def _same_bytes(a, b):
    with open(a, "rb") as fa, open(b, "rb") as fb:
        return fa.read() == fb.read()


@pytest.fixture(scope="module")
def small_reference(tmp_path_factory):
    """An uninterrupted run of the small study: 6 designs in 3 chunks, CSV and npy."""
    tmp = tmp_path_factory.mktemp("small")
    path = _study(tmp)
    out = str(tmp / "out")
    assert st.run(st.load_study(path), out)["status"] == "complete"
    return path, out


# ----- the Latin hypercube, chunk by chunk -------------------------------------------------------------
@pytest.mark.parametrize("n", [1, 2, 3, 1000, 1023, 1025, 4099])
def test_lhs_uses_each_of_the_n_strata_exactly_once_per_parameter(n):
    d = Design("lhs", tuple(Axis(c, 0.0, 1.0, False) for c in "abc"), n, 5)
    u = d.unit(0, n)
    assert u.shape == (n, 3) and u.min() >= 0.0 and u.max() < 1.0
    for j in range(3):  # McKay 1979: floor(n u) is a permutation of 0 … n−1 for every parameter
        np.testing.assert_array_equal(np.sort(np.floor(n * u[:, j]).astype(np.int64)), np.arange(n))


@pytest.mark.parametrize("size", [1, 7, 64, 1000])
def test_lhs_rows_do_not_depend_on_the_chunk_size(size):
    d = Design("lhs", (Axis("a", 1.0, 10.0, True), Axis("b", -1.0, 1.0, False)), 1000, 3)
    whole = d.chunk(0, 1000)
    parts = np.concatenate([d.chunk(s, s + size) for s in range(0, 1000, size)])
    np.testing.assert_array_equal(parts, whole)


def test_lhs_jitter_is_the_philox_stream_of_the_parameter_at_the_row():
    n = 1000
    d = Design("lhs", (Axis("a", 0.0, 1.0, False), Axis("b", 0.0, 1.0, False)), n, 11)
    u = d.unit(0, n)
    for j in range(2):
        _, key = doe._lhs_keys(11, j)
        ref = np.random.Generator(np.random.Philox(key=key)).random(n)  # the stream read from its start
        np.testing.assert_allclose(n * u[:, j] - np.floor(n * u[:, j]), ref, atol=1e-9)
    # the parameters' permutations are independent (Spearman rank correlation of 1000 points, |ρ| ~ 0.03)
    assert abs(np.corrcoef(np.floor(n * u[:, 0]), np.floor(n * u[:, 1]))[0, 1]) < 0.15
    other = Design("lhs", d.axes, n, 12).unit(0, n)
    assert not np.array_equal(np.floor(n * other[:, 0]), np.floor(n * u[:, 0]))  # the seed matters


def test_lhs_chunk_of_a_billion_designs_holds_only_the_chunk():
    """n = 10⁹ designs never materialise 10⁹-long permutations (6 GB for one chunk)."""
    n = 10**9
    d = Design("lhs", (Axis("a", 1.0, 10.0, True), Axis("b", 0.0, 1.0, False), Axis("c", 0.0, 1.0, False)), n, 0)
    tracemalloc.start()
    try:
        last = d.unit(n - 1024, n)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2 * 2**20, peak  # a 1024-row chunk: kilobytes, not gigabytes
    strata = np.floor(n * last).astype(np.int64)
    assert strata.min() >= 0 and strata.max() < n
    assert all(len(np.unique(strata[:, j])) == 1024 for j in range(3))  # distinct strata
    np.testing.assert_array_equal(d.unit(n - 3, n), last[-3:])  # the same rows from another start


# ----- limits ----------------------------------------------------------------------------------------
def _harmonics_config(tmp_path):
    data = yaml.safe_load(open(config_path("paper_wagon.yaml")))
    data["scenario"]["excitations"] = [{"name": f"e{i}", "wavelength": f"{10 + i} m", "harmonics": 1000}
                                       for i in range(6)]
    data["study"] = {"design": {"type": "lhs", "n": 4, "parameters": {"K_w": {"min": "1 MN/m", "max": "2 MN/m"}}},
                     "outputs": ["frequencies", "resonance_speeds"]}
    path = tmp_path / "harm.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(path)


LIMITS = [
    ({"design": {"type": "lhs", "n": 10**13, "parameters": {"K_w": {"min": "1 MN/m", "max": "2 MN/m"}}}},
     "study.design.n: expected at most 1000000000000 designs"),
    ({"design": {"type": "sobol", "n": 2**31, "parameters": {"K_w": {"min": "1 MN/m", "max": "2 MN/m"}}}},
     "study.design.n: expected at most 1073741824 designs for a sobol design"),
    ({"design": {"type": "grid", "parameters": {"K_w": {"min": "1 MN/m", "max": "2 MN/m", "points": 10**7}}}},
     "study.design.parameters.K_w.points: expected at most 1000000 points"),
    ({"design": {"type": "grid", "parameters": {
        "K_w": {"min": "1 MN/m", "max": "2 MN/m", "points": 10**5},
        "D_w": {"min": "10 kN*s/m", "max": "20 kN*s/m", "points": 10**5},
        "K_b": {"min": "1 MN/m", "max": "2 MN/m", "points": 10**5}}}},
     "study.design.parameters: the grid has 1e+15 designs"),
    ({"design": {"type": "lhs", "n": 10**10, "parameters": {"K_w": {"min": "1 MN/m", "max": "2 MN/m"}}},
      "chunk_size": 1024}, "study.chunk_size: 10000000000 designs in chunks of 1024 make 9765625 chunk files, "
                           "more than 1000000"),
    ({"frequencies": {"min": "0.1 Hz", "max": "30 Hz", "points": 10**9}}, "study.frequencies.points: expected at most"),
    ({"design": {"type": "lhs", "n": 4, "seed": 2**64, "parameters": {"K_w": {"min": "1 MN/m", "max": "2 MN/m"}}}},
     "study.design.seed: expected an integer from 0 to 2^64 - 1"),
]


@pytest.mark.parametrize("over, message", LIMITS)
def test_sizes_beyond_the_limits_are_one_line_errors_naming_the_key(tmp_path, over, message):
    with pytest.raises(ConfigError) as err:
        st.load_study(_study(tmp_path, **over))
    text = str(err.value)
    assert text.startswith("s.yaml: " + message), text
    assert "\n" not in text


def test_too_many_output_columns_are_refused_naming_the_harmonics(tmp_path):
    with pytest.raises(ConfigError, match="study.outputs: the outputs give about 12002 columns per design "
                                          r"\(resonance_speeds: 12000\), more than 10000 .*harmonics"):
        st.load_study(_harmonics_config(tmp_path))


def test_a_chunk_too_large_for_the_memory_is_refused_before_anything_is_written(tmp_path, capsys):
    """chunk_size 10⁷ (500 GB asked of XLA) is refused up front, not a RESOURCE_EXHAUSTED traceback."""
    from trackopt.limits import memory_limit
    from trackopt.study.limits import chunk_bytes, chunk_memory_limit

    path = _study(tmp_path, chunk_size=10**7, outputs=["frequencies", "peak_transmissibility"],
                  design={"type": "lhs", "n": 10**8, "parameters": {"K_w": {"min": "1 MN/m", "max": "2 MN/m"}}})
    out = tmp_path / "out"
    rc, lines = _cli([path, "--out", out], capsys)
    assert rc == 2 and len(_errors(lines)) == 1, lines
    line = _errors(lines)[0]
    assert line.startswith("error: chunk_size: one chunk of 10000000 designs needs about ") and "Traceback" not in line
    assert "half the " in line and "of physical memory" in line and "lower chunk_size to at most " in line
    assert not out.exists()  # refused before the folder was made
    # the suggested chunk fits, one more design would not
    fit = int(line.rsplit(" ", 1)[1])
    study = st.load_study(path)
    total, _, _ = chunk_memory_limit()
    assert total == int(memory_limit()[0]) == int(0.5 * os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    cols = len(("index", "K_w", "f_1", "f_2", "peak", "peak frequency", "status"))
    assert chunk_bytes(study, fit, cols) <= total < chunk_bytes(study, fit + 1, cols)


@pytest.mark.slow
@pytest.mark.parametrize("config, names, outputs, nf", [
    ("paper_wagon.yaml", ["K_w", "D_w"], ["frequencies", "damping_ratios", "peak_transmissibility", "rms"], 2048),
    ("ice_source.yaml", ["k_p", "c_s"], ["frequencies", "damping_ratios"], 64),
])
def test_the_memory_estimate_bounds_xla_accounting_of_the_compiled_chunk(tmp_path, config, names, outputs, nf):
    import jax

    from trackopt.study.limits import chunk_bytes
    from trackopt.study.runner import row_fn

    model = trackopt.load(config_path(config))
    params = {n: {"min": float(model.value(n)) * 0.5, "max": float(model.value(n)) * 2.0} for n in names}
    path = _study(tmp_path, config=config_path(config), outputs=outputs,
                  frequencies={"min": "0.1 Hz", "max": "30 Hz", "points": nf},
                  design={"type": "lhs", "n": 64, "parameters": params})
    study = st.load_study(path)
    ev = st.evaluate_fn(study.model, study.design.names, study.outputs, f_hz=study.f_hz)
    rows = 32
    compiled = jax.jit(jax.vmap(row_fn(study, ev))).lower(
        jax.ShapeDtypeStruct((rows, len(names)), np.float64)).compile()
    ma = compiled.memory_analysis()
    xla = ma.temp_size_in_bytes + ma.argument_size_in_bytes + ma.output_size_in_bytes
    assert xla <= chunk_bytes(study, rows, len(ev.columns) + 1 + len(names) + 1)


def test_max_chunks_below_one_is_refused(tmp_path, capsys, small_reference):
    path, _ = small_reference
    for bad in ("-1", "0"):
        rc, lines = _cli([path, "--out", tmp_path / "out", "--max-chunks", bad], capsys)
        assert rc == 2 and _errors(lines) == [f"error: --max-chunks: expected a positive number of chunks, got {bad}"]
    assert not (tmp_path / "out").exists()
    with pytest.raises(ValueError, match="max_chunks must be a positive integer"):
        st.run(st.load_study(path), str(tmp_path / "out"), max_chunks=-1)


# ----- physical axes and designs -----------------------------------------------------------------------
NON_PHYSICAL = [  # (config, parameter, axis, message); the same value is refused by the config itself
    ("paper_wagon.yaml", "M_w", {"min": "0 t", "max": "40 t", "scale": "linear"}, "M_w.min: expected a positive mass"),
    ("paper_wagon.yaml", "K_w", {"min": "-1 kN/m", "max": "10 kN/m", "scale": "linear"},
     "K_w.min: expected a non-negative stiffness"),
    ("paper_wagon.yaml", "D_b", {"min": "-5 kN*s/m", "max": "10 kN*s/m", "scale": "linear"},
     "D_b.min: expected a non-negative damping"),
    ("bogie.yaml", "conicity", {"min": 0, "max": 0.3, "scale": "linear"},
     "conicity.min: expected a positive value"),
    ("bogie.yaml", "f11", {"min": "-1 MN", "max": "10 MN", "scale": "linear"}, "f11.min: expected a positive force"),
    ("bogie.yaml", "r0", {"min": "0 m", "max": "0.5 m", "scale": "linear"}, "r0.min: expected a positive length"),
]


@pytest.mark.parametrize("config, name, axis, message", NON_PHYSICAL)
def test_a_non_physical_axis_bound_is_refused_as_the_config_refuses_the_value(tmp_path, config, name, axis, message):
    path = _study(tmp_path, config=config_path(config), outputs=["damping_ratios"],
                  design={"type": "lhs", "n": 8, "parameters": {name: axis}})
    with pytest.raises(ConfigError) as err:
        st.load_study(path)
    assert str(err.value).startswith(f"s.yaml: study.design.parameters.{message}"), str(err.value)
    # reference: the config's own validation refuses the same value
    data = yaml.safe_load(open(config_path(config)))
    data["vehicle"]["parameters"][name] = axis["min"]
    with pytest.raises(ConfigError, match=f"vehicle.parameters.{name}: expected a (positive|non-negative)"):
        trackopt.config.from_dict(data)


HAND_WRITTEN = """
name: derived stiffness
vehicle:
  parameters: {k_a: 2.5 MN/m, k_b: 1.5 MN/m}
  bodies:
    car: {dofs: [z], mass: 40 t}
  inputs:
    track: {x: 0 m}
  elements:
    suspension: {from: car, to: track, k: k_a - k_b, c: 50 kN*s/m}
"""


def test_a_design_whose_derived_value_breaks_a_rule_is_marked_and_counted(tmp_path, capsys):
    """k = k_a − k_b: each axis alone is physical at its bounds (the other at the config's value), their
    corner is not; such designs get status 1 and NaN outputs, the others the function's values."""
    cfg = tmp_path / "derived.yaml"
    cfg.write_text(HAND_WRITTEN)
    path = _study(tmp_path, config=str(cfg), outputs=["frequencies"], chunk_size=5, design={
        "type": "grid", "parameters": {"k_a": {"min": "2 MN/m", "max": "3 MN/m", "points": 5},
                                       "k_b": {"min": "1 MN/m", "max": "2.4 MN/m", "points": 4}}})
    out = tmp_path / "out"
    rc, lines = _cli([path, "--out", out], capsys)
    assert rc == 0 and not _errors(lines)
    r = st.load_results(str(out))
    k = r["k_a"] - r["k_b"]
    bad = k < 0
    assert 0 < bad.sum() < len(k)
    np.testing.assert_array_equal(r["status"], np.where(bad, 1.0, 0.0))
    assert np.isnan(r["f_1"][bad]).all()
    np.testing.assert_allclose(r["f_1"][~bad], np.sqrt(k[~bad] / 40e3) / (2 * np.pi), rtol=1e-12)  # √(k/m)/2π
    manifest = json.loads((out / "study.json").read_text())
    assert manifest["invalid"] == int(bad.sum()) and "1" in manifest["status_codes"]
    assert any(f"{int(bad.sum())} not evaluated" in line for line in lines)


def test_a_design_that_leaves_a_body_unsupported_has_status_2(tmp_path, wagon):
    """K_w = 0 is a physical stiffness, but the car body then floats: the config refuses it (reference)."""
    data = yaml.safe_load(open(config_path("paper_wagon.yaml")))
    data["vehicle"]["parameters"]["K_w"] = "0 kN/m"
    with pytest.raises(ConfigError, match="is not supported: K is singular"):
        trackopt.config.from_dict(data)
    path = _study(tmp_path, design={"type": "grid", "parameters": {
        "K_w": {"min": "0 kN/m", "max": "3000 kN/m", "scale": "linear", "points": 3}}})
    res = st.run(st.load_study(path), str(tmp_path / "out"))
    r = st.load_results(str(tmp_path / "out"))
    np.testing.assert_array_equal(r["status"], [2.0, 0.0, 0.0])
    assert res["invalid"] == 1 and np.isnan(r["f_1"][0]) and np.isfinite(r["f_1"][1:]).all()


# ----- exact axis ends ---------------------------------------------------------------------------------
def test_log_axis_ends_are_the_bounds_exactly():
    """An axis end is stored as written: min 300 kN/m is not 299999.9999999999, min = max = 1500 kN/m is not 1500000.000000001."""
    study = st.load_study(os.path.join(ROOT, "studies", "paper_wagon_kd.yaml"))  # K_w 300 … 6000 kN/m, log
    x = study.design.chunk(0, study.n)
    assert x[:, 0].min() == 300e3 and x[:, 0].max() == 6000e3
    assert x[:, 1].min() == 5e3 and x[:, 1].max() == 300e3
    for kind in ("grid", "lhs", "sobol"):
        a = Axis("K_w", 1500e3, 1500e3, True, 1 if kind == "grid" else 0)
        d = Design(kind, (a,), 1 if kind == "grid" else 16, 0)
        assert (d.chunk(0, d.n)[:, 0] == 1500e3).all(), kind
    ax = Axis("a", 0.3, 7.0, True, 9)
    assert ax.values(0.0) == 0.3 and ax.values(1.0) == 7.0 and ax.grid()[0] == 0.3 and ax.grid()[-1] == 7.0


# ----- full disk, interrupts, folders ------------------------------------------------------------------
def _fail_writes_to(monkeypatch, suffix, nth=1, half=True, code=errno.ENOSPC):
    """Make the ``nth`` write to a file whose name ends in ``suffix`` write half its bytes, then fail with
    ``code`` (ENOSPC: a full disk; EFBIG: a file-size limit, ``ulimit -f``)."""
    real = store._write
    seen = [0]

    def write(fd, data):
        if os.readlink(f"/proc/self/fd/{fd}").endswith(suffix):
            seen[0] += 1
            if seen[0] == nth:
                if half:
                    real(fd, memoryview(data)[: len(data) // 2])
                raise OSError(code, os.strerror(code))
        return real(fd, data)

    monkeypatch.setattr(store, "_write", write)


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc")
def test_a_full_disk_appending_rows_is_one_line_keeps_whole_rows_and_resumes_bit_for_bit(
        tmp_path, capsys, monkeypatch, small_reference):
    path, ref = small_reference
    out = tmp_path / "out"
    _fail_writes_to(monkeypatch, os.sep + "results.csv", nth=2)  # the rows of the second chunk
    rc, lines = _cli([path, "--out", out], capsys)
    assert rc == 2 and _errors(lines) == [f"error: no space left on device writing {out / 'results.csv'}; "
                                          "free space and rerun to resume"], lines
    text = (out / "results.csv").read_text()
    assert text.endswith("\n") and len(text.splitlines()) == 1 + 2  # the header and chunk 0's rows, whole
    assert len(st.load_results(str(out)).data) == 2
    monkeypatch.undo()
    rc, lines = _cli([path, "--out", out], capsys)
    assert rc == 0
    for name in ("results.csv", "results.npy"):
        assert _same_bytes(out / name, os.path.join(ref, name)), name


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc")
def test_a_file_size_limit_appending_rows_is_one_line_and_resumes(tmp_path, capsys, monkeypatch, small_reference):
    path, ref = small_reference
    out = tmp_path / "out"
    _fail_writes_to(monkeypatch, os.sep + "results.csv", nth=2, code=errno.EFBIG)
    rc, lines = _cli([path, "--out", out], capsys)
    assert rc == 2 and _errors(lines) == [f"error: file size limit reached writing {out / 'results.csv'}; raise "
                                          "the limit (ulimit -f) and rerun to resume"], lines
    monkeypatch.undo()
    rc, lines = _cli([path, "--out", out], capsys)
    assert rc == 0
    for name in ("results.csv", "results.npy"):
        assert _same_bytes(out / name, os.path.join(ref, name)), name


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc")
def test_a_full_disk_writing_a_chunk_file_leaves_no_temporary_and_resumes(tmp_path, capsys, monkeypatch,
                                                                          small_reference):
    path, ref = small_reference
    out = tmp_path / "out"
    _fail_writes_to(monkeypatch, "chunk-000001.npy", nth=2)  # after its header: the data
    rc, lines = _cli([path, "--out", out], capsys)
    assert _errors(lines) == [f"error: no space left on device writing {out / 'chunks' / 'chunk-000001.npy'}; "
                              "free space and rerun to resume"] and rc == 2
    assert sorted(os.listdir(out / "chunks")) == ["chunk-000000.npy"]
    monkeypatch.undo()
    assert _cli([path, "--out", out], capsys)[0] == 0
    for name in ("results.csv", "results.npy"):
        assert _same_bytes(out / name, os.path.join(ref, name)), name


def test_load_results_ignores_a_last_line_cut_off_by_a_crash(tmp_path, small_reference):
    path, ref = small_reference
    out = tmp_path / "out"
    st.run(st.load_study(path), str(out), max_chunks=2)
    whole = st.load_results(str(out)).data
    with open(out / "results.csv", "a") as fh:
        fh.write("4,1500000.0,1")  # a row cut off mid-write
    np.testing.assert_array_equal(st.load_results(str(out)).data, whole)
    np.testing.assert_array_equal(whole, st.load_results(ref).data[:4])


def test_ctrl_c_reports_the_designs_actually_saved(tmp_path, capsys, monkeypatch, small_reference):
    """The message counts the designs saved (1000), not those the progress bar had seen (800)."""
    path, _ = small_reference
    out = tmp_path / "out"
    real = store.CsvAppender.append
    calls = [0]

    def append(self, table):
        calls[0] += 1
        if calls[0] == 2:  # chunk 1 is saved, its progress not yet reported
            raise KeyboardInterrupt
        return real(self, table)

    monkeypatch.setattr(store.CsvAppender, "append", append)
    rc, lines = _cli([path, "--out", out], capsys)
    saved = 2 * len(os.listdir(out / "chunks"))
    assert rc == 130 and saved == 4
    assert any(f"interrupted: {saved}/6 designs are saved in {out}" in line for line in lines), lines
    assert (out / "results.csv").read_text().endswith("\n")


def test_rerunning_a_complete_study_leaves_no_empty_chunks_folder(tmp_path, capsys, small_reference):
    path, _ = small_reference
    out = tmp_path / "out"
    assert _cli([path, "--out", out], capsys)[0] == 0
    assert not (out / "chunks").exists()
    rc, lines = _cli([path, "--out", out], capsys)
    assert rc == 0 and any("already complete" in line for line in lines)
    assert not (out / "chunks").exists()
    other = _study(tmp_path, "other.yaml", chunk_size=3)  # refused as a different study: nothing made either
    rc, lines = _cli([other, "--out", out], capsys)
    assert rc == 2 and not (out / "chunks").exists()


def test_folders_inside_chunks_are_left_alone_and_one_in_the_way_is_refused(tmp_path, capsys, small_reference):
    path, ref = small_reference
    out = tmp_path / "out"
    for name in ("mine", ".tmp-mine", "chunk-000009.npy"):
        (out / "chunks" / name).mkdir(parents=True)
        (out / "chunks" / name / "notes.txt").write_text("mine")
    study = st.load_study(path)
    assert st.run(study, str(out), max_chunks=1)["status"] == "partial"
    assert st.run(study, str(out), restart=True, max_chunks=1)["status"] == "partial"
    assert st.run(study, str(out))["status"] == "complete"
    for name in ("mine", ".tmp-mine", "chunk-000009.npy"):
        assert (out / "chunks" / name / "notes.txt").read_text() == "mine"
    assert _same_bytes(out / "results.csv", os.path.join(ref, "results.csv"))
    blocked = tmp_path / "blocked"
    (blocked / "chunks" / "chunk-000000.npy").mkdir(parents=True)
    rc, lines = _cli([path, "--out", blocked], capsys)
    assert rc == 2 and len(_errors(lines)) == 1 and "is in the way of the study's chunk file" in lines[-1]


# ----- --distributed ----------------------------------------------------------------------------------
def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("extra, message", [
    (["--distributed"], "error: --coordinator: --distributed outside SLURM, Open MPI or a TPU pod needs the "
                        "coordinator's address"),
    (["--coordinator", "127.0.0.1:1234"], "error: --coordinator: needs --distributed"),
    (["--distributed", "--coordinator", "nohost"], "error: --coordinator: expected HOST:PORT"),
    (["--distributed", "--coordinator", "127.0.0.1:1234"], "error: --num-processes: missing"),
    (["--distributed", "--coordinator", "127.0.0.1:1234", "--num-processes", "2", "--process-id", "2"],
     "error: --process-id: expected 0 <= id < --num-processes, got 2"),
])
def test_bad_distributed_options_are_one_line_errors(tmp_path, capsys, monkeypatch, small_reference, extra, message):
    import trackopt.study.distributed as distributed

    monkeypatch.delenv("JAX_COORDINATOR_ADDRESS", raising=False)
    monkeypatch.setattr(distributed, "cluster_detected", lambda: False)  # not under SLURM, Open MPI, a TPU pod, k8s
    rc, lines = _cli([small_reference[0], "--out", tmp_path / "out", *extra], capsys)
    assert rc == 2 and len(_errors(lines)) == 1 and _errors(lines)[0].startswith(message), lines


@pytest.mark.slow
def test_an_unreachable_coordinator_is_a_one_line_error_after_the_timeout(tmp_path, capsys, small_reference):
    port = _free_port()  # nothing listens there
    t0 = time.monotonic()
    rc, lines = _cli([small_reference[0], "--out", tmp_path / "out", "--distributed", "--coordinator",
                      f"127.0.0.1:{port}", "--num-processes", "2", "--process-id", "1",
                      "--coordinator-timeout", "1"], capsys)
    assert rc == 2 and time.monotonic() - t0 < 10
    assert _errors(lines) == [f"error: --coordinator: cannot reach the coordinator at 127.0.0.1:{port} within 1 s "
                              "(Connection refused); start process 0 first, check the address, or raise "
                              "--coordinator-timeout"], lines


@pytest.mark.slow
def test_a_coordinator_whose_peers_never_come_gives_up_with_one_line(tmp_path, small_reference):
    """Process 0 of 2 with no process 1: jax.distributed would abort (a C++ check) after its timeout."""
    env = dict(os.environ, MPLBACKEND="Agg")
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "trackopt.study", small_reference[0], "--out", str(out), "--quiet",
                           "--distributed", "--coordinator", f"127.0.0.1:{_free_port()}", "--num-processes", "2",
                           "--process-id", "0", "--coordinator-timeout", "2"],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert _errors(lines) == [lines[-1]] and lines[-1].startswith(
        "error: --coordinator: jax.distributed did not connect 2 processes"), proc.stderr
    assert "Traceback" not in proc.stderr and not out.exists()
