"""A block preconditioner for the (u, mu, p) systems of gels on meshes: algebraic multigrid
on the displacement and on a fixed-stress approximation of the chemical potential's Schur
complement (docs/meshes.md, "Iterative solver").

Chosen with the PETSc options

    -gelswell_ksp_type fgmres -gelswell_pc_type python
    -gelswell_pc_python_type gelswell.fem.blockpc.FixedStress

The Newton system of a mesh run has the blocks (rows: momentum, solvent, pressure)

    [ A    0    G ] [du ]     A: the displacement block (shear stiffness n and the
    [ B_m  L    0 ] [dmu]        initial stress), G = -int J F^-T : grad v dp,
    [ B_p  -M   M ] [dp ]     B_m = int J F^-T : grad du q, L = dt theta int M grad dmu . grad q,
                              B_p = int mu_mix'(J) J F^-T : grad du r, M the P1 mass matrix.

Block elimination of du leaves the Schur complement of (mu, p),
S = [[L, -B_m A^-1 G], [-M, M - B_p A^-1 G]].  Near F = lambda I the displacement block acts
on pressure-like fields as the shear stiffness does in incompressible elasticity,
div A^-1 div^T ~ M / n, so -B_m A^-1 G ~ a M and M - B_p A^-1 G ~ b M with
a = J^(4/3) / n and b = 1 + mu_mix'(J) a.  Eliminating dp from that approximation leaves

    S_mu = L + M_kappa,   kappa = a / b  (~ 1 / mu_mix'(J): the drained compliance),

the Laplacian of the solvent flux plus a mass matrix: the fixed-stress split of
poroelasticity, with the mixing energy's bulk stiffness as the drained one.  The
preconditioner is the upper block triangle [[A, G_(mu,p)], [0, S~]] of that approximation:

    dmu = S_mu^-1 (r_mu - kappa r_p),   dp = (r_p + m dmu) / (b m),   du = A^-1 (r_u - G dp)

with m the lumped mass.  Both solves are inner Krylov solves preconditioned by algebraic
multigrid (options under ``gelswell_fs_u_`` and ``gelswell_fs_mu_``; defaults
:data:`INNER_DEFAULTS`); the outer solver must be flexible (FGMRES) because they are inexact.
"""
from __future__ import annotations

import numpy as np
import ufl
from petsc4py import PETSc

from gelswell.errors import ParameterError
from gelswell.fem import compat
from gelswell.model import constitutive as cl

#: inner solvers (each under the prefix ``gelswell_fs_<block>_``, any PETSc KSP/PC option
#: overrides these): a few Krylov iterations with one BoomerAMG V-cycle as preconditioner
INNER_DEFAULTS = {
    "u": {"ksp_type": "preonly", "pc_type": "hypre", "pc_hypre_type": "boomeramg",
          "pc_hypre_boomeramg_coarsen_type": "HMIS", "pc_hypre_boomeramg_interp_type": "ext+i",
          "pc_hypre_boomeramg_P_max": "4", "pc_hypre_boomeramg_strong_threshold": "0.7"},
    "mu": {"ksp_type": "cg", "ksp_rtol": "1e-2", "ksp_max_it": "30", "pc_type": "hypre",
           "pc_hypre_type": "boomeramg"},
}
#: the outer solver's defaults when the block preconditioner is chosen (fem/snes.py)
OUTER_DEFAULTS = {"ksp_type": "fgmres", "ksp_rtol": "1e-8", "ksp_atol": "1e-14",
                  "ksp_max_it": "300", "ksp_gmres_restart": "100"}
#: quadrature degree of the preconditioner's mass matrices
QUADRATURE = 2
PYTHON_TYPE = "gelswell.fem.blockpc.FixedStress"
PREFIX = "fs_"


def chosen(pc) -> bool:
    """Whether ``pc`` is this block preconditioner."""
    return pc.getType() == "python" and isinstance(pc.getPythonContext(), FixedStress)


class FixedStress:
    """petsc4py python-PC context (see the module docstring).  PETSc creates it from the
    options; :meth:`attach` gives it the problem before the first solve."""

    def __init__(self):
        self.prob = None

    # ---------------------------------------------------------------- set-up ----
    def attach(self, prob, comm, options_prefix: str) -> None:
        if not prob.geom.on_mesh or prob.W.num_sub_spaces != 3:
            raise ParameterError(
                "the fixed-stress block preconditioner (-gelswell_pc_python_type "
                f"{PYTHON_TYPE}) is for gels on meshes (geometry.shape = axisymmetric or "
                "solid); 1-D runs solve their small systems directly.")
        self.prob, self.comm = prob, comm
        W = prob.W
        self.is_u, _ = compat.sub_index_set(W, 0, comm)
        self.is_mu, pos_mu = compat.sub_index_set(W, 1, comm)
        self.is_p, pos_p = compat.sub_index_set(W, 2, comm)
        # mu and p are the same P1 space: collapsed dof k of one is collapsed dof k of the
        # other, at the same vertex and on the same rank; p_of_mu maps mu order -> p order
        inv_p = np.empty_like(pos_p)
        inv_p[pos_p] = np.arange(len(pos_p))
        self.p_of_mu = inv_p[pos_mu]
        V_u = W.sub(0).collapse()[0]
        self.bs_u = V_u.dofmap.index_map_bs
        self.bath = np.isin(self.is_mu.getIndices(), compat.owned_global(W, prob.bath_mu_dofs))

        # forms of the approximate Schur complement at the current state prob.w
        c, geom = prob.c, prob.geom
        u = ufl.split(prob.w)[0]
        J = ufl.det(geom.F(u))
        a = J ** (4.0 / 3.0) / c.n
        b = 1.0 + cl.dmu_mix_dJ(J, c) * a
        test, trial = ufl.split(ufl.TestFunction(W)), ufl.split(ufl.TrialFunction(W))
        # a low quadrature degree: mass matrices of an approximation (P1 x P1, coefficients
        # of J), not the Jacobian (numerics.quadrature_degree)
        wgt = geom.weight()
        dx = ufl.Measure("dx", domain=prob.msh, metadata={"quadrature_degree": QUADRATURE})
        self.f_mass_kappa = compat.form((a / b) * trial[1] * test[1] * wgt * dx)
        # lumped masses at the p dofs: of 1, of b and of kappa = a / b
        self.f_lumped = {k: compat.form(coef * test[2] * wgt * dx)
                         for k, coef in (("m", 1.0), ("bm", b), ("km", a / b))}
        self.M_kappa = compat.create_matrix(self.f_mass_kappa)
        self.vecs = {k: compat.create_vector(f) for k, f in self.f_lumped.items()}
        self.scatter = None       # made at the first set-up (_scatters)
        self.sub = {}
        self.ksp = {}
        for name in ("u", "mu"):
            ksp = PETSc.KSP().create(comm)
            prefix = f"{options_prefix}{PREFIX}{name}_"
            ksp.setOptionsPrefix(prefix)
            opts = PETSc.Options()
            added = [k for k in INNER_DEFAULTS[name] if not opts.hasName(prefix + k)]
            for k in added:
                opts[prefix + k] = INNER_DEFAULTS[name][k]
            try:
                ksp.setFromOptions()
            finally:   # the defaults are read; they leave the database (the user's stay)
                for k in added:
                    opts.delValue(prefix + k)
            self.ksp[name] = ksp

    def setUp(self, pc):
        if self.prob is None:
            raise ParameterError(
                f"the block preconditioner {PYTHON_TYPE} works inside gelswell's solver only.")
        _, P = pc.getOperators()
        get = P.createSubMatrix
        sub = self.sub
        sub["uu"] = get(self.is_u, self.is_u, submat=sub.get("uu"))
        sub["up"] = get(self.is_u, self.is_p, submat=sub.get("up"))
        sub["mm"] = get(self.is_mu, self.is_mu, submat=sub.get("mm"))
        if self.bs_u > 1:
            sub["uu"].setBlockSize(self.bs_u)
        # M_kappa without the bath rows and columns (the Jacobian's are identity rows)
        self.M_kappa.zeroEntries()
        compat.assemble_matrix(self.M_kappa, self.f_mass_kappa, self.prob.bcs, diagonal=0.0)
        self.M_kappa.assemble()
        mk = self.M_kappa.createSubMatrix(self.is_mu, self.is_mu, submat=sub.get("mk"))
        sub["mk"] = mk
        S = sub["mm"].copy(result=sub.get("S"))
        S.axpy(1.0, mk, structure=PETSc.Mat.Structure.SUBSET_NONZERO_PATTERN)
        sub["S"] = S
        lumped = {}
        for k, f in self.f_lumped.items():
            v = self.vecs[k]
            with v.localForm() as loc:
                loc.set(0.0)
            compat.assemble_vector(v, f)
            v.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            sv = v.getSubVector(self.is_p)
            lumped[k] = sv.getArray().copy()
            v.restoreSubVector(self.is_p, sv)
        self.m = lumped["m"]
        self.bm = lumped["bm"]
        # kappa at the mu dofs (mu order), 0 on the bath (their rows are mu = g)
        self.kappa_mu = np.where(self.bath, 0.0, (lumped["km"] / lumped["m"])[self.p_of_mu])
        if self.scatter is None:
            self._scatters(P)
        self.ksp["u"].setOperators(sub["uu"])
        self.ksp["mu"].setOperators(S)
        for ksp in self.ksp.values():
            ksp.setUp()

    # ------------------------------------------------------------------ apply ----
    def _scatters(self, P):
        """Work vectors of the three fields (with the layouts of their blocks) and the
        scatters between them and a full vector (PETSc >= 3.19 locks the input of PCApply
        for reading: no sub-vector views of it)."""
        full = P.createVecRight()
        self.work, self.scatter = {}, {}
        for name, iset, v in (("u", self.is_u, self.sub["uu"].createVecRight()),
                              ("mu", self.is_mu, self.sub["mm"].createVecRight()),
                              ("p", self.is_p, self.sub["up"].createVecRight())):
            self.work[name] = (v, v.duplicate())      # (input part, output part)
            self.scatter[name] = PETSc.Scatter().create(full, iset, v, None)
        self.r_mu = self.work["mu"][0].duplicate()
        self.r_u = self.work["u"][0].duplicate()

    def apply(self, pc, x, y):
        fwd, rev = PETSc.ScatterMode.FORWARD, PETSc.ScatterMode.REVERSE
        ins = PETSc.InsertMode.INSERT
        for name, sc in self.scatter.items():
            sc.scatter(x, self.work[name][0], ins, fwd)
        (xu, d_u), (xm, d_mu), (xp, d_p) = (self.work[k] for k in ("u", "mu", "p"))
        r_mu, r_u = self.r_mu, self.r_u
        r_mu.setArray(xm.getArray(readonly=True)
                      - self.kappa_mu * xp.getArray(readonly=True)[self.p_of_mu])
        self.ksp["mu"].solve(r_mu, d_mu)
        mdmu = np.empty_like(self.m)
        mdmu[self.p_of_mu] = np.where(self.bath, 0.0, d_mu.getArray(readonly=True))
        d_p.setArray((xp.getArray(readonly=True) + self.m * mdmu) / self.bm)
        self.sub["up"].mult(d_p, r_u)
        r_u.aypx(-1.0, xu)
        self.ksp["u"].solve(r_u, d_u)
        for name, sc in self.scatter.items():
            sc.scatter(self.work[name][1], y, ins, rev)
