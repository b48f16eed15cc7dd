"""A vehicle on a continuously supported rail: receptance coupling at the wheels (moving irregularity).

The vehicle network stands on its vertical track inputs through its wheel–rail contact springs (the
``pitch_plane`` template with ``track: elastic``, or any network whose wheels end on inputs). On a real
track the lower end of each contact is the rail, which deflects under all the wheel loads. In the
moving-irregularity model (the vehicle stands still and the roughness is pulled between wheel and rail,
valid well below the track's critical speed, :func:`.continuous.critical_speed`) the rail's displacement
under wheel i is

    z_r,i = −Σ_j A_ij ΔQ_j,     A_ij = α(x_i − x_j, ω) / rails,

with α the rail's point (i = j) and transfer receptance (:func:`.continuous.receptance`) and ΔQ_j the
dynamic wheel load (positive pressing down, the ``wheel_force`` output). The rail displacement acts on the
contact exactly like a track input, so with H_Q the vehicle's wheel-load FRF matrix (per unit input,
no delays) and r_i = e^{iωx_i/V} the profile at the wheels,

    u = r + z_r = r − A H_Q u   ⇒   u = (I + A H_Q)⁻¹ r,     y = H_y u,     ΔQ = H_Q u.

For a single wheel this is the classical ΔQ = r/(α_R + α_C + α_W) of wheel, contact and rail
receptances (Thompson 2009, ch. 5; sign: r positive up). ``rails=2`` for a plane model whose wheelset
stands for both wheels: each rail carries half the load.

Left out: the moving load's Doppler effect and the parametric excitation of a discretely supported rail
(sleeper passing; :mod:`.discrete` has the discrete rail's receptances), lateral inputs.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from ..assembly import network_of, wheel_positions
from ..frequency import output_frf
from ..outputs import OutputSet, outputs
from .continuous import receptance

__all__ = ["CoupledResponse", "wheel_load_outputs", "coupled_track_frf"]


class CoupledResponse(NamedTuple):
    """FRFs per m of track profile of a vehicle on a continuous rail (:func:`coupled_track_frf`).

    Attributes
    ----------
    y : (nw, p) complex
        The outputs.
    wheel_force : (nw, m) complex
        Dynamic wheel loads ΔQ_i, N/m (positive pressing down).
    rail_displacement : (nw, m) complex
        Rail displacement under each wheel z_r,i, m/m (positive up).
    """

    y: object
    wheel_force: object
    rail_displacement: object


def wheel_load_outputs(model) -> OutputSet:
    """The wheel-load outputs of every track input of ``model`` (all must be vertical inputs under
    contacts that end on them: a track already modelled by bodies cannot take a second one)."""
    net = network_of(model)
    if not net.inputs or any(inp.direction != "z" for inp in net.inputs):
        raise ValueError("receptance coupling needs a model whose track inputs are all vertical")
    for el in net.elements:
        if (el.a.kind == "body" and el.a.input) or (el.b.kind == "body" and el.b.input):
            raise ValueError(f"element '{el.name}' already stands on a modelled track (an input carried by a "
                             "body): couple a continuous rail to a vehicle on rigid track inputs instead")
    return outputs(model, [("wheel_force", inp.name) for inp in net.inputs])


def coupled_track_frf(model, outs: OutputSet, params, track_params, speed_m_s, w, *, beam: str = "euler",
                      layers: int = 2, rails: int = 2, wheel_outs: OutputSet | None = None) -> CoupledResponse:
    """FRF from one track profile to ``outs`` with the vehicle on an infinite, continuously supported rail.

    Parameters
    ----------
    model : Model or Network
        The vehicle, its wheels on contact springs to vertical track inputs.
    outs : OutputSet
        Vehicle outputs (:func:`trackopt.outputs.outputs`).
    params : dict
        Vehicle parameters, SI (traceable).
    track_params : dict
        Rail and support (:func:`.rail.track_parameters`), SI (traceable).
    speed_m_s : float
        V > 0, m/s (the wheel delays x_i/V).
    w : (nw,) array
        rad/s, > 0.
    beam, layers : static
        As in :func:`.continuous.receptance`.
    rails : int, static
        How many rails one wheel-load output stands on: 2 for a plane model's wheelset, 1 for one wheel.
    wheel_outs : OutputSet, optional
        :func:`wheel_load_outputs` of the model, when built already.

    Returns
    -------
    CoupledResponse
    """
    net = network_of(model)
    wheel_outs = wheel_load_outputs(model) if wheel_outs is None else wheel_outs
    w = jnp.asarray(w, dtype=float)
    h_y = output_frf(model, outs, params, w)  # (nw, p, m)
    h_q = output_frf(model, wheel_outs, params, w)  # (nw, m, m)
    x = wheel_positions(net, params)
    dx = jnp.abs(x[:, None] - x[None, :])
    a = receptance(track_params, w[:, None, None], dx[None], beam=beam, layers=layers) / rails  # (nw, m, m)
    m = x.shape[0]
    r = jnp.exp(1j * w[:, None] * x[None, :] / speed_m_s)  # (nw, m)
    u = jnp.linalg.solve(jnp.eye(m) + a @ h_q, r[..., None])[..., 0]
    return CoupledResponse(jnp.einsum("wpm,wm->wp", h_y, u), jnp.einsum("wqm,wm->wq", h_q, u), u - r)
