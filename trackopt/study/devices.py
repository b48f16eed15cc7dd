"""Device dispatch of a study: one chunk of designs split along the design axis over every JAX device.

:class:`Sharded` is what :func:`trackopt.study.run` evaluates each chunk with: ``x`` (k, d) designs in,
(k, m) outputs out, the rows computed on the devices at once (one after another for several CPU devices on
jaxlib 0.10.2–0.11, see :class:`Sharded`). With several processes (``jax.distributed``)
each computes its own devices' rows and the rows are gathered on every process; the module docstring of
:mod:`trackopt.study` tells how to force several CPU devices or start several hosts.
"""

from __future__ import annotations

import jax
import numpy as np

from .._compile.flags import cpu_devices_one_at_a_time

__all__ = ["Sharded"]


class Sharded:
    """``vmap(fn)`` over a chunk split along the design axis over every device of ``jax.devices()``.

    The chunk's layout is a ``NamedSharding`` over a one-axis ``Mesh`` of all devices; each process runs
    the *same* jitted single-device program on each of its devices' rows (dispatch is asynchronous, so the
    devices run at once) rather than one SPMD-partitioned program. XLA compiles a partitioned module
    differently from a single-device one (reductions, constant folding), which changes results in the last
    bit; one program per device makes the table a one-device run's whose chunks are each device's share
    (tested bit for bit with 4 and 2 forced CPU devices), at the cost of one backend compile per device
    (cached on disk by the CLI). Against other chunk sizes the last bit can differ: XLA may vectorise a
    batch of another size differently, and an eigenvalue moves by up to ~ε‖K‖ (measured: 1e-11 relative
    in the ICE's second frequency between 8- and 16-row chunks, its wheelsets' modes setting ‖K‖).

    Several CPU devices on jaxlib 0.10.2–0.11 run one after another (each device's rows are waited for
    before the next device starts): two devices running LAPACK calls at once hang there
    (:func:`trackopt._xla.cpu_devices_one_at_a_time`). The rows and their bits are the same either way.
    """

    def __init__(self, fn, n_out: int):
        from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

        self.f = jax.jit(jax.vmap(fn))
        self.devices = jax.devices()
        self.n_dev = len(self.devices)
        self.n_out = n_out
        self.sharding = NamedSharding(Mesh(np.array(self.devices), ("d",)), P("d", None))
        self.one_at_a_time = cpu_devices_one_at_a_time(self.devices)

    def __call__(self, x, rows):
        """Outputs (len(x), n_out) of the designs ``x`` (k, d), padded to ``rows`` (a multiple of n_dev)."""
        pad = rows - x.shape[0]
        xp = np.concatenate([x, np.repeat(x[:1], pad, axis=0)]) if pad else x
        index = self.sharding.addressable_devices_indices_map(xp.shape)
        parts = []
        for d, i in index.items():
            y = self.f(jax.device_put(xp[i], d))
            if self.one_at_a_time:
                y.block_until_ready()
            parts.append((i[0].start or 0, d, y))
        if jax.process_count() > 1:
            from jax.experimental import multihost_utils

            y = jax.make_array_from_single_device_arrays((rows, self.n_out), self.sharding, [p[2] for p in parts])
            y = np.asarray(multihost_utils.process_allgather(y, tiled=True))
        else:
            y = np.concatenate([np.asarray(p[2]) for p in sorted(parts, key=lambda p: p[0])])
        return y[: x.shape[0]]
