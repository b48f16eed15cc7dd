"""``python -m trackopt.study STUDY.yaml [--out DIR] [--restart] [--max-chunks N] [--sensitivity]``.

A thin shell over :func:`trackopt.study.load_study` and :func:`trackopt.study.run` (or
:func:`trackopt.study.study_elasticities` with ``--sensitivity``). Bad input, a chunk too large for the
memory, a full disk and a coordinator that cannot be reached are one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
from importlib.metadata import version
import os
import socket
import sys
import threading
import time

import jax

from .. import interrupts
from .._compile.flags import cpu_devices_one_at_a_time
from ..cli import EXIT_BAD_INPUT, ProgressBar, run as _run, say as _say
from ..errors import ConfigError
from ..io import check_out_dir
from .definition import load_study
from .runner import Interrupted, run

__all__ = ["build_parser", "main", "DEFAULT_COORDINATOR_TIMEOUT"]

#: Seconds --distributed waits for the coordinator and the other processes (jax's own default).
DEFAULT_COORDINATOR_TIMEOUT = 300


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m trackopt.study",
                                description="Run a parameter study (grid, LHS or Sobol) chunk by chunk; "
                                            "rerun the same command to resume.")
    p.add_argument("study", help="study YAML")
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/<study file name>)")
    p.add_argument("--restart", action="store_true", help="discard the results in --out and start again")
    p.add_argument("--max-chunks", type=int, metavar="N", help="evaluate at most N chunks (N >= 1) now (resume later)")
    p.add_argument("--sensitivity", action="store_true",
                   help="instead of the study: elasticities d ln y / d ln p of every output to every study "
                        "parameter at the config's values (table, CSV and heatmap in --out)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--distributed", action="store_true", help="call jax.distributed.initialize() (several hosts)")
    p.add_argument("--coordinator", metavar="HOST:PORT", help="with --distributed: coordinator address")
    p.add_argument("--num-processes", type=int, help="with --distributed: number of processes")
    p.add_argument("--process-id", type=int, help="with --distributed: this process' id")
    p.add_argument("--coordinator-timeout", type=int, metavar="S", default=DEFAULT_COORDINATOR_TIMEOUT,
                   help="with --distributed: seconds to wait for the coordinator and every process "
                        f"(default {DEFAULT_COORDINATOR_TIMEOUT})")
    return p


def _cluster_detected() -> bool:
    """Whether jax.distributed would find the cluster by itself (SLURM, Open MPI, TPU, Kubernetes)."""
    try:
        from jax._src import clusters  # no public API tells; when this moves, let jax decide

        return any(env.is_env_present() for env in clusters.ClusterEnv._cluster_types
                   if not getattr(env, "opt_in_only_method", False))
    except Exception:  # noqa: BLE001
        return True


def _address(raw: str) -> tuple[str, int]:
    host, sep, port = raw.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError("--coordinator", f"expected HOST:PORT (a port from 1 to 65535), got {raw!r}")
    return host.strip("[]"), int(port)


def _reach(host: str, port: int, timeout: float, raw: str) -> None:
    """Wait up to ``timeout`` s for a TCP connection to the coordinator (process 0 may start later)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            with socket.create_connection((host, port), timeout=max(0.1, min(2.0, deadline - time.monotonic()))):
                return
        except OSError as exc:
            reason = exc.strerror or type(exc).__name__
            if time.monotonic() >= deadline:
                raise ConfigError("--coordinator", f"cannot reach the coordinator at {raw} within {timeout:g} s "
                                                   f"({reason}); start process 0 first, check the address, or "
                                                   "raise --coordinator-timeout") from None
        time.sleep(min(0.5, max(0.0, deadline - time.monotonic())))


def _initialize_distributed(args) -> None:
    """jax.distributed.initialize from the options, checked first; every failure is one line, exit 2."""
    if not args.distributed:
        for opt, value in (("--coordinator", args.coordinator), ("--num-processes", args.num_processes),
                           ("--process-id", args.process_id)):
            if value is not None:
                raise ConfigError(opt, "needs --distributed")
        return
    if args.coordinator_timeout < 1:
        raise ConfigError("--coordinator-timeout", f"expected a positive number of seconds, got "
                                                   f"{args.coordinator_timeout}")
    if args.num_processes is not None and args.num_processes < 1:
        raise ConfigError("--num-processes", f"expected a positive integer, got {args.num_processes}")
    if args.process_id is not None and not (
            0 <= args.process_id < (args.num_processes if args.num_processes is not None else 2**31)):
        raise ConfigError("--process-id", f"expected 0 <= id < --num-processes, got {args.process_id}")
    coordinator = args.coordinator or os.environ.get("JAX_COORDINATOR_ADDRESS")
    detected = _cluster_detected()
    if coordinator is None and not detected:
        raise ConfigError("--coordinator", "--distributed outside SLURM, Open MPI or a TPU pod needs the "
                                           "coordinator's address: --coordinator HOST:PORT --num-processes N "
                                           "--process-id I")
    host, port = _address(coordinator) if coordinator is not None else (None, None)
    if coordinator is not None and not detected:
        for opt, value in (("--num-processes", args.num_processes), ("--process-id", args.process_id)):
            if value is None:
                raise ConfigError(opt, "missing: --coordinator needs --num-processes and --process-id")
    timeout = args.coordinator_timeout
    if coordinator is not None and args.process_id not in (None, 0):  # process 0 runs the coordinator itself
        _reach(host, port, timeout, coordinator)

    # jax.distributed aborts the process (a C++ check, no exception) when its own timeout passes: a
    # watchdog ends it first with the one-line error.
    def give_up():
        print(f"error: --coordinator: jax.distributed did not connect {args.num_processes or 'all'} processes "
              f"through {coordinator or 'the cluster'} within {timeout} s; start every process, check the "
              "address, or raise --coordinator-timeout", file=sys.stderr, flush=True)
        os._exit(EXIT_BAD_INPUT)

    dog = threading.Timer(timeout, give_up)
    dog.daemon = True
    dog.start()
    kw = {k: v for k, v in (("coordinator_address", args.coordinator), ("num_processes", args.num_processes),
                            ("process_id", args.process_id)) if v is not None}
    try:
        jax.distributed.initialize(**kw, initialization_timeout=timeout + 60)
    except (RuntimeError, ValueError, TypeError) as exc:
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        raise ConfigError("--distributed", f"jax.distributed.initialize failed: {first}") from None
    finally:
        dog.cancel()


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.max_chunks is not None and args.max_chunks < 1:
        raise ConfigError("--max-chunks", f"expected a positive number of chunks, got {args.max_chunks}")
    _initialize_distributed(args)  # before anything starts JAX's backend
    from ..cli import enable_compilation_cache

    enable_compilation_cache()  # before the study: loading its model compiles the model's matrices
    study = load_study(args.study)
    out = args.out or os.path.join("out", os.path.splitext(os.path.basename(args.study))[0])
    check_out_dir(out)
    if args.sensitivity:
        from .sensitivity import study_elasticities

        with interrupts.abandonable("interrupted: nothing written"):
            el = study_elasticities(study)
        print(el.table())
        for path in el.save(out):
            _say(f"wrote {path}")
        return 0
    n_dev = len(jax.devices())
    serial = (f" (one after another: CPU devices running LAPACK calls at once hang on jaxlib "
              f"{version('jaxlib')})") if cpu_devices_one_at_a_time(jax.devices()) else ""
    _say(f"{study.name}: {study.n} designs ({study.design.type} over {', '.join(study.design.names)}), "
         f"{study.n_chunks} chunk(s) of {study.chunk_size}, {n_dev} device(s){serial} -> {out}")
    bar = None if args.quiet else ProgressBar()
    try:  # every chunk file is written atomically and results.csv is rebuilt on resume: an interrupt that a
        # compilation holds up may end the run at once
        with interrupts.abandonable(f"interrupted: the finished chunks are saved in {out}; rerun the same "
                                    "command to resume"):
            res = run(study, out, progress=bar, restart=args.restart, max_chunks=args.max_chunks)
    except Interrupted as exc:
        _say(f"\ninterrupted: {exc.saved}/{study.n} designs are saved in {out} (the finished chunks); "
             f"rerun the same command to resume")
        return interrupts.exit_status()
    invalid = (f"; {res['invalid']} not evaluated (non-physical designs: see the status column)"
               if res.get("invalid") else "")
    if res["status"] == "complete":
        if res["resumed_from"] == study.n and res["seconds"] == 0.0:
            _say(f"{out}: the study is already complete (use --restart to run it again){invalid}")
        else:
            _say(f"done: {study.n} designs, {res['designs_per_s']:.0f} designs/s{invalid}; results in {out}")
    else:
        _say(f"stopped after {res['done']}/{study.n} designs{invalid}; rerun the same command to resume")
    return 0


if __name__ == "__main__":
    _run(main)
