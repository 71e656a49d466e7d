"""Discretisations kept between the runs of one process (sweeps, fits, the paper's cases).

Building a 1-D run (mesh, spaces, the UFL forms, their compiled kernels, the SNES's matrix
and vectors, the post-processing forms) costs about as much as solving it.  Everything that
a run's parameters enter only through ``dolfinx`` Constants (the material groups n, alpha,
chi0, chi1, beta, delta, the membrane's g_m and h/a) is kept here under a key of what the
forms are built from, and a later run with the same key only sets the Constants and the
initial state.  Meshes read from files are not kept (their setup is small against their
solve).  At most :data:`MAX_ENTRIES` discretisations are kept, the least recently used
dropped first.
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

from gelswell.model import constitutive as cl
from gelswell.model.parameters import Parameters

MAX_ENTRIES = 4
#: the material groups that are dolfinx Constants in the forms (fem/problem.py constants)
CONSTANTS = ("n", "alpha", "chi0", "chi1", "beta", "delta", "g_m", "h_over_a")


@dataclass
class Built:
    comm: object
    prob: object           # fem.problem.MixedProblem
    parts: tuple           # fem.snes.snes_parts
    post: object           # fem.post.Post
    weights: tuple | None = None  # fem.solver.DisplacementNorm._weights


_CACHE: "OrderedDict[tuple, Built]" = OrderedDict()


def key(params: Parameters) -> tuple | None:
    """What the forms of a 1-D run are built from (None: a mesh run, not kept)."""
    if params.geometry.on_mesh:
        return None
    num, m = params.numerics, params.material
    return (params.geometry, m.J0, m.stress_unit, params.membrane.law, m.permeability,
            m.mixing, m.network, num.n_elements,
            num.grading, num.degree_u, num.degree_mu, num.quadrature_degree, num.log_floor)


def get(params: Parameters, comm) -> Built | None:
    """The kept discretisation for ``params`` on ``comm``, its Constants set; or None."""
    k = key(params)
    built = _CACHE.get(k) if k is not None else None
    if built is None or built.comm is not comm:
        return None
    _CACHE.move_to_end(k)
    c = cl.Coefficients.from_parameters(params)
    built.prob.set_coefficients(c, CONSTANTS)
    built.post.set_coefficients(c)
    return built


def keep(params: Parameters, comm, built: Built) -> None:
    k = key(params)
    if k is None:
        return
    _CACHE[k] = built
    _CACHE.move_to_end(k)
    while len(_CACHE) > MAX_ENTRIES:
        _CACHE.popitem(last=False)


def clear() -> None:
    _CACHE.clear()
