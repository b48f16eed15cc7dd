"""A result folder always holds one complete result set, the old one or the new one.

A run that writes a set (``trackopt.io.write_set``: optimize's result.json, report.md and figures; analyze's
analysis.json and figures; simulate's) is interrupted at many moments of its save by SIGINT, SIGTERM and
SIGKILL. Reference: after every interruption the folder's marker lists a set whose every file is present
and belongs to the same run (each file carries its run's tag), no file of another run is left, the user's
own files and folders stay, and a SIGINT or SIGTERM during the save lets it finish first (exit 130 / 143).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from conftest import ROOT, config_path
from trackopt.errors import ConfigError
from trackopt.io import SET_PREFIX, locked, write_set, write_text

N_FILES = 6

WRITER = textwrap.dedent(f"""
    import sys, time
    from trackopt import interrupts
    from trackopt.io import write_set, write_text
    interrupts.install()
    out, tag, pause = sys.argv[1], sys.argv[2], float(sys.argv[3])

    def slow(name):
        def write(path):
            if name == "f0":
                print("writing", flush=True)  # inside the save
            time.sleep(pause)
            write_text(path, tag + " " + name + "\\n")
        return write

    files = {{f"f{{i}}.txt": slow(f"f{{i}}") for i in range({N_FILES})}}
    if tag.endswith("odd"):  # a set with one file fewer: the older set's extra file must go with it
        files.pop(f"f{N_FILES - 1}.txt")
    try:
        write_set(out, files, "result.json", {{"tag": tag}})
    except KeyboardInterrupt:  # raised when the save is complete
        sys.exit(interrupts.exit_status())
""")


def _start(out, tag, pause=0.04):
    return subprocess.Popen([sys.executable, "-c", WRITER, str(out), tag, str(pause)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _complete_set(out) -> str:
    """The tag of the one complete set in ``out`` (asserting that it is one, and whole)."""
    marker = json.loads((out / "result.json").read_text())
    names = set(marker["files"])
    assert "result.json" in names
    for name in names - {"result.json"}:
        assert (out / name).read_text().split()[0] == marker["tag"], name
    strays = {p.name for p in out.glob("f*.txt")} - names
    assert not strays, f"files of another set: {strays}"
    assert not list(out.glob(".tmp-*")), "a temporary file is left in the folder"
    return marker["tag"]


def test_a_first_save_writes_the_set_with_its_marker_last(tmp_path):
    out = tmp_path / "res"
    paths = write_set(str(out), {"a.txt": lambda p: write_text(p, "x a\n")}, "result.json", {"tag": "x"})
    assert [os.path.basename(p) for p in paths] == ["a.txt", "result.json"]
    assert _complete_set(out) == "x"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(SET_PREFIX)]


def test_a_new_set_replaces_the_old_and_keeps_the_users_files(tmp_path):
    out = tmp_path / "res"
    write_set(str(out), {f"f{i}.txt": (lambda p, i=i: write_text(p, f"old f{i}\n")) for i in range(3)},
              "result.json", {"tag": "old"})
    (out / "notes.txt").write_text("mine")
    (out / "sub").mkdir()
    (out / "sub" / "data.csv").write_text("1,2")
    write_set(str(out), {"f0.txt": lambda p: write_text(p, "new f0\n")}, "result.json", {"tag": "new"})
    assert _complete_set(out) == "new"
    assert not (out / "f1.txt").exists() and not (out / "f2.txt").exists()  # the old set's files went with it
    assert (out / "notes.txt").read_text() == "mine" and (out / "sub" / "data.csv").read_text() == "1,2"


def test_a_save_through_a_linked_folder_replaces_the_target_and_keeps_the_link(tmp_path):
    target = tmp_path / "target"
    target.mkdir()
    link = tmp_path / "link"
    link.symlink_to(target)
    write_set(str(link), {"f0.txt": lambda p: write_text(p, "a f0\n")}, "result.json", {"tag": "a"})
    assert link.is_symlink() and _complete_set(target) == "a"


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL], ids=lambda s: s.name)
def test_an_interrupted_save_leaves_one_complete_set(tmp_path, sig):
    out = tmp_path / "res"
    (out / "user").mkdir(parents=True)
    (out / "user" / "keep.txt").write_text("keep")
    first = _start(out, "run0", pause=0.0)
    assert first.wait(60) == 0, first.stderr.read()
    previous = "run0"
    for k, delay in enumerate((0.0, 0.03, 0.08, 0.13, 0.19, 0.26, 0.4), 1):
        tag = f"run{k}{'odd' if k % 2 else ''}"
        proc = _start(out, tag)
        assert proc.stdout.readline().strip() == "writing"
        time.sleep(delay)
        proc.send_signal(sig)
        rc = proc.wait(60)
        found = _complete_set(out)
        assert found in (previous, tag)
        if sig != signal.SIGKILL:  # SIGINT / SIGTERM wait for the save: the new set is there
            # (130 / 143 from a signal during the save; after it, the process ends as it ends)
            assert found == tag and rc in (128 + sig, 0, -sig), (rc, found, proc.stderr.read())
        assert (out / "user" / "keep.txt").read_text() == "keep"
        previous = found
    rerun = _start(out, "final", pause=0.0)  # a rerun clears what a killed switch left beside the folder
    assert rerun.wait(60) == 0
    assert _complete_set(out) == "final"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(SET_PREFIX)]


def test_a_save_joins_the_lock_its_run_holds_and_another_holder_is_refused(tmp_path):
    out = tmp_path / "res"
    with locked(str(out), "optimize run"):  # the CLI holds it; the save joins it
        write_set(str(out), {"a.txt": lambda p: write_text(p, "x a\n")}, "result.json", {"tag": "x"})
        with pytest.raises(ConfigError, match="in use by another optimize run"):  # a second holder is refused
            with locked(str(out), "optimize run"):
                pass
        code = "from trackopt.io import locked\nwith locked(%r, 'optimize run'): pass" % str(out)
        other = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
        assert other.returncode != 0 and "is in use by another optimize run" in other.stderr
    assert _complete_set(out) == "x"


@pytest.mark.slow
def test_a_second_optimize_into_the_same_folder_is_refused_before_its_work(tmp_path):
    out = tmp_path / "res"
    with locked(str(out), "optimize run"):  # as a first run holds it from the start of its work
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, "-m", "trackopt.optimize", config_path("paper_wagon.yaml"),
                               "--starts", "2", "--out", str(out)], cwd=ROOT, capture_output=True, text=True)
        elapsed = time.perf_counter() - t0
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith("error: --out:")
    assert "in use by another optimize run" in proc.stderr and "Traceback" not in proc.stderr
    assert "outer" not in proc.stderr  # refused before the optimiser's first iteration
    assert elapsed < 60


def test_config_errors_are_not_caught_as_write_errors(tmp_path):
    with pytest.raises(ConfigError):
        with locked(str(tmp_path / "x")):
            raise ConfigError("--out", "bad")


def test_a_full_disk_while_saving_keeps_the_previous_set_and_says_so_in_one_line(tmp_path, capsys):
    import errno

    from trackopt.cli import main_wrapper

    out = tmp_path / "res"
    write_set(str(out), {"f0.txt": lambda p: write_text(p, "old f0\n")}, "result.json", {"tag": "old"})

    def full(path):
        raise OSError(errno.ENOSPC, "No space left on device", path)

    def main(argv):
        write_set(str(out), {"f0.txt": lambda p: write_text(p, "new f0\n"), "f1.png": full}, "result.json",
                  {"tag": "new"})
        return 0

    assert main_wrapper(main, []) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: cannot write the output: No space left on device (")
    assert _complete_set(out) == "old"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(SET_PREFIX)]
