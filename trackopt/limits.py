"""How much of the machine one run may take: the memory limit that the CLIs check their estimates against.

A run that would need more is refused up front with its estimate and the option that lowers it, rather
than being killed by the kernel midway (or slowing a shared machine to a crawl).
"""

from __future__ import annotations

import os

__all__ = ["MEMORY_FRACTION", "MEMORY_FALLBACK_BYTES", "memory_limit", "physical_memory"]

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
