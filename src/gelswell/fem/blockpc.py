"""A block preconditioner for the (u, mu, p) systems of gels on meshes: the augmented
fixed-stress split, algebraic multigrid on the displacement and on the chemical potential's
approximate Schur complement (docs/meshes.md, "Iterative solver").

Chosen by default for mesh runs of at least ``numerics.iterative_dofs`` unknowns
(``numerics.linear_solver = auto``), or with ``numerics.linear_solver = iterative``, or with
the PETSc options

    -gelswell_ksp_type fgmres -gelswell_pc_type python
    -gelswell_pc_python_type gelswell.fem.blockpc.FixedStress

The Newton system of a mesh run has the blocks (rows: momentum, solvent, pressure)

    [ A    0    G ] [du ]     A: the displacement block (shear stiffness n and the
    [ B_m  L    0 ] [dmu]        initial stress -p J F^-T), G = -int J F^-T : grad v dp,
    [ B_p  -M   M ] [dp ]     B_m = int J F^-T : grad du q, L = dt theta int M grad dmu . grad q,
                              B_p = int K J F^-T : grad du r (K = mu_mix'(J)), M the P1 mass.

**Why augmented.**  A alone is not a good block to precondition: where the compressive pore
pressure p exceeds the shear modulus n (the swollen layer of a free gel, p ~ 10 n) its
initial-stress term makes A indefinite, and where it is definite the bulk stiffness K is
missing from it.  The momentum row is therefore first augmented by theta times the pressure
row, theta = gamma / K with a cell-wise gamma = min(K, beta n_eff), n_eff = n J^(-4/3), an
exact transformation of the system:

    A_g du + G (1 - theta) dp + G theta dmu = r_u - G theta r_p / m,
    A_g = A + int gamma (J F^-T : grad du)(J F^-T : grad v)     (m: the lumped P1 mass)

(the added term assembled with one quadrature point per cell: A's sparsity).  A_g is the
drained stiffness where K < beta n_eff (free gels: theta = 1) and A plus a bounded bulk
stiffness elsewhere (the near-dry core, K/n up to 1e5: theta << 1, the rest of K stays in the
pressure), so that multigrid works on it in both cases.  ``beta = 0`` (option
``-gelswell_fs_beta 0``) is the plain fixed-stress split of gelswell 0.3.0.

**The Schur complement.**  Near F = lambda I, div A_g^-1 div^T ~ M / (n_eff + gamma); with it
the Schur complement of (mu, p), after dp is eliminated by the lumped masses, is

    S_mu = L + M_kappa,   kappa = 1 / (n_eff + K)   (for every gamma: the drained compliance),

the Laplacian of the solvent flux plus a mass matrix (the fixed-stress split of
poroelasticity).  The preconditioner is the upper block triangle of that approximation:

    dmu = S_mu^-1 (r_mu - (1 - theta) kappa r_p),
    dp  = ((n_eff + gamma) r_p / m + n_eff dmu) / (n_eff + K),
    du  = A_g^-1 (r_u - G (theta (r_p / m + dmu) + (1 - theta) dp)).

Both solves are inner Krylov solves preconditioned by algebraic multigrid (options under
``gelswell_fs_u_`` and ``gelswell_fs_mu_``; defaults :data:`INNER_DEFAULTS`); the outer solver
must be flexible (FGMRES) because they are inexact.  The outer Krylov iterations per Newton
iteration grow by 1.23x from 3k to 250k unknowns (docs/performance.md section 6).
"""
from __future__ import annotations

import numpy as np
import ufl
from petsc4py import PETSc

from gelswell.errors import ParameterError
from gelswell.fem import compat
from gelswell.model import constitutive as cl

#: inner solvers (each under the prefix ``gelswell_fs_<block>_``, any PETSc KSP/PC option
#: overrides these): GMRES to 1e-1 on the displacement, each iteration one BoomerAMG V-cycle
#: with l1-scaled Jacobi smoothing (one V-cycle alone, 0.3.0's choice, and a fixed count of
#: GMRES iterations take outer iterations that grow with the mesh; hybrid Gauss-Seidel
#: smoothing costs 2.2x more for the same iterations: docs/meshes.md), CG with BoomerAMG
#: to 1e-2 on mu
INNER_DEFAULTS = {
    "u": {"ksp_type": "gmres", "ksp_rtol": "0.1", "ksp_max_it": "30",
          "ksp_gmres_restart": "30", "pc_type": "hypre", "pc_hypre_type": "boomeramg",
          "pc_hypre_boomeramg_coarsen_type": "HMIS", "pc_hypre_boomeramg_interp_type": "ext+i",
          "pc_hypre_boomeramg_P_max": "4", "pc_hypre_boomeramg_strong_threshold": "0.7",
          "pc_hypre_boomeramg_relax_type_all": "l1scaled-Jacobi"},
    "mu": {"ksp_type": "cg", "ksp_rtol": "1e-2", "ksp_max_it": "30", "pc_type": "hypre",
           "pc_hypre_type": "boomeramg"},
}
#: the outer solver's defaults when the block preconditioner is chosen (fem/snes.py)
OUTER_DEFAULTS = {"ksp_type": "fgmres", "ksp_rtol": "1e-8", "ksp_atol": "1e-14",
                  "ksp_max_it": "300", "ksp_gmres_restart": "100"}
#: the augmentation's cap: gamma = min(K, BETA n_eff) (option -gelswell_fs_beta)
BETA = 1.0
#: quadrature degree of the preconditioner's mass matrices
QUADRATURE = 2
PYTHON_TYPE = "gelswell.fem.blockpc.FixedStress"
PREFIX = "fs_"


def chosen(pc) -> bool:
    """Whether ``pc`` is this block preconditioner."""
    return pc.getType() == "python" and isinstance(pc.getPythonContext(), FixedStress)


def _lumped(vec, form, index_set) -> np.ndarray:
    """The assembled vector of ``form`` at the entries of ``index_set``."""
    with vec.localForm() as loc:
        loc.set(0.0)
    compat.assemble_vector(vec, form)
    vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    sv = vec.getSubVector(index_set)
    out = sv.getArray().copy()
    vec.restoreSubVector(index_set, sv)
    return out


class FixedStress:
    """petsc4py python-PC context (see the module docstring).  PETSc creates it from the
    options; :meth:`attach` gives it the problem before the first solve."""

    def __init__(self):
        self.prob = None

    # ---------------------------------------------------------------- set-up ----
    def attach(self, prob, comm, options_prefix: str) -> None:
        if not prob.form.iterative or prob.W.num_sub_spaces != 3:
            raise ParameterError(
                "the fixed-stress block preconditioner (-gelswell_pc_python_type "
                f"{PYTHON_TYPE}, numerics.linear_solver = iterative) is for gels on meshes "
                "(geometry.shape = axisymmetric or solid); 1-D runs solve their small systems "
                "directly.")
        self.prob, self.comm = prob, comm
        opts = PETSc.Options()
        self.beta = (opts.getReal(options_prefix + PREFIX + "beta")
                     if opts.hasName(options_prefix + PREFIX + "beta") else BETA)
        if not (np.isfinite(self.beta) and self.beta >= 0):
            raise ParameterError(f"-{options_prefix}{PREFIX}beta {self.beta} is not allowed: "
                                 "it must be a non-negative number (0: no augmentation).")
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
        self._forms()
        self.scatter = None       # made at the first set-up (_scatters)
        self.sub = {}
        self.ksp = {}
        for name in ("u", "mu"):
            ksp = PETSc.KSP().create(comm)
            prefix = f"{options_prefix}{PREFIX}{name}_"
            ksp.setOptionsPrefix(prefix)
            added = [k for k in INNER_DEFAULTS[name] if not opts.hasName(prefix + k)]
            for k in added:
                opts[prefix + k] = INNER_DEFAULTS[name][k]
            try:
                ksp.setFromOptions()
            finally:   # the defaults are read; they leave the database (the user's stay)
                for k in added:
                    opts.delValue(prefix + k)
            self.ksp[name] = ksp

    def _forms(self) -> None:
        """The forms of the approximate Schur complement and of the augmentation at the
        current state prob.w (a low quadrature degree: matrices of an approximation, not of
        the Jacobian)."""
        prob = self.prob
        c, geom, W = prob.c, prob.geom, prob.W
        u = ufl.split(prob.w)[0]
        F = geom.F(u)
        J = ufl.det(F)
        K = cl.dmu_mix_dJ(J, c)
        n_eff = c.network.shear(ufl.inner(F, F), J, c) * J ** (-4.0 / 3.0)
        kappa = 1.0 / (n_eff + K)
        cap = self.beta * n_eff
        gamma = ufl.max_value(ufl.min_value(K, cap), 0.0)
        test, trial = ufl.split(ufl.TestFunction(W)), ufl.split(ufl.TrialFunction(W))
        wgt = geom.weight()
        dx = ufl.Measure("dx", domain=prob.msh, metadata={"quadrature_degree": QUADRATURE})
        self.f_mass_kappa = compat.form(kappa * trial[1] * test[1] * wgt * dx)
        # lumped masses at the p dofs: of 1, K, n_eff and gamma
        self.f_lumped = {k: compat.form(coef * test[2] * wgt * dx)
                         for k, coef in (("m", 1.0), ("K", K), ("n_eff", n_eff),
                                         ("gamma", gamma))}
        self.M_kappa = compat.create_matrix(self.f_mass_kappa)
        self.vecs = {k: compat.create_vector(f) for k, f in self.f_lumped.items()}
        self.f_aug = None
        if self.beta > 0:   # one point per cell: A's sparsity, no locking of the added term
            dx0 = ufl.Measure("dx", domain=prob.msh, metadata={"quadrature_degree": 0})
            FinvT = ufl.inv(F).T

            def dvol(v):
                return J * ufl.inner(FinvT, geom.dF(v))
            self.f_aug = compat.form(gamma * dvol(trial[0]) * dvol(test[0]) * wgt * dx0)
            self.M_aug = compat.create_matrix(self.f_aug)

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
        # S_mu = L + M_kappa, M_kappa without the bath rows and columns (the Jacobian's
        # are identity rows)
        S = self._block_plus("S", "mm", "mk", self.M_kappa, self.f_mass_kappa, self.is_mu)
        lumped = {k: _lumped(self.vecs[k], f, self.is_p) for k, f in self.f_lumped.items()}
        m = self.m = lumped["m"]
        K, n_eff, gamma = lumped["K"] / m, lumped["n_eff"] / m, lumped["gamma"] / m
        self.theta = np.where(K > 0, np.clip(gamma / np.where(K > 0, K, 1.0), 0.0, 1.0), 0.0)
        self.n_eff = n_eff
        self.n_gamma = n_eff + self.theta * K
        self.n_K = n_eff + K
        # (1 - theta) kappa at the mu dofs (mu order), 0 on the bath (their rows are mu = g)
        self.c_rp = np.where(self.bath, 0.0, ((1.0 - self.theta) / self.n_K)[self.p_of_mu])
        if self.f_aug is not None:
            A_g = self._block_plus("A_g", "uu", "aug", self.M_aug, self.f_aug, self.is_u)
            if self.bs_u > 1:
                A_g.setBlockSize(self.bs_u)
        else:
            A_g = sub["uu"]
        if self.scatter is None:
            self._scatters(P)
        self.ksp["u"].setOperators(A_g)
        self.ksp["mu"].setOperators(S)
        for ksp in self.ksp.values():
            ksp.setUp()

    def _block_plus(self, name: str, block: str, added: str, mat, form, index_set):
        """``sub[name]`` = the Jacobian's block ``sub[block]`` plus the ``index_set`` block of
        ``form`` (assembled into ``mat`` without its Dirichlet rows and columns)."""
        sub = self.sub
        mat.zeroEntries()
        compat.assemble_matrix(mat, form, self.prob.bcs, diagonal=0.0)
        mat.assemble()
        sub[added] = mat.createSubMatrix(index_set, index_set, submat=sub.get(added))
        out = sub[block].copy(result=sub.get(name))
        out.axpy(1.0, sub[added], structure=PETSc.Mat.Structure.SUBSET_NONZERO_PATTERN)
        sub[name] = out
        return out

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
        self.g_p = self.work["p"][0].duplicate()

    def apply(self, pc, x, y):
        fwd, rev = PETSc.ScatterMode.FORWARD, PETSc.ScatterMode.REVERSE
        ins = PETSc.InsertMode.INSERT
        for name, sc in self.scatter.items():
            sc.scatter(x, self.work[name][0], ins, fwd)
        (xu, d_u), (xm, d_mu), (xp, d_p) = (self.work[k] for k in ("u", "mu", "p"))
        r_p = xp.getArray(readonly=True) / self.m
        self.r_mu.setArray(xm.getArray(readonly=True) - self.c_rp * (self.m * r_p)[self.p_of_mu])
        self.ksp["mu"].solve(self.r_mu, d_mu)
        dmu = np.empty_like(self.m)
        dmu[self.p_of_mu] = np.where(self.bath, 0.0, d_mu.getArray(readonly=True))
        dp = (self.n_gamma * r_p + self.n_eff * dmu) / self.n_K
        d_p.setArray(dp)
        th = self.theta
        self.g_p.setArray(th * (r_p + dmu) + (1.0 - th) * dp)
        self.sub["up"].mult(self.g_p, self.r_u)
        self.r_u.aypx(-1.0, xu)
        self.ksp["u"].solve(self.r_u, d_u)
        for name, sc in self.scatter.items():
            sc.scatter(self.work[name][1], y, ins, rev)
