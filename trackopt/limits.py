"""How much of the machine one run may take: the memory limit that the CLIs check their estimates against.

A run that would need more is refused up front with its estimate and the option that lowers it, rather
than being killed by the kernel midway (or slowing a shared machine to a crawl).
"""

from __future__ import annotations

import dataclasses
import os

from .errors import ConfigError

__all__ = ["MEMORY_FRACTION", "MEMORY_FALLBACK_BYTES", "memory_limit", "physical_memory", "MemoryBudget",
           "output_bytes", "PROFILE_POINT_BYTES"]

#: A run is refused when its estimated memory exceeds this fraction of the physical memory: the rest is
#: the operating system's, other programs' and the estimate's margin.
MEMORY_FRACTION = 0.5
#: The cap where the physical memory cannot be read (no ``os.sysconf``), bytes.
MEMORY_FALLBACK_BYTES = 8e9


def physical_memory() -> float | None:
    """The machine's physical memory, bytes (``os.sysconf``), or None where it cannot be read."""
    try:
        phys = float(os.sysconf("SC_PHYS_PAGES")) * float(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None
    return phys if phys > 0 else None


def memory_limit() -> tuple[float, str]:
    """The memory one run may use, bytes, and where that number comes from (for messages)."""
    phys = physical_memory()
    if phys is not None:
        return MEMORY_FRACTION * phys, f"half the {phys / 1e9:.3g} GB of physical memory"
    return MEMORY_FALLBACK_BYTES, (f"the {MEMORY_FALLBACK_BYTES / 1e9:.3g} GB cap used where the physical memory "
                                   "is unknown")


# ----- resource guard ------------------------------------------------------------------------------------
#: Bytes per point of a sampled profile (random or CSV): the samples, the synthesis (FFT, phases,
#: amplitudes) and the spline's slopes and intervals evaluated at each solver stage (measured: about
#: 175-300 B/point on the 2-DOF wagon).
PROFILE_POINT_BYTES = 320.0
#: Bytes per stored value of the output arrays, with the temporaries of their evaluation (x2).
_ARRAY_VALUE_BYTES = 16.0
#: Bytes per written value: its CSV text, the row strings, the figure's copy (measured with the arrays:
#: 500-900 B per output time on the 2-DOF wagon).
_WRITTEN_VALUE_BYTES = 80.0


def _gb(nbytes: float) -> str:
    return f"{nbytes / 1e9:.3g} GB"


def output_bytes(n_times: float, n_dof: int, n_state: int, n_inputs: int, n_outputs: int) -> float:
    """Estimated memory of the output side of a run, bytes: per output time the trajectory (t, q, v, a,
    u, u', y and the solver's saved states x, x', z) and the written rows (CSV text, figure), plus the
    solver's own state (stages, an implicit solver's Jacobian)."""
    values = 1 + 3 * n_dof + 2 * n_inputs + n_outputs + 3 * n_state
    written = 1 + n_outputs + n_inputs
    per_time = _ARRAY_VALUE_BYTES * values + _WRITTEN_VALUE_BYTES * written
    solver_state = 8.0 * (16 * n_state + 4 * n_state * n_state)
    return float(n_times) * per_time + solver_state


@dataclasses.dataclass
class MemoryBudget:
    """Memory committed so far against the limit; :meth:`take` refuses what would exceed it."""

    limit: float
    source: str
    used: float = 0.0

    def take(self, nbytes: float, path: str, what: str, fix: str) -> None:
        """Commit ``nbytes`` for ``what`` or raise a one-line ConfigError at ``path`` naming the estimate,
        the limit and ``fix`` (the option that lowers it)."""
        total = self.used + float(nbytes)
        if not total <= self.limit:
            raise ConfigError(path, f"{what} needs about {_gb(total)} of memory, over the limit of "
                                    f"{_gb(self.limit)} ({self.source}); {fix}")
        self.used = total

    def points_left(self) -> int:
        """How many sampled-profile points still fit."""
        return max(0, int((self.limit - self.used) // PROFILE_POINT_BYTES))

