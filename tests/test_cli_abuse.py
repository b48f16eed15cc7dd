"""Bad, hostile and oversized input through the real CLIs: every
case ends with exit code 0 or 2, no traceback, a message naming the path, option or key, within 60 s, and
the whole run stays under 2 GB of resident memory. One subprocess runs all cases (``tests/cli_cases.py``),
so JAX is imported once."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

import pytest

from conftest import ROOT, config_path

WAGON = config_path("paper_wagon.yaml")


def _files(tmp):
    bomb = ['a: &a ["x", "x", "x", "x", "x", "x", "x", "x", "x"]']
    for i in range(1, 9):
        bomb.append(f"{chr(97 + i)}: &{chr(97 + i)} [" + ", ".join([f"*{chr(96 + i)}"] * 9) + "]")
    files = {
        "bomb.yaml": "name: bomb\ndescription:\n" + "".join(f"  {l}\n" for l in bomb) + "vehicle:\n  parameters: {M_w: *i}\n",
        "passwd": "".join(f"user{i}:x:{i}:{i}::/home/user{i}:/bin/sh\n" for i in range(200)),
        "ansi.yaml": re.sub(r"(?m)^name: .*$", r'name: "\\e]0;T\\a\\e[2J x"', open(WAGON, encoding="utf-8").read(), 1),
        "afile": "not a folder\n",
        "huge_chunk.yaml": ("study:\n  config: " + WAGON + "\n  design:\n    type: grid\n    parameters:\n"
                            "      K_w: {min: 300 kN/m, max: 6000 kN/m, points: 3000}\n"
                            "      D_w: {min: 5 kN*s/m, max: 300 kN*s/m, points: 3000}\n"
                            "  outputs: [frequencies, peak_transmissibility]\n  chunk_size: 10000000\n"),
        "lhs_huge.yaml": ("study:\n  config: " + WAGON + "\n  design:\n    type: lhs\n    n: 1000000000\n    parameters:\n"
                          "      K_w: {min: 300 kN/m, max: 6000 kN/m}\n      D_w: {min: 5 kN*s/m, max: 300 kN*s/m}\n"
                          "  outputs: [frequencies]\n  chunk_size: 4096\n"),
        "mass_zero.yaml": ("study:\n  config: " + WAGON + "\n  design:\n    type: grid\n    parameters:\n"
                           "      M_w: {min: 0 t, max: 40 t, scale: linear, points: 3}\n  outputs: [frequencies]\n"),
    }
    files["biglist.yaml"] = "[" + ",".join(["1"] * 1_900_000) + "]\n" + open(WAGON, encoding="utf-8").read()
    os.mkfifo(tmp / "fifo.yaml")  # open() would block until a writer comes
    (tmp / "nonutf8.yaml").write_bytes(b"name: caf\xe9\nvehicle: {}\n")
    for name, text in files.items():
        (tmp / name).write_text(text, encoding="utf-8")
    return tmp


def _cases(tmp):
    t = str(tmp)
    c = [
        ("alias bomb", "analyze", [f"{t}/bomb.yaml"], 2, "expand to more than"),
        ("endless device", "analyze", ["/dev/zero"], 2, "not a regular file"),
        ("not a config", "analyze", [f"{t}/passwd"], 2, "expected a mapping"),
        ("not UTF-8", "analyze", [f"{t}/nonutf8.yaml"], 2, "not UTF-8"),
        ("escape codes in name", "analyze", [f"{t}/ansi.yaml"], 2, "name: expected one line of printable text"),
        ("--out is a file", "analyze", [WAGON, "--out", f"{t}/afile"], 2, "--out"),
        ("--out /proc", "analyze", [WAGON, "--out", "/proc/x/y"], 2, "--out"),
        ("seed beyond 64 bits", "optimize", [WAGON, "--seed", "1" + "0" * 24], 2, "--seed"),
        ("no starts", "optimize", [WAGON, "--starts", "0"], 2, "--starts"),
        ("starts beyond the cap", "optimize", [WAGON, "--starts", "5000"], 2, "--starts must be from 1 to 4096"),
        ("a 1.9 M-item list under 4 MiB", "analyze", [f"{t}/biglist.yaml"], 2, "more than 100,000 values"),
        ("a FIFO as the config", "analyze", [f"{t}/fifo.yaml"], 2, "not a regular file"),
        ("a config given as a study", "study", [WAGON, "--out", f"{t}/t6"], 2, "this is a vehicle config, not a study"),
        ("a million seconds", "simulate", [WAGON, "--duration", "1e6 s", "--out", f"{t}/s1"], 2, "--dt"),
        ("a nanosecond step", "simulate", [WAGON, "--dt", "1 ns", "--out", f"{t}/s2"], 2, "--dt"),
        ("random dx 0", "simulate", [WAGON, "--input", "random:dx=0 m", "--out", f"{t}/s3"], 2, "dx"),
        ("random a million km", "simulate", [WAGON, "--input", "random:length=1e9 m", "--out", f"{t}/s4"], 2, "length"),
        ("field given twice", "simulate", [WAGON, "--input", "harmonic:amplitude=5 mm,amplitude=1 m",
                                           "--out", f"{t}/s5"], 2, "given twice"),
        ("huge chunk", "study", [f"{t}/huge_chunk.yaml", "--out", f"{t}/t1"], 2, "chunk_size"),
        ("LHS of 1e9, one chunk", "study", [f"{t}/lhs_huge.yaml", "--out", f"{t}/t2", "--max-chunks", "1",
                                            "--quiet"], 0, ""),
        ("zero mass axis", "study", [f"{t}/mass_zero.yaml", "--out", f"{t}/t3"], 2, "M_w"),
        ("max chunks -1", "study", [f"{t}/lhs_huge.yaml", "--out", f"{t}/t4", "--max-chunks", "-1"], 2, "--max-chunks"),
        ("distributed without a cluster", "study", [f"{t}/lhs_huge.yaml", "--out", f"{t}/t5", "--distributed"], 2,
         "--coordinator"),
    ]
    return [{"name": n, "cli": cli, "argv": argv, "rc": rc, "says": says} for n, cli, argv, rc, says in c]


@pytest.mark.slow
def test_every_abuse_case_ends_cleanly_fast_and_small(tmp_path):
    cases = _cases(_files(tmp_path))
    spec = tmp_path / "cases.json"
    spec.write_text(json.dumps(cases))
    env = dict(os.environ, MPLBACKEND="Agg")
    proc = subprocess.run([sys.executable, str(ROOT / "tests" / "cli_cases.py"), str(spec)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    got = {r["name"]: r for r in map(json.loads, proc.stdout.splitlines())}
    for case in cases:
        r = got[case["name"]]
        assert r["rc"] == case["rc"] and not r["traceback"], (case["name"], r)
        assert case["says"] in r["last"], (case["name"], r["last"])
        assert "\x1b" not in r["last"] and len(r["last"]) <= 400, case["name"]
        assert r["seconds"] < 60, (case["name"], r["seconds"])
    assert max(r["rss_mib"] for r in got.values()) < 2048


@pytest.mark.slow
def test_optimize_refuses_a_job_that_cannot_fit_before_compiling(tmp_path):
    """A 200-body chain with 4096 starts: refused with its estimate and the options that lower it, exit 2,
    one line, nothing compiled or written (the estimate is arithmetic on the problem's sizes)."""
    import sys
    import subprocess

    import yaml

    n = 200
    bodies = {f"b{i}": {"dofs": ["z"], "mass": "5 t"} for i in range(n)}
    elements = {"primary": {"from": "b0", "to": "track", "k": "k", "c": "c"}}
    elements.update({f"l{i}": {"from": f"b{i}", "to": f"b{i - 1}", "k": "k", "c": "c"} for i in range(1, n)})
    cfg = {"name": "chain", "vehicle": {"parameters": {"k": "2 MN/m", "c": "20 kN*s/m"}, "bodies": bodies,
                                        "inputs": {"track": {"x": 0}}, "elements": elements},
           "scenario": {"speed": {"nominal": "120 km/h", "min": "40 km/h", "max": "120 km/h"},
                        "track_spectrum": "fra4"},
           "design": {"variables": {"k": {"min": "0.5 MN/m", "max": "8 MN/m"}},
                      "objective": [{"type": "rms", "output": {"acceleration": f"b{n - 1}"}}],
                      "optimizer": {"starts": 4096}}}
    path = tmp_path / "chain.yaml"
    path.write_text(yaml.safe_dump(cfg))
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "trackopt.optimize", str(path), "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in proc.stderr
    assert "design.optimizer.starts" in lines[0] and "--starts" in lines[0] and "GB" in lines[0]
    assert not out.exists() or not any(out.iterdir())


def test_a_heartbeat_speaks_while_a_silent_stage_runs_and_stops_after():
    """trackopt.cli.Heartbeat: a line every interval until stopped (the optimiser's cold compilation),
    none after."""
    import time as _time

    from trackopt.cli import Heartbeat

    lines = []
    with Heartbeat(lambda t: f"working {t:.1f}", every_s=0.05, out=lines.append):
        _time.sleep(0.3)
    n = len(lines)
    _time.sleep(0.2)
    assert n >= 3 and len(lines) == n
    assert lines[0].startswith("working 0.")


def test_a_command_ends_with_every_line_it_printed_and_its_exit_status(tmp_path):
    """A CLI ends without the interpreter's clean-up once its outputs are written (trackopt.cli.run): what it
    printed to files (block-buffered streams) is all there, in order, and the exit status is the run's, for a
    finished run and for bad input."""
    out = tmp_path / "out"
    with open(tmp_path / "stdout", "w") as so, open(tmp_path / "stderr", "w") as se:
        proc = subprocess.run([sys.executable, "-m", "trackopt.analyze", WAGON, "--out", str(out)], stdout=so,
                              stderr=se, cwd=ROOT, timeout=300)
    assert proc.returncode == 0
    printed = (tmp_path / "stdout").read_text()
    written = (tmp_path / "stderr").read_text().splitlines()
    assert printed.endswith("\n") and "modes" in printed.lower()
    assert written[-1] == f"wrote {out / 'analysis.json'}" and (out / "analysis.json").exists()
    with open(tmp_path / "stderr2", "w") as se:
        proc = subprocess.run([sys.executable, "-m", "trackopt.analyze", str(tmp_path / "missing.yaml")],
                              stdout=subprocess.DEVNULL, stderr=se, cwd=ROOT, timeout=120)
    assert proc.returncode == 2
    lines = (tmp_path / "stderr2").read_text().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and "missing.yaml" in lines[0]
