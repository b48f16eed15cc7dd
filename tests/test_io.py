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
    """NaN/Infinity tokens are not JSON; undefined values are written as null."""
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
    """optimize checks --out before optimising, so an optimum is never computed only to be lost."""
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
