"""Every dolfinx-version-specific call of the project, and nowhere else.

The rest of the code calls these functions (meshes, spaces, forms, expressions, PETSc
assembly, boundary conditions, files) and never a dolfinx API that differs between versions.
Written for dolfinx 0.5.2 (Debian 12).
"""
from __future__ import annotations

import logging

import dolfinx.fem.petsc  # noqa: F401  (fem.petsc: explicit import needed in newer dolfinx)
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


def expression(expr, V=None, points: np.ndarray | None = None):
    """A compiled expression of ``expr``, at the interpolation points of the space ``V`` or at
    the reference ``points``."""
    if points is None:
        points = V.element.interpolation_points()
    return fem.Expression(expr, points)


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


# ---------------------------------------------------------- PETSc assembly ----
def create_vector(compiled_form) -> PETSc.Vec:
    """A PETSc vector for the residual ``compiled_form``."""
    return fem.petsc.create_vector(compiled_form)


def create_matrix(compiled_form) -> PETSc.Mat:
    """A PETSc matrix for the Jacobian ``compiled_form``."""
    return fem.petsc.create_matrix(compiled_form)


def assemble_vector(b: PETSc.Vec, compiled_form) -> None:
    """Add the assembled ``compiled_form`` into ``b`` (local part, before ghost update)."""
    fem.petsc.assemble_vector(b, compiled_form)


def assemble_matrix(A: PETSc.Mat, compiled_form, bcs) -> None:
    """Assemble ``compiled_form`` into ``A`` with Dirichlet rows/columns of ``bcs`` (no
    final ``A.assemble()``)."""
    fem.petsc.assemble_matrix(A, compiled_form, bcs=bcs)


def apply_lifting(b: PETSc.Vec, forms, bcs, x0, alpha: float) -> None:
    """Lifting of the Dirichlet conditions ``bcs`` (one list per form) into ``b``."""
    fem.petsc.apply_lifting(b, forms, bcs, x0, alpha)


def set_bc(b: PETSc.Vec, bcs, x0=None, alpha: float = 1.0) -> None:
    """Dirichlet values (``alpha (g - x0)``) into ``b``."""
    if x0 is None:
        fem.petsc.set_bc(b, bcs)
    else:
        fem.petsc.set_bc(b, bcs, x0, alpha)


# ------------------------------------------------------------- expressions ----
def quadrature(cell_type_name: str, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """(points, weights) of the default quadrature of ``degree`` on a reference cell
    ("interval", "triangle", ...)."""
    import basix
    return basix.make_quadrature(getattr(basix.CellType, cell_type_name), degree)


def quadrature_points(cell_type_name: str, degree: int) -> np.ndarray:
    """Reference points of the default quadrature of ``degree`` on a cell."""
    return quadrature(cell_type_name, degree)[0]


def eval_expression(expr, msh, cells: np.ndarray) -> np.ndarray:
    """Values of the compiled expression ``expr`` on ``cells`` of ``msh``."""
    return expr.eval(cells)


def owned_cells(msh) -> np.ndarray:
    """Indices of the cells this process owns."""
    n = msh.topology.index_map(msh.topology.dim).size_local
    return np.arange(n, dtype=np.int32)
