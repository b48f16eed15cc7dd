"""Private numerics shared by the core: linear solves, eigen-solvers with derivative rules and their
tolerances, safe operations, the band integral and chunked batching. Not a public API: import the public
modules (``trackopt.frequency``, ``trackopt.modal``, ...) instead."""

__all__: list[str] = []
