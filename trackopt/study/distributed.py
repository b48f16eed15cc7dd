"""Several processes on several hosts: ``jax.distributed.initialize`` for ``python -m trackopt.study
--distributed``, its options checked before anything starts JAX's backend.

Under SLURM, Open MPI, a TPU pod or Kubernetes jax finds the cluster itself; elsewhere the coordinator's
address, the number of processes and this process' id are given (``--coordinator HOST:PORT
--num-processes N --process-id I``). A process other than 0 first waits for the coordinator's port, and a
watchdog ends a process whose peers never connect with one line rather than jax's abort.
"""

from __future__ import annotations

import os
import socket
import sys
import threading
import time

import jax

from ..cli import EXIT_BAD_INPUT
from ..errors import ConfigError

__all__ = ["initialize_distributed", "cluster_detected", "DEFAULT_COORDINATOR_TIMEOUT"]

#: Seconds --distributed waits for the coordinator and the other processes (jax's own default).
DEFAULT_COORDINATOR_TIMEOUT = 300


def cluster_detected() -> bool:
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


def initialize_distributed(args) -> None:
    """``jax.distributed.initialize`` from the CLI's options (``distributed``, ``coordinator``,
    ``num_processes``, ``process_id``, ``coordinator_timeout``), each checked first; every failure is a
    one-line ConfigError naming the option, and a coordinator or peers not connected within the timeout end
    the process with one line and exit code 2 (jax would abort it with a C++ check)."""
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
    detected = cluster_detected()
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
