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
