"""Every dolfinx-version-specific call of the project, and nowhere else.

Written for dolfinx 0.5.2 (Debian 12).  For dolfinx 0.9 (Debian 13) the changes are:
``ufl.FiniteElement``/``ufl.MixedElement`` + ``fem.FunctionSpace`` -> ``basix.ufl.element`` /
``basix.ufl.mixed_element`` + ``fem.functionspace``; ``u.vector`` -> ``u.x.petsc_vec``;
``form_compiler_params``/``jit_params`` -> ``..._options``.
"""
from __future__ import annotations

import logging

import numpy as np
import ufl
from dolfinx import fem, io, mesh
from petsc4py import PETSc

DOLFINX_VERSION = "0.5"

# dolfinx 0.5's JIT (through setuptools) reports every C compilation on the root logger at
# INFO level and raises the root logger's level to show it: drop those records.
logging.getLogger().addFilter(lambda record: record.levelno >= logging.WARNING)


def interval_mesh(comm, n_cells: int):
    """Uniform mesh of [0, 1] with ``n_cells`` cells."""
    return mesh.create_interval(comm, n_cells, [0.0, 1.0])


def mixed_space(msh, degree_u: int, degree_mu: int):
    """Lagrange(degree_u) x Lagrange(degree_mu) on ``msh``."""
    cell = msh.ufl_cell()
    Pu = ufl.FiniteElement("Lagrange", cell, degree_u)
    Pm = ufl.FiniteElement("Lagrange", cell, degree_mu)
    return fem.FunctionSpace(msh, ufl.MixedElement([Pu, Pm]))


def scalar_space(msh, degree: int = 1):
    return fem.FunctionSpace(msh, ("Lagrange", degree))


def petsc_vec(f: fem.Function) -> PETSc.Vec:
    """The PETSc vector of a Function."""
    return f.vector


def form(expr, jit_options: dict | None = None):
    return fem.form(expr, jit_params=jit_options or {})


def expression(expr, V):
    """A compiled expression to interpolate ``expr`` into the space ``V``."""
    return fem.Expression(expr, V.element.interpolation_points())


def vertex_tags(msh, points: dict[int, float]):
    """Facet (vertex) tags of a 1-D mesh: {tag: x coordinate}."""
    fdim = msh.topology.dim - 1
    idx, val = [], []
    for tag, x0 in points.items():
        f = mesh.locate_entities_boundary(msh, fdim, lambda x, x0=x0: np.isclose(x[0], x0))
        idx.append(f)
        val.append(np.full(f.shape, tag, dtype=np.int32))
    idx = np.concatenate(idx).astype(np.int32)
    val = np.concatenate(val)
    order = np.argsort(idx)
    return mesh.meshtags(msh, fdim, idx[order], val[order]), fdim


def sub_dofs(W, i: int, fdim: int, facets):
    """Dofs of sub-space ``i`` of ``W`` on ``facets`` (for a constant Dirichlet value)."""
    return fem.locate_dofs_topological(W.sub(i), fdim, facets)


def zero_bc(W, i: int, dofs):
    return fem.dirichletbc(PETSc.ScalarType(0.0), dofs, W.sub(i))


def constant_bc(W, i: int, dofs, value: fem.Constant):
    """Dirichlet condition on sub-space ``i`` with a (changeable) Constant value."""
    return fem.dirichletbc(value, dofs, W.sub(i))


def xdmf_file(comm, path: str):
    return io.XDMFFile(comm, path, "w")


def assemble_scalar(comm, compiled_form) -> float:
    """Global value of a compiled 0-form."""
    from mpi4py import MPI
    return comm.allreduce(fem.assemble_scalar(compiled_form), op=MPI.SUM)
