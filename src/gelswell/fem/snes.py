"""PETSc SNES for one time step: callbacks, the Newton domain guard, the continuation
through the jump at t = 0+, and the options under the prefix ``gelswell_``.

Each time step is one SNES solve (Newton, direct LU by MUMPS by default) with its Jacobian
from UFL.  Options live under the prefix ``gelswell_``, so ``-gelswell_snes_monitor``
(command line, or ``PETSC_OPTIONS``) and friends work.
"""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import ufl
from mpi4py import MPI
from petsc4py import PETSc

from gelswell.errors import ParameterError
from gelswell.fem import blockpc, compat
from gelswell.fem.petsc_options import unused as unused_options
from gelswell.mpi import allreduce

OPTIONS_PREFIX = "gelswell_"
#: Newton iterates keep J above 1 + GUARD_FRACTION (J0 - 1) (see DomainGuard)
GUARD_FRACTION = 0.25
DEFAULT_PETSC_OPTIONS = {
    "snes_type": "newtonls",
    # Full Newton steps: near the swelling front the first iterate may raise the residual a
    # lot before converging quadratically; a norm-decrease line search rejects those steps.
    "snes_linesearch_type": "basic",
    "snes_divergence_tolerance": compat.SNES_NO_DIVERGENCE_TEST,
    "ksp_type": "preonly",
    "pc_type": "lu",
    "pc_factor_mat_solver_type": "mumps",
}


class SNESProblem:
    """Residual and Jacobian callbacks for PETSc SNES (dolfinx demo pattern)."""

    def __init__(self, F, J, w, bcs, jit_options=None):
        self.L = compat.form(F, jit_options)
        self.a = compat.form(J, jit_options)
        self.w = w
        self.bcs = bcs

    def F(self, snes, x, b):
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        x.copy(compat.petsc_vec(self.w))
        compat.petsc_vec(self.w).ghostUpdate(addv=PETSc.InsertMode.INSERT,
                                             mode=PETSc.ScatterMode.FORWARD)
        with b.localForm() as b_local:
            b_local.set(0.0)
        compat.assemble_vector(b, self.L)
        # No lifting: it adds A_bc (g - x), and every solve starts from an x that satisfies
        # the boundary values (snes_solve sets them), which the Newton updates keep (their
        # boundary rows are x - g = 0).  Lifting would assemble the Jacobian's boundary
        # columns at every residual: a third of a 3-D residual's cost.
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        compat.set_bc(b, self.bcs, x, -1.0)

    def J(self, snes, x, A, P):
        A.zeroEntries()
        compat.assemble_matrix(A, self.a, self.bcs)
        A.assemble()


class DomainGuard:
    """SNES line-search pre-check that keeps Newton iterates physical.

    The trial state x - y is evaluated at the quadrature points of every cell; while its
    smallest swelling ratio J falls below ``J_floor`` (> 1: ln(J - 1) and the mobility are
    defined only for J > 1), the step y is halved.  Converged states never come near the
    floor (J >= J0 in the model), so the solution is unchanged; only wild iterates are tamed.
    """

    def __init__(self, prob, J_floor: float, comm, quadrature_degree: int):
        u = ufl.split(prob.w_trial)[0]
        J = ufl.det(prob.geom.F(u))
        msh = prob.W.mesh
        pts = compat.quadrature_points(compat.cell_name(msh), quadrature_degree)
        self.expr = compat.expression(J, pts)
        self.msh = msh
        self.cells = compat.owned_cells(msh)
        self.trial = prob.w_trial
        self.J_floor = J_floor
        self.comm = comm
        self.halvings = 0
        # strict: an unphysical full step is not halved but refused (the update zeroed and
        # ``refused`` set, which AdaptiveNewtonTest reports as a failure): Newton from the
        # adaptive loop's predictor gives up at once and restarts from the last state
        self.strict = False
        self.refused = False

    def restart(self, halvings: int = 0) -> None:
        """Set the count of step halvings (a new run: 0; a resumed one: its checkpoint's)."""
        self.halvings = halvings

    @contextmanager
    def attempt(self, strict: bool):
        """A Newton solve with the guard ``strict`` (or not), unset afterwards."""
        self.strict, self.refused = strict, False
        try:
            yield self
        finally:
            self.strict = self.refused = False

    def usable(self, x) -> bool:
        """Whether the state ``x`` (an array of the mixed space) stays above the floor."""
        self.trial.x.array[:] = x
        return self.min_J() > self.J_floor

    def min_J(self) -> float:
        vals = compat.eval_expression(self.expr, self.msh, self.cells)
        local = float(np.min(vals)) if vals.size else np.inf
        if not np.isfinite(local):
            local = -np.inf
        return allreduce(self.comm, local, MPI.MIN)

    def __call__(self, x, y):
        alpha = 1.0
        tv = compat.petsc_vec(self.trial)
        for _ in range(40):
            x.copy(tv)
            tv.axpy(-alpha, y)
            tv.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
            if self.min_J() > self.J_floor:
                break
            if self.strict:
                self.refused = True
                alpha = 0.0
                break
            alpha *= 0.5
            self.halvings += 1
        if alpha < 1.0:
            y.scale(alpha)


#: adaptive steps: a Newton iterate is accepted once the residual has fallen this much below
#: the step's initial one ...
ACCEPT_RESIDUAL_DROP = 1e-3
#: ... and the error left in it, estimated as the last update times the last residual
#: ratio (Newton's quadratic convergence), is below this fraction of the step's error
#: tolerance (AdaptiveNewtonTest)
ACCEPT_ERROR_FRACTION = 1e-2


#: Newton from the adaptive loop's predictor gives up after this many iterations, or at
#: once when a full update leaves the physical states (DomainGuard.strict), and the step
#: restarts from the last state (a poor extrapolation, e.g. while the front crosses a cell,
#: otherwise costs snes_max_it iterations of up to 40 guard halvings each)
PREDICTOR_MAX_IT = 6


class AdaptiveNewtonTest:
    """SNES convergence test of adaptive steps: PETSc's default test (residual below
    ``snes_atol`` or ``snes_rtol`` times the initial one, ``snes_max_it``, NaN) plus an
    early acceptance tied to the step's error tolerance.

    After Newton update k the iterate's remaining error is about ||y_k|| f_k / f_(k-1)
    (f the residual norms: the next update is the current one scaled by the residual's
    drop).  The iterate is accepted (CONVERGED_SNORM_RELATIVE) when that estimate, measured
    in the norm of the time-error control (``norm(y, x)``, relative to the step's share of
    ``numerics.time_tol``), is below :data:`ACCEPT_ERROR_FRACTION`, the residual has fallen
    by :data:`ACCEPT_RESIDUAL_DROP` (so that the fields the norm does not measure have
    converged too) and the domain guard did not shorten the update.  A late 1-D step then
    takes one Newton iteration instead of two; the stretch at the output times moves by
    1-3e-7, a few thousandths of the time error (tests/test_stepping.py, docs/fem.md)."""

    def __init__(self, numerics, guard):
        self.atol, self.rtol, self.max_it = (numerics.snes_atol, numerics.snes_rtol,
                                             numerics.snes_max_it)
        self.guard = guard
        self._step = None          # for_step: (norm, the step's old state, tolerance)
        self.accepted_early = 0
        self._f0 = self._f_prev = 0.0     # the step's first and the last residual norm
        self._halvings = 0

    def restart(self, accepted_early: int = 0) -> None:
        """Set the count of iterates accepted early (a resumed run: its checkpoint's)."""
        self.accepted_early = accepted_early

    def for_step(self, norm, x_old, tol) -> None:
        """The error measure of the next step: ``norm(update, iterate, x_old) / tol``."""
        self._step = (norm, x_old, tol)

    def __call__(self, snes, it, norms):
        R = PETSc.SNES.ConvergedReason
        _, _, fnorm = norms
        if not np.isfinite(fnorm):
            return R.DIVERGED_FNORM_NAN
        if self.guard.refused:
            return R.DIVERGED_LINE_SEARCH
        if it == 0:
            self._f0 = self._f_prev = fnorm
            self._halvings = self.guard.halvings
            return R.CONVERGED_FNORM_ABS if fnorm < self.atol else R.CONVERGED_ITERATING
        f0, f_prev = self._f0, self._f_prev
        self._f_prev = fnorm
        if fnorm < self.atol:
            return R.CONVERGED_FNORM_ABS
        if fnorm < self.rtol * f0:
            return R.CONVERGED_FNORM_RELATIVE
        shortened = self.guard.halvings != self._halvings
        self._halvings = self.guard.halvings
        if (self._step is not None and not shortened and fnorm <= ACCEPT_RESIDUAL_DROP * f0
                and fnorm < f_prev):
            norm, x_old, tol = self._step
            left = norm(snes.getSolutionUpdate().array, snes.getSolution().array, x_old) / tol
            if left * (fnorm / f_prev) <= ACCEPT_ERROR_FRACTION:
                self.accepted_early += 1
                return R.CONVERGED_SNORM_RELATIVE
        if it >= (min(self.max_it, PREDICTOR_MAX_IT) if self.guard.strict else self.max_it):
            return R.DIVERGED_MAX_IT
        return R.CONVERGED_ITERATING


def set_default_options(prefix: str, defaults: dict, overrides: dict | None):
    """Put ``defaults`` into PETSc's options database unless already set, then ``overrides``;
    returns a function that takes both out again (restoring what was there before), so that
    the options of one run do not leak into the next run of the same process."""
    opts = PETSc.Options()
    keys = list(dict.fromkeys([*defaults, *(overrides or {})]))
    before = {k: (opts.getString(prefix + k) if opts.hasName(prefix + k) else None)
              for k in keys}
    for k, v in defaults.items():
        if before[k] is None:
            opts[prefix + k] = v
    for k, v in (overrides or {}).items():
        opts[prefix + k] = v

    def restore() -> None:   # idempotent
        for k, old in before.items():
            if opts.hasName(prefix + k):
                opts.delValue(prefix + k)
            if old is not None:
                opts[prefix + k] = old
        before.clear()
    return restore


#: options that PETSc reads only when the first step is solved (checked at the end of the run):
#: the factorisation's, and those of the sub-solvers and preconditioners set up at the first
#: solve (an iterative solver, docs/meshes.md)
_LATE_PC = ("pc_hypre_", "pc_gamg_", "mg_")
LATE_OPTIONS = (("mat_", "sub_", *_LATE_PC, "pc_fieldsplit_", "fieldsplit_")
                + tuple(f"{blockpc.PREFIX}{block}_{o}" for block in blockpc.INNER_DEFAULTS
                        for o in _LATE_PC))
#: the direct preconditioners: the default factorisation package (MUMPS) applies to them only
DIRECT = ("lu", "cholesky")
#: serial 1-D runs: PETSc's own LU in the natural (banded) order of the dofs, about twice as
#: fast as MUMPS on these few hundred unknowns (docs/performance.md); MUMPS pivots, PETSc's
#: LU does not, and with its default nested-dissection order it meets zero pivots
SERIAL_1D_OPTIONS = {"pc_factor_mat_solver_type": "petsc", "pc_factor_mat_ordering_type": "natural"}


#: meshes: the factorisation (most of a 3-D Newton iteration) is reused for 3 iterations,
#: across steps; GMRES with the exact Jacobian keeps Newton's convergence (docs/meshes.md)
MESH_OPTIONS = {"ksp_type": "gmres", "ksp_max_it": "50", "snes_lag_preconditioner": "3",
                "snes_lag_preconditioner_persists": "true"}


#: the block preconditioner as PETSc options (numerics.linear_solver = iterative, or auto
#: from numerics.iterative_dofs unknowns on)
BLOCK_OPTIONS = {"pc_type": "python", "pc_python_type": blockpc.PYTHON_TYPE}


def _chose(key: str, overrides: dict | None) -> bool:
    """Whether the user set the option ``key`` (in ``overrides`` or PETSc's database)."""
    return key in (overrides or {}) or PETSc.Options().hasName(OPTIONS_PREFIX + key)


def linear_solver(numerics, iterative: bool, dofs: int, overrides: dict | None) -> str:
    """``direct`` or ``iterative``: the Newton systems' solver of a run, from
    ``numerics.linear_solver`` (``auto``: iterative for a formulation that allows it, a
    mesh's, of at least ``numerics.iterative_dofs`` unknowns); a preconditioner or Krylov
    method chosen by PETSc options is the user's, and ``auto`` then leaves it alone
    (reported as ``options``)."""
    choice = numerics.linear_solver
    if choice == "auto":
        if _chose("pc_type", overrides) or _chose("ksp_type", overrides):
            return "options"
        choice = "iterative" if iterative and dofs >= numerics.iterative_dofs else "direct"
    return choice


def _defaults(overrides: dict | None, serial_1d: bool = False, mesh: bool = False,
              solver: str = "direct") -> dict:
    """The default options, without the factorisation package when the user chose a
    preconditioner other than a direct one (it would be an unused option); for a serial
    1-D run, PETSc's own LU unless the user chose the factorisation package; for a mesh,
    :data:`MESH_OPTIONS` unless the user chose the linear solver; with ``solver`` =
    ``iterative``, the block preconditioner (:data:`BLOCK_OPTIONS`)."""
    out = dict(DEFAULT_PETSC_OPTIONS)
    opts = PETSc.Options()

    def chose(key):
        return _chose(key, overrides)
    if solver == "iterative":
        out.update({k: v for k, v in BLOCK_OPTIONS.items() if not chose(k)})
    pc = (overrides or {}).get("pc_type") or (opts.getString(OPTIONS_PREFIX + "pc_type")
                                              if opts.hasName(OPTIONS_PREFIX + "pc_type")
                                              else out["pc_type"])
    if str(pc) == "python":   # a python PC, such as the block one (fem/blockpc.py): FGMRES
        out.update({k: v for k, v in blockpc.OUTER_DEFAULTS.items() if not chose(k)})
    elif mesh and not chose("ksp_type"):
        out.update(MESH_OPTIONS)
    if serial_1d and not chose("pc_factor_mat_solver_type"):
        out.update(SERIAL_1D_OPTIONS)
    if str(pc) not in DIRECT:
        out.pop("pc_factor_mat_solver_type")
        out.pop("pc_factor_mat_ordering_type", None)
    return out


def given_options(prefix: str = OPTIONS_PREFIX) -> str:
    """The options under ``prefix`` in PETSc's database that differ from the defaults, as
    command-line text."""
    items = PETSc.Options().getAll().items()
    return " ".join(f"-{k}" + (f" {v}" if v not in (None, "") else "")
                    for k, v in items if k.startswith(prefix)
                    and str(DEFAULT_PETSC_OPTIONS.get(k[len(prefix):])) != str(v))


def petsc_error_sentence(exc) -> str:
    """One sentence for a PETSc error raised by the solver's options."""
    return (f"PETSc refused the solver's options (PETSc error {getattr(exc, 'ierr', exc)}: an "
            f"unknown type or value) among: {given_options() or '(none)'}.")


def snes_parts(prob, bcs, comm, numerics):
    """The compiled parts of the SNES of ``prob`` that outlive one run (fem/reuse.py):
    (callbacks, residual vector, Jacobian matrix, domain guard)."""
    problem = SNESProblem(prob.residual, prob.jacobian, prob.w, bcs)
    b = compat.create_vector(problem.L)
    A = compat.create_matrix(problem.a)
    guard = DomainGuard(prob, 1.0 + GUARD_FRACTION * (prob.J0 - 1.0), comm,
                        numerics.quadrature_degree)
    return problem, b, A, guard


@dataclass
class Snes:
    """What :func:`create_snes` makes: the SNES, its domain guard, the function that takes
    the run's options out of PETSc's database again, and the linear solver chosen
    (``direct``, ``iterative`` or ``options``: the user's own)."""

    snes: PETSc.SNES
    guard: DomainGuard
    restore_options: object
    linear_solver: str


def create_snes(prob, bcs, comm, numerics, petsc_options: dict | None, parts=None) -> Snes:
    """The :class:`Snes` of the mixed problem ``prob`` with its Dirichlet ``bcs``
    (``parts``: those of :func:`snes_parts`, made here if not given)."""
    problem, b, A, guard = parts or snes_parts(prob, bcs, comm, numerics)
    guard.restart()
    snes = PETSc.SNES().create(comm)
    snes.setOptionsPrefix(OPTIONS_PREFIX)
    mesh = prob.form.iterative            # a mesh's formulation (fem/formulation.py)
    serial_1d = comm.size == 1 and not mesh
    dofs = prob.W.dofmap.index_map.size_global * prob.W.dofmap.index_map_bs
    solver = linear_solver(numerics, mesh, dofs, petsc_options)
    restore = set_default_options(OPTIONS_PREFIX, _defaults(petsc_options, serial_1d,
                                                            mesh, solver),
                                  petsc_options)
    snes.setFunction(problem.F, b)
    snes.setJacobian(problem.J, A)
    # stol = 0: a step shortened by the domain guard must not count as convergence
    snes.setTolerances(rtol=numerics.snes_rtol, atol=numerics.snes_atol, stol=0.0,
                       max_it=numerics.snes_max_it)
    # the run's own options leave the database when the run ends (Snes.restore_options;
    # the mat_ options are read only at the first factorisation)
    try:
        snes.setFromOptions()
    except (PETSc.Error, ImportError, AttributeError) as exc:
        # a python preconditioner whose class does not load: PETSc 3.18 passes the Python
        # error on, 3.22 turns it into PETSc error -1
        opts = PETSc.Options()
        python_type = (opts.getString(OPTIONS_PREFIX + "pc_python_type")
                       if opts.hasName(OPTIONS_PREFIX + "pc_python_type") else None)
        if python_type and (not isinstance(exc, PETSc.Error) or exc.ierr == -1):
            sentence = (f"-{OPTIONS_PREFIX}pc_python_type {python_type} names no class that "
                        f"loads; gelswell's own is {blockpc.PYTHON_TYPE}.")
        elif isinstance(exc, PETSc.Error):
            sentence = petsc_error_sentence(exc)   # before restore(): it lists the options
        else:
            raise
        restore()
        raise ParameterError(sentence) from None
    pc = snes.getKSP().getPC()
    if blockpc.chosen(pc):
        try:   # its inner solvers read their options here
            pc.getPythonContext().attach(prob, comm, OPTIONS_PREFIX)
        except PETSc.Error as exc:
            sentence = petsc_error_sentence(exc)
            restore()
            raise ParameterError(sentence) from None
        except ParameterError:
            restore()
            raise
    left = unused_options(OPTIONS_PREFIX, skip=LATE_OPTIONS)
    if left:
        restore()
        raise ParameterError(
            "PETSc option" + ("s " if len(left) > 1 else " ")
            + ", ".join(f"-{OPTIONS_PREFIX}{k}" for k in left)
            + (" are" if len(left) > 1 else " is") + " not used by the solver (check the "
            "spelling; -help lists the options).")
    snes.setLineSearchPreCheck(guard)
    if pc.getType() == "fieldsplit":
        # two fields by name: -gelswell_fieldsplit_u_pc_type hypre, ... (docs/meshes.md)
        n = prob.W.num_sub_spaces
        pc.setFieldSplitIS(("u", compat.field_index_set(prob.W, [0], comm)),
                           ("mu_p" if n > 2 else "mu",
                            compat.field_index_set(prob.W, range(1, n), comm)))
    return Snes(snes, guard, restore, solver)


def _count_linear(snes, counts: dict | None) -> None:
    if counts is not None:
        counts["linear_iterations"] = (counts.get("linear_iterations", 0)
                                       + snes.getLinearSolveIterations())


def snes_solve(snes, x, w, bcs, comm, counts: dict | None = None):
    """One SNES solve from ``x``; (converged, reason, iterations).  The linear (Krylov)
    iterations are added to ``counts["linear_iterations"]``."""
    compat.set_bc(x, bcs)
    x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
    lag = compat.lag_preconditioner(snes)
    x0 = x.copy() if lag != 1 else None
    snes.solve(None, x)
    _count_linear(snes, counts)
    reason = snes.getConvergedReason()
    if reason == PETSc.SNES.ConvergedReason.DIVERGED_LINEAR_SOLVE and x0 is not None:
        # A lagged factorisation (MESH_OPTIONS) is of an earlier state: across a jump it
        # may no longer precondition the Krylov solve at all.  The solve is retried from
        # the same start with the factorisation rebuilt at every iteration.
        if counts is not None:
            counts["refactored_solves"] = counts.get("refactored_solves", 0) + 1
        x0.copy(x)
        compat.set_lag_preconditioner(snes, 1)
        try:
            snes.solve(None, x)
        finally:
            compat.set_lag_preconditioner(snes, lag)
        _count_linear(snes, counts)
        reason = snes.getConvergedReason()
    ok = reason > 0 and np.isfinite(snes.getFunctionNorm())
    if ok:
        w.x.scatter_forward()
        ok = bool(allreduce(comm, np.all(np.isfinite(w.x.array)), MPI.LAND))
    return ok, reason, snes.getIterationNumber()


def continuation_solve(snes, x, w, bcs, mu_b, mu_start, comm, max_levels: int = 5,
                       target: float = 0.0, counts: dict | None = None):
    """Solve the step with the bath value ``target`` (0: the bath); if the surface value
    jumps (mu_start != target), reach it by Newton continuation in the boundary value
    (mu_b = mu_start + s (target - mu_start), s -> 1 adaptively).

    Only the last solve, with mu_b = target, is the time step: the intermediate ones only
    supply Newton's initial guess, so the discrete problem solved is the one with the jump.
    """
    mu_b.value = target
    if mu_start == target:
        return snes_solve(snes, x, w, bcs, comm, counts)
    w_good = w.x.array.copy()
    s, ds, its_total = 0.0, 1.0, 0
    reason = 0
    for _ in range(200):
        s_try = min(1.0, s + ds)
        mu_b.value = mu_start + s_try * (target - mu_start)
        ok, reason, its = snes_solve(snes, x, w, bcs, comm, counts)
        its_total += its
        if ok:
            s = s_try
            w_good[:] = w.x.array
            if s >= 1.0:
                mu_b.value = target
                return True, reason, its_total
            ds *= 1.5
        else:
            w.x.array[:] = w_good
            ds *= 0.25
            if ds < 0.25**max_levels:
                break
    mu_b.value = target
    return False, reason, its_total
