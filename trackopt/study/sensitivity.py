"""Local sensitivities: normalised elasticities ``∂ ln y / ∂ ln p`` of outputs to parameters, by autodiff.

An elasticity of 0.5 means that a 1 % change of the parameter changes the output by 0.5 %; for a
single-DOF oscillator ``ω = √(k/m)`` has elasticities +0.5 to k and −0.5 to m. They are computed by
forward-mode differentiation (``jax.jacfwd``) of the outputs with respect to the logarithms of the
parameters, ``E_ij = (∂y_i/∂ ln p_j) / y_i``, at one design (one forward pass per parameter).
Outputs read off a grid by an arg-max (the peak frequency of a study) are piecewise constant: their
elasticity would be 0, so :func:`study_elasticities` leaves them out; a constraint margin near 0 has a
large elasticity by construction (it divides by y).

``python -m trackopt.study STUDY.yaml --sensitivity`` writes them for a study's outputs and parameters at
the config's values (:func:`study_elasticities`).
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Mapping, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from ..io import write_set, write_text

__all__ = ["Elasticities", "elasticities", "study_elasticities"]


@dataclasses.dataclass
class Elasticities:
    """Elasticities of ``outputs`` to ``parameters`` at ``at``.

    Attributes
    ----------
    values : (m, d) numpy array
        ``∂ ln y_i / ∂ ln p_j`` (dimensionless); NaN where ``y_i`` is 0 or not finite.
    outputs : tuple of str
        Row names (m).
    parameters : tuple of str
        Column names (d).
    y : (m,) numpy array
        Output values at the design.
    at : dict
        The design, {parameter: SI value}.
    """

    values: np.ndarray
    outputs: tuple
    parameters: tuple
    y: np.ndarray
    at: dict

    def without_grid_outputs(self) -> "Elasticities":
        """The same without outputs read off the frequency grid (``peak_frequency``): they are piecewise
        constant, so their AD derivative (0) says nothing about how the peak moves."""
        keep = [i for i, name in enumerate(self.outputs) if not name.startswith("peak_frequency")]
        return Elasticities(self.values[keep], tuple(self.outputs[i] for i in keep), self.parameters,
                            self.y[keep], self.at)

    def table(self, digits: int = 3) -> str:
        """A markdown table: one row per output (its value, then its elasticity to each parameter)."""
        head = "| output | value | " + " | ".join(f"∂ln y/∂ln {p}" for p in self.parameters) + " |"
        rule = "|---|---:|" + "---:|" * len(self.parameters)
        rows = [head, rule]
        for i, name in enumerate(self.outputs):
            cells = ["" if not np.isfinite(e) else f"{e:+.{digits}f}" for e in self.values[i]]
            rows.append(f"| {name} | {self.y[i]:.5g} | " + " | ".join(cells) + " |")
        return "\n".join(rows)

    def to_csv(self) -> str:
        """CSV text: output, value, one column per parameter (repr-exact floats)."""
        lines = ["output,value," + ",".join(self.parameters)]
        for i, name in enumerate(self.outputs):
            quoted = f'"{name}"' if "," in name else name
            lines.append(",".join([quoted, repr(float(self.y[i]))] + [repr(float(e)) for e in self.values[i]]))
        return "\n".join(lines) + "\n"

    def to_json(self) -> dict:
        """The elasticities as plain data: outputs, parameters, the design, values and elasticities (NaN as
        null when written)."""
        return {"outputs": list(self.outputs), "parameters": list(self.parameters),
                "at": {k: float(v) for k, v in self.at.items()}, "values": [float(x) for x in self.y],
                "elasticities": [[float(e) for e in row] for row in self.values]}

    def plot(self, **kwargs) -> dict:
        """The figures: ``{"elasticities.png": heatmap}`` (outputs × parameters,
        :func:`trackopt.plots.elasticity_heatmap`; ``kwargs`` go to it)."""
        from ..plots import elasticity_heatmap

        return {"elasticities.png": elasticity_heatmap(self, **kwargs)}

    def save(self, out: str, progress: Callable[[str], None] | None = None) -> list[str]:
        """Write ``elasticities.csv``, ``elasticities.md``, the figures and ``elasticities.json`` (last,
        listing the set) into ``out`` as one result set (:func:`trackopt.io.write_set`); returns the paths."""
        from .. import plots

        say = progress or (lambda msg: None)
        files = {"elasticities.csv": lambda path: write_text(path, self.to_csv()),
                 "elasticities.md": lambda path: write_text(path, self.table() + "\n")}
        files.update({name: (lambda path, fig=fig: plots.save(fig, path)) for name, fig in self.plot().items()})
        written = write_set(out, files, "elasticities.json", self.to_json(), "sensitivity study")
        for path in written:
            say(f"wrote {path}")
        return written


def elasticities(fn: Callable, params: Mapping[str, float], output_names: Sequence[str] | None = None
                 ) -> Elasticities:
    """Elasticities ``∂ ln y_i / ∂ ln p_j`` of ``fn``'s outputs at ``params``, by ``jax.jacfwd``.

    Parameters
    ----------
    fn : callable
        Pure JAX function of a {name: value} mapping returning a (m,) array (or a scalar).
    params : mapping
        The design, {name: SI value}; every value must be positive (the derivative is in ln p).
    output_names : sequence of str, optional
        Row names; default ``y_1 … y_m``.

    Returns
    -------
    Elasticities

    Examples
    --------
    >>> import jax.numpy as jnp
    >>> e = elasticities(lambda p: jnp.sqrt(p["k"] / p["m"])[None], {"k": 4.0, "m": 1.0}, ["omega"])
    >>> e.values.round(6).tolist()
    [[0.5, -0.5]]
    """
    names = tuple(params)
    p0 = np.array([float(params[n]) for n in names])
    if not np.all(p0 > 0):
        bad = names[int(np.argmin(p0 > 0))]
        raise ValueError(f"elasticities need positive parameter values; {bad} = {params[bad]!r}")

    def of_log(s):
        return jnp.atleast_1d(fn({n: jnp.exp(s[j]) for j, n in enumerate(names)}))

    s0 = jnp.log(jnp.asarray(p0))
    y = np.asarray(jax.jit(of_log)(s0))
    jac = np.asarray(jax.jit(jax.jacfwd(of_log))(s0))  # (m, d): ∂y/∂ln p
    ok = np.isfinite(y) & (y != 0)
    values = np.where(ok[:, None], jac / np.where(ok, y, 1.0)[:, None], np.nan)
    rows = tuple(output_names) if output_names is not None else tuple(f"y_{i + 1}" for i in range(y.size))
    if len(rows) != y.size:
        raise ValueError(f"{len(rows)} output names for {y.size} outputs")
    return Elasticities(values, rows, names, y, dict(zip(names, p0.tolist())))


def study_elasticities(study, at: Mapping[str, float] | None = None) -> Elasticities:
    """Elasticities of a study's outputs to its parameters at ``at`` (default: the config's values)."""
    from .outputs import evaluate_fn

    model = study.model
    ev = evaluate_fn(model, study.design.names, study.outputs, f_hz=study.f_hz, speed_m_s=study.speed_m_s)
    point = {n: float(model.value(n)) for n in ev.parameters}
    point.update(at or {})
    return elasticities(ev.of_params, point, ev.columns).without_grid_outputs()
