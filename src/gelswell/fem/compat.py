"""Every dolfinx-version-specific call of the project, and nowhere else.

Works with dolfinx 0.5.2 (Debian 12: ufl 2022.2, basix 0.5.1, petsc4py 3.18) and dolfinx 0.9.0
(Debian 13: ufl 2024.2, basix 0.9, petsc4py 3.22, numpy 2). Each difference is found by
feature detection (an attribute, a parameter name, an import), never from a version string:

- elements and spaces: ``ufl.FiniteElement``/``ufl.MixedElement`` + ``fem.FunctionSpace``
  (0.5) or ``basix.ufl.element``/``basix.ufl.mixed_element`` + ``fem.functionspace`` (0.9);
  ``fem.TensorFunctionSpace`` (0.5) or a shape in the element tuple (0.9);
- ``dolfinx.fem.petsc`` must be imported explicitly in 0.9 (0.5 imported it with ``fem``);
- a Function's PETSc vector: ``u.vector`` (0.5) or ``u.x.petsc_vec`` (0.9);
- ``fem.form``/``fem.Expression`` options: ``jit_params``/``form_compiler_params`` (0.5) or
  ``jit_options``/``form_compiler_options`` (0.9);
- ``Expression.eval(cells)`` (0.5) or ``Expression.eval(mesh, cells)`` (0.9);
- ``locate_entities_boundary`` needs the facet-to-cell connectivity made first in 0.9;
- PETSc 3.22 (Debian 13) reads ``-snes_divergence_tolerance -1`` as "the default" (1e4), not
  as "no test": :data:`SNES_NO_DIVERGENCE_TEST` is the value meaning "no test" in both.
The PETSc assembly calls (``fem.petsc.*``) keep their positional signatures in both
versions (only keyword names changed: ``scale`` -> ``alpha``); they are wrapped here all the
same, so that a later dolfinx that changes them needs changes in this file only.
Objects used directly elsewhere behave the same in both: ``fem.Function``, ``fem.Constant``,
``Function.x.array``, ``Function.sub(i).interpolate``, ``Function.interpolate(Expression)``,
``MeshTags.find``, ``tabulate_dof_coordinates``, ``geometry.x``, index maps.
"""
from __future__ import annotations

import inspect
import logging

import dolfinx.fem.petsc as _fem_petsc  # 0.9: not imported by dolfinx.fem itself
import numpy as np
import ufl
from dolfinx import fem, io, mesh
from petsc4py import PETSc

try:  # basix >= 0.7: elements for fem.functionspace
    import basix.ufl as _basix_ufl
except ImportError:  # basix 0.5: elements come from ufl
    _basix_ufl = None

#: fem.functionspace (0.7+) or the FunctionSpace class (0.5)
_functionspace = getattr(fem, "functionspace", None)
#: the new element API: basix.ufl elements given to fem.functionspace
NEW_ELEMENTS = (_functionspace is not None and _basix_ufl is not None
                and hasattr(_basix_ufl, "mixed_element"))
if _functionspace is None:
    _functionspace = fem.FunctionSpace

_FORM_PARAMS = inspect.signature(fem.form).parameters
#: keyword names of the JIT and form-compiler options of fem.form / fem.Expression
_JIT_KW, _FFCX_KW = (("jit_options", "form_compiler_options") if "jit_options" in _FORM_PARAMS
                     else ("jit_params", "form_compiler_params"))
#: Expression.eval takes the mesh first (0.9) or only the cells (0.5)
_EVAL_TAKES_MESH = "mesh" in inspect.signature(fem.Expression.eval).parameters

#: PETSc option value that switches the SNES divergence test off (-snes_divergence_tolerance):
#: -1 up to PETSc 3.21; PETSC_UNLIMITED (-3) from 3.22 on, where -1 (PETSC_DETERMINE) means
#: the default 1e4 and a Newton step that raises the residual 1e4-fold ends the solve
SNES_NO_DIVERGENCE_TEST = getattr(PETSc, "UNLIMITED", -1)

# dolfinx 0.5's JIT (through setuptools) reports every C compilation on the root logger at
# INFO level and raises the root logger's level to show it: drop those records.
logging.getLogger().addFilter(lambda record: record.levelno >= logging.WARNING)


# ------------------------------------------------------------------ meshes ----
def interval_mesh(comm, n_cells: int):
    """Uniform mesh of [0, 1] with ``n_cells`` cells."""
    return mesh.create_interval(comm, n_cells, [0.0, 1.0])


def cell_name(msh) -> str:
    """Name of the mesh's cell type ("interval", "triangle", ...)."""
    return msh.topology.cell_type.name


def vertex_tags(msh, points: dict[int, float]):
    """Facet (vertex) tags of a 1-D mesh: {tag: x coordinate}; returns (tags, fdim)."""
    tdim = msh.topology.dim
    fdim = tdim - 1
    msh.topology.create_connectivity(fdim, tdim)  # needed by locate_entities_boundary (0.9)
    idx, val = [], []
    for tag, x0 in points.items():
        f = mesh.locate_entities_boundary(msh, fdim, lambda x, x0=x0: np.isclose(x[0], x0))
        idx.append(f)
        val.append(np.full(f.shape, tag, dtype=np.int32))
    idx = np.concatenate(idx).astype(np.int32)
    val = np.concatenate(val)
    order = np.argsort(idx)
    return mesh.meshtags(msh, fdim, idx[order], val[order]), fdim


def mesh_from_arrays(comm, cell_name_: str, points, cells, facets, values):
    """(mesh, facet tags) of a linear simplex mesh given on one rank (the others pass empty
    arrays): ``points`` (n, gdim), ``cells`` and tagged ``facets`` as vertex indices (gmsh's
    vertex order is dolfinx's for linear simplices), facet ``values`` (int32).  The calls of
    dolfinx.io.gmshio.model_to_mesh, the same in 0.5 and 0.9 but for the coordinate element."""
    from dolfinx.cpp.graph import AdjacencyList_int32
    from dolfinx.io.utils import distribute_entity_data
    gdim = points.shape[1]
    if NEW_ELEMENTS:
        domain = ufl.Mesh(_basix_ufl.element("Lagrange", cell_name_, 1, shape=(gdim,)))
    else:
        domain = ufl.Mesh(ufl.VectorElement(
            "Lagrange", ufl.Cell(cell_name_, geometric_dimension=gdim), 1))
    msh = mesh.create_mesh(comm, np.asarray(cells, dtype=np.int64),
                           np.ascontiguousarray(points, dtype=np.float64), domain)
    tdim = msh.topology.dim
    ents, vals = distribute_entity_data(msh, tdim - 1, np.asarray(facets, dtype=np.int64),
                                        np.asarray(values, dtype=np.int32))
    msh.topology.create_connectivity(tdim - 1, tdim)
    msh.topology.create_connectivity(tdim - 1, 0)
    tags = mesh.meshtags_from_entities(msh, tdim - 1, AdjacencyList_int32(ents),
                                       np.asarray(vals, dtype=np.int32))
    return msh, tags


# ------------------------------------------------------------------ spaces ----
def _lagrange(msh, degree: int):
    """Scalar Lagrange element of ``degree`` on the mesh's cell (for a mixed element)."""
    if NEW_ELEMENTS:
        return _basix_ufl.element("Lagrange", msh.basix_cell(), degree)
    return ufl.FiniteElement("Lagrange", msh.ufl_cell(), degree)


def mixed_space(msh, degree_u: int, degree_mu: int):
    """Lagrange(degree_u) x Lagrange(degree_mu) on ``msh``."""
    Pu, Pm = _lagrange(msh, degree_u), _lagrange(msh, degree_mu)
    if NEW_ELEMENTS:
        return _functionspace(msh, _basix_ufl.mixed_element([Pu, Pm]))
    return _functionspace(msh, ufl.MixedElement([Pu, Pm]))


def vector_mixed_space(msh, degree_u: int, degree_mu: int, n_scalars: int = 1):
    """Vector Lagrange(degree_u) (geometric dimension) x ``n_scalars`` Lagrange(degree_mu)
    on ``msh``."""
    gdim = msh.geometry.dim
    Pm = [_lagrange(msh, degree_mu) for _ in range(n_scalars)]
    if NEW_ELEMENTS:
        Pu = _basix_ufl.element("Lagrange", msh.basix_cell(), degree_u, shape=(gdim,))
        return _functionspace(msh, _basix_ufl.mixed_element([Pu, *Pm]))
    Pu = ufl.VectorElement("Lagrange", msh.ufl_cell(), degree_u, dim=gdim)
    return _functionspace(msh, ufl.MixedElement([Pu, *Pm]))


def vector_space(msh, degree: int = 1):
    """Vector Lagrange(degree) space of the geometric dimension on ``msh``."""
    gdim = msh.geometry.dim
    if NEW_ELEMENTS:
        return _functionspace(msh, ("Lagrange", degree, (gdim,)))
    return fem.VectorFunctionSpace(msh, ("Lagrange", degree))


def scalar_space(msh, degree: int = 1, family: str = "Lagrange"):
    """Scalar ``family``(degree) space on ``msh``."""
    return _functionspace(msh, (family, degree))


def tensor_space(msh, family: str, degree: int, shape: tuple[int, ...]):
    """Tensor-valued ``family``(degree) space of value shape ``shape`` on ``msh``."""
    if NEW_ELEMENTS:
        return _functionspace(msh, (family, degree, tuple(shape)))
    return fem.TensorFunctionSpace(msh, (family, degree), shape=tuple(shape))


def sub_dofs(W, i: int, fdim: int, facets):
    """Dofs of sub-space ``i`` of ``W`` on ``facets`` (for a constant Dirichlet value)."""
    return fem.locate_dofs_topological(W.sub(i), fdim, facets)


def component_bc(W, i: int, j: int, fdim: int, facets, value):
    """Dirichlet condition on component ``j`` of the vector sub-space ``i`` of ``W`` on
    ``facets``, its value the callable ``value(x)`` (interpolated once)."""
    Wij = W.sub(i).sub(j)
    V, _ = Wij.collapse()
    g = fem.Function(V)
    g.interpolate(value)
    dofs = fem.locate_dofs_topological((Wij, V), fdim, facets)
    return fem.dirichletbc(g, dofs, Wij)


def component_dofs(W, i: int, j: int, fdim: int, facets):
    """(dofs in W, their coordinates (n, 3)) of component ``j`` of sub-space ``i`` on
    ``facets``: the ones this rank owns."""
    Wij = W.sub(i).sub(j)
    V, _ = Wij.collapse()
    parent, local = fem.locate_dofs_topological((Wij, V), fdim, facets)
    xs = V.tabulate_dof_coordinates()[local]
    owned = local < V.dofmap.index_map.size_local
    return np.asarray(parent)[owned], xs[owned]


def owned_global(W, dofs) -> np.ndarray:
    """Global (PETSc) indices of those of the local dofs ``dofs`` of ``W`` that this rank
    owns, in their order."""
    imap, bs = W.dofmap.index_map, W.dofmap.index_map_bs
    dofs = np.asarray(dofs, dtype=np.int64)
    return (imap.local_range[0] * bs + dofs[dofs < imap.size_local * bs]).astype(PETSc.IntType)


def field_index_set(W, subs, comm):
    """PETSc index set (global numbering) of the dofs of the sub-spaces ``subs`` that this
    rank owns: a field of a field-split preconditioner."""
    dofs = np.sort(np.concatenate([np.asarray(W.sub(i).collapse()[1], dtype=np.int64)
                                   for i in subs]))
    return PETSc.IS().createGeneral(owned_global(W, dofs), comm=comm)


def sub_index_set(W, i: int, comm):
    """(index set, positions): :func:`field_index_set` of the one sub-space ``i``, and the
    positions in ``W.sub(i).collapse()``'s numbering of its entries (the owned dofs of the
    collapsed space, in the index set's order)."""
    parent = np.asarray(W.sub(i).collapse()[1], dtype=np.int64)
    pos = np.flatnonzero(parent < W.dofmap.index_map.size_local * W.dofmap.index_map_bs)
    pos = pos[np.argsort(parent[pos], kind="stable")]
    return PETSc.IS().createGeneral(owned_global(W, parent[pos]), comm=comm), pos


def zero_bc(W, i: int, dofs):
    """Homogeneous Dirichlet condition on sub-space ``i`` of ``W`` at ``dofs``."""
    return fem.dirichletbc(PETSc.ScalarType(0.0), dofs, W.sub(i))


def constant_bc(W, i: int, dofs, value: fem.Constant):
    """Dirichlet condition on sub-space ``i`` with a (changeable) Constant value."""
    return fem.dirichletbc(value, dofs, W.sub(i))


# --------------------------------------------------------- functions, forms ----
def petsc_vec(f: fem.Function) -> PETSc.Vec:
    """The PETSc vector of a Function (shares its memory)."""
    v = getattr(f.x, "petsc_vec", None)
    return v if v is not None else f.vector


def form(expr, jit_options: dict | None = None, form_compiler_options: dict | None = None):
    """Compiled form of a UFL form (``jit_options``/``form_compiler_options`` as in 0.9)."""
    return fem.form(expr, **{_JIT_KW: dict(jit_options or {}),
                             _FFCX_KW: dict(form_compiler_options or {})})


def expression(expr, V_or_points):
    """Compiled expression at a space's interpolation points, or at reference points (n, tdim)."""
    element = getattr(V_or_points, "element", None)
    if element is not None:
        pts = element.interpolation_points
        pts = pts() if callable(pts) else pts
    else:
        pts = V_or_points
    return fem.Expression(expr, np.asarray(pts, dtype=np.float64))


def eval_expression(expr, msh, cells) -> np.ndarray:
    """Values of a compiled expression in ``cells`` (local indices): (n_cells, n_values)."""
    cells = np.asarray(cells, dtype=np.int32)
    if _EVAL_TAKES_MESH:
        return expr.eval(msh, cells)
    return expr.eval(cells)


def quadrature(cell_type_name: str, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Default basix quadrature (points (n, tdim), weights (n,)) of ``degree`` on the
    reference cell ("interval", "triangle", ...)."""
    import basix
    cell = getattr(basix.CellType, cell_type_name)
    try:
        pts, wts = basix.make_quadrature(cell, degree)
    except TypeError:  # an older basix that wants the rule first
        pts, wts = basix.make_quadrature(basix.QuadratureType.Default, cell, degree)
    return np.asarray(pts, dtype=np.float64), np.asarray(wts, dtype=np.float64)


def quadrature_points(cell_type_name: str, degree: int) -> np.ndarray:
    """Default basix quadrature points of ``degree`` on the reference cell, (n, tdim)."""
    return quadrature(cell_type_name, degree)[0]


def owned_cells(msh) -> np.ndarray:
    """Local indices of the cells this process owns."""
    n = msh.topology.index_map(msh.topology.dim).size_local
    return np.arange(n, dtype=np.int32)


# -------------------------------------------------------------------- output ----
def entity_diameters(msh, dim: int, entities) -> np.ndarray:
    """The largest vertex distance of each entity (``mesh.h``: a function of dolfinx.cpp in
    0.5, a method of the Mesh in 0.9)."""
    entities = np.asarray(entities, dtype=np.int32)
    if hasattr(msh, "h"):
        return np.asarray(msh.h(dim, entities))
    from dolfinx.cpp.mesh import h
    msh.topology.create_connectivity(dim, 0)
    cpp = getattr(msh, "_cpp_object", None) or getattr(msh, "_mesh", msh)
    return np.asarray(h(cpp, dim, entities))


def xdmf_file(comm, path: str):
    """An XDMF file opened for writing (write_mesh, then write_function of P1 functions)."""
    return io.XDMFFile(comm, path, "w")


# ---------------------------------------------------------------- assembly ----
def assemble_scalar(comm, compiled_form) -> float:
    """Global value of a compiled 0-form."""
    from mpi4py import MPI

    from gelswell.mpi import allreduce
    return allreduce(comm, fem.assemble_scalar(compiled_form), MPI.SUM)


def create_vector(form) -> PETSc.Vec:
    """A PETSc vector with the layout of a compiled linear form."""
    return _fem_petsc.create_vector(form)


def create_matrix(form) -> PETSc.Mat:
    """A PETSc matrix with the sparsity of a compiled bilinear form."""
    return _fem_petsc.create_matrix(form)


def assemble_vector(b: PETSc.Vec, form) -> PETSc.Vec:
    """Add the local contributions of a linear form to ``b`` (not zeroed, ghosts not summed)."""
    return _fem_petsc.assemble_vector(b, form)


def assemble_matrix(A: PETSc.Mat, form, bcs, diagonal: float = 1.0) -> PETSc.Mat:
    """Assemble a bilinear form into ``A`` with Dirichlet rows/columns zeroed and ``diagonal``
    on their diagonal (call A.assemble())."""
    return _fem_petsc.assemble_matrix(A, form, bcs, diagonal)


def apply_lifting(b: PETSc.Vec, forms, bcs, x0, alpha: float) -> None:
    """b -= alpha A_j (g_j - x0_j) for the bilinear forms ``forms`` (lifting of the bcs)."""
    _fem_petsc.apply_lifting(b, forms, bcs, x0, alpha)


def set_bc(b: PETSc.Vec, bcs, x0: PETSc.Vec | None = None, alpha: float = 1.0) -> None:
    """b = alpha (g - x0) at the Dirichlet dofs (b = g without ``x0``)."""
    _fem_petsc.set_bc(b, bcs, x0, alpha)


# ------------------------------------------------------------------ the SNES's lag ----
_PETSC_LIB = None


def _petsc_lib():
    """The PETSc library petsc4py loaded into this process (for the calls petsc4py lacks)."""
    global _PETSC_LIB
    if _PETSC_LIB is None:
        import ctypes
        with open("/proc/self/maps") as maps:
            paths = sorted({line.split()[-1] for line in maps
                            if "/libpetsc" in line and ".so" in line})
        _PETSC_LIB = ctypes.CDLL(paths[0])
    return _PETSC_LIB


def _petsc_int():
    import ctypes
    return ctypes.c_int64 if np.dtype(PETSc.IntType).itemsize == 8 else ctypes.c_int32


def lag_preconditioner(snes) -> int:
    """The SNES's preconditioner lag (SNESGetLagPreconditioner; petsc4py 3.18 and 3.22 have
    no binding for it)."""
    if hasattr(snes, "getLagPreconditioner"):
        return int(snes.getLagPreconditioner())
    import ctypes
    value = _petsc_int()(0)
    _petsc_lib().SNESGetLagPreconditioner(ctypes.c_void_p(snes.handle), ctypes.byref(value))
    return int(value.value)


def set_lag_preconditioner(snes, lag: int) -> None:
    """SNESSetLagPreconditioner (see :func:`lag_preconditioner`)."""
    if hasattr(snes, "setLagPreconditioner"):
        snes.setLagPreconditioner(lag)
        return
    import ctypes
    err = _petsc_lib().SNESSetLagPreconditioner(ctypes.c_void_p(snes.handle),
                                                _petsc_int()(int(lag)))
    if err:
        raise PETSc.Error(err)
