"""Laws as objects, chosen by name in the parameters (``material.permeability``,
``material.mixing``, ``material.network``, ``membrane.law``), with a registry a user adds
their own to from Python.

A permeability law is :class:`Permeability`: ``law(J, c)`` is ``D(J)/D0``, the
deformation-dependent factor of the Darcy mobility ``M = D0 (D(J)/D0) (J - 1) C^-1``
(docs/model.md section 4), for ``J`` a NumPy value (real or complex: the FD solver's
Jacobian is a complex step), or a UFL expression (the FEM's residual; its Jacobian is UFL's
derivative of it), and ``c`` the :class:`gelswell.model.constitutive.Coefficients` (the
material's ``beta`` and ``delta`` among them).  Write it with arithmetic, powers and the
functions of :func:`gelswell.model.constitutive.ops` (``ops(J).exp``, ``ops(J).ln``), and
every solver and shape uses it.

    from gelswell.model import laws

    class Exponential(laws.Permeability):
        name = "exponential"
        def __call__(self, J, c):
            return (J - 1 + c.delta) / J * laws.ops(J).exp(0.05 * (J - 1))

    laws.register(Exponential())
    params = gelswell.preset("free").with_values({"material.permeability": "exponential"})

A name ``module:attribute`` is imported on first use (a law object, or a class made with no
arguments), so that processes the law was not registered in (sweeps' worker processes, the
command line: ``--set material.permeability=mylaws:exponential``) find it too.
``demos/own_permeability.py`` runs one with both solvers.
"""
from __future__ import annotations

import importlib

from gelswell.errors import ParameterError
from gelswell.model.backend import ops  # noqa: F401  (for the users' laws)


class Permeability:
    """``D(J)/D0``; subclasses set ``name`` and define :meth:`__call__`."""

    name = ""

    def __call__(self, J, c):
        raise NotImplementedError

    def unshifted(self, J, c):
        """The value the paper time scale's ``D(J_inf)`` uses (the law itself unless a law
        says otherwise)."""
        return self(J, c)

    def __repr__(self) -> str:
        return f"<permeability law {self.name!r}>"


class PaperPermeability(Permeability):
    """``D(J)/D0 = (J - 1 + delta) J^(beta - 1)``: eq. 15 of the paper with the start-up
    shift ``delta`` of its section 2.8; :meth:`unshifted` is eq. 15 as the paper quotes it,
    ``(J - 1)/J J^beta``."""

    name = "paper"

    def __call__(self, J, c):
        return (J - 1 + c.delta) * J ** (c.beta - 1)

    def unshifted(self, J, c):
        return (J - 1) / J * J ** c.beta


class Mixing:
    """The Flory-Huggins interaction parameter chi(J) (``material.mixing``; docs/model.md
    section 3): the mixing energy is ``W_mix = (J - 1) ln((J - 1)/J) - ln(J)/alpha
    + chi(J) (J - 1)/J``, so that its chi term enters the chemical potential as
    ``d/dJ [chi (J - 1)/J]``.  Subclasses set ``name`` and define :meth:`chi`, :meth:`dchi`
    and :meth:`d2chi` (its first two derivatives in J; NumPy, complex and UFL values), or
    the terms :meth:`mu_chi` and :meth:`dmu_chi` in closed form."""

    name = ""

    def chi(self, J, c):
        raise NotImplementedError

    def dchi(self, J, c):
        raise NotImplementedError

    def d2chi(self, J, c):
        raise NotImplementedError

    def mu_chi(self, J, c):
        """d/dJ [chi(J) (J - 1)/J], the chi term of mu_mix."""
        return self.dchi(J, c) * (J - 1) / J + self.chi(J, c) / J**2

    def dmu_chi(self, J, c):
        """d/dJ of :meth:`mu_chi`."""
        return (self.d2chi(J, c) * (J - 1) / J + 2 * self.dchi(J, c) / J**2
                - 2 * self.chi(J, c) / J**3)

    def mu_mix(self, log_term, J, c):
        """mu_mix = dW_mix/dJ with ``log_term`` = ln((J - 1)/J) (eq. 11)."""
        return log_term + (1 - 1 / c.alpha) / J + self.mu_chi(J, c)

    def dmu_mix_dJ(self, J, c):
        """d mu_mix / dJ."""
        return 1 / (J - 1) - 1 / J - (1 - 1 / c.alpha) / J**2 + self.dmu_chi(J, c)

    def __repr__(self) -> str:
        return f"<mixing law {self.name!r}>"


class Network:
    """The elastic energy of the polymer network per dry volume (``material.network``;
    docs/model.md section 3), isotropic, as a function ``W(I1, J)`` of ``I1 = tr(F^T F)`` and
    ``J = det F`` (kT/Omega units; ``c.n = N Omega`` is the neo-Hookean modulus).
    Subclasses set ``name`` and define :meth:`energy` and its two derivatives, through
    :meth:`shear` ``= 2 dW/dI1`` and :meth:`volumetric` ``= dW/dJ`` (NumPy, complex and UFL
    values: arithmetic, powers and ``ops``); every stress follows from those two:

    * nominal (first Piola-Kirchhoff) effective stress ``dW/dF = G F + J W_J F^-T``
      (``G`` = shear, ``W_J`` = volumetric), the FEM's residual;
    * principal true effective stresses ``sigma'_i = G l_i^2/J + W_J``, their differences
      ``sigma'_1 - sigma'_2 = G (l_1^2 - l_2^2)/J`` (the 1-D equilibrium rates), the FD
      solver, the exact roots and the profiles.

    ``tests/test_laws.py`` checks the derivatives against the energy (complex step) and runs
    a law of a user's on both solvers."""

    name = ""

    def energy(self, I1, J, c):
        raise NotImplementedError

    def shear(self, I1, J, c):
        """2 dW/dI1 (n for the neo-Hookean network)."""
        raise NotImplementedError

    def volumetric(self, I1, J, c):
        """dW/dJ (-n/J for the neo-Hookean network)."""
        raise NotImplementedError

    def nominal(self, F, c):
        """The effective nominal stress dW/dF = G F + J W_J F^-T (a 3x3 tensor)."""
        o = ops(F)
        J, I1 = o.det(F), o.inner(F, F)
        return self.shear(I1, J, c) * F + J * self.volumetric(I1, J, c) * o.transpose(o.inv(F))

    def tensor(self, F, c):
        """The effective true stress sigma' = (G F F^T + J W_J I)/J."""
        o = ops(F)
        J, I1 = o.det(F), o.inner(F, F)
        return (self.shear(I1, J, c) * o.dot(F, o.transpose(F))
                + J * self.volumetric(I1, J, c) * o.identity(F)) / J

    def principal(self, li, stretches, J, c):
        """The principal true effective stress along the stretch ``li``, one of
        ``stretches`` (all three), at the swelling ratio ``J``."""
        I1 = sum(x**2 for x in stretches)
        return self.shear(I1, J, c) * li**2 / J + self.volumetric(I1, J, c)

    def modulus(self, stretches, J, c):
        """G = 2 dW/dI1 at the principal ``stretches``: sigma'_1 - sigma'_2 =
        G (l_1^2 - l_2^2)/J."""
        return self.shear(sum(x**2 for x in stretches), J, c)

    def isotropic_dlam(self, lam, c):
        """d/d lam of sigma'(lam, lam, lam) in closed form, or None (then the exact root's
        Newton polish takes a complex step)."""
        return None

    def __repr__(self) -> str:
        return f"<network law {self.name!r}>"


class NeoHookean(Network):
    """``W = n/2 (I1 - 3 - 2 ln J)`` (the paper's, Hong et al. 2008): ``G = n``,
    ``W_J = -n/J``, so ``sigma'_i = n (l_i^2 - 1)/J`` and ``dW/dF = n (F - F^-T)``.  Its
    stresses are written in those closed forms, which tests/test_laws.py checks against the
    base class's derivation from the energy."""

    name = "neo-hookean"

    def energy(self, I1, J, c):
        return c.n / 2 * (I1 - 3 - 2 * ops(J).ln(J))

    def shear(self, I1, J, c):
        return c.n

    def volumetric(self, I1, J, c):
        return -c.n / J

    def nominal(self, F, c):
        o = ops(F)
        return c.n * (F - o.transpose(o.inv(F)))

    def tensor(self, F, c):
        o = ops(F)
        return c.n * (o.dot(F, o.transpose(F)) - o.identity(F)) / o.det(F)

    def principal(self, li, stretches, J, c):
        return c.n * (li**2 - 1) / J

    def modulus(self, stretches, J, c):
        return c.n

    def isotropic_dlam(self, lam, c):
        return c.n * (-lam**-2 + 3 * lam**-4)     # of n (lam^2 - 1)/lam^3


class PaperMixing(Mixing):
    """chi = chi0 + chi1 phi (1 - phi), phi = 1/J: eq. 8 of the paper (``chi0``, ``chi1`` of
    the Coefficients); its terms of mu_mix in closed form (eq. 11)."""

    name = "paper"

    def chi(self, J, c):
        return c.chi0 + c.chi1 * (J - 1) / J**2

    def dchi(self, J, c):
        return c.chi1 * (2 - J) / J**3

    def d2chi(self, J, c):
        return c.chi1 * (2 * J - 6) / J**4

    def mu_chi(self, J, c):
        return (c.chi0 - c.chi1) / J**2 + 4 * c.chi1 / J**3 - 3 * c.chi1 / J**4

    def dmu_chi(self, J, c):
        return -2 * (c.chi0 - c.chi1) / J**3 - 12 * c.chi1 / J**4 + 12 * c.chi1 / J**5

    # eq. 11 and its derivative summed term by term, in the order of gelswell 0.3 (the same
    # round-off, the same runs to the last bit)
    def mu_mix(self, log_term, J, c):
        return (log_term + (1 - 1 / c.alpha) / J + (c.chi0 - c.chi1) / J**2
                + 4 * c.chi1 / J**3 - 3 * c.chi1 / J**4)

    def dmu_mix_dJ(self, J, c):
        return (1 / (J - 1) - 1 / J - (1 - 1 / c.alpha) / J**2 - 2 * (c.chi0 - c.chi1) / J**3
                - 12 * c.chi1 / J**4 + 12 * c.chi1 / J**5)


class MembraneLaw:
    """A membrane law (docs/model.md section 5): the surface energy per reference area of the
    bath surface, ``(h/a) w(l1, l2)`` in (kT/Omega) a, of its in-plane stretches, with
    ``k = g_m h/a`` (g_m = G_m Omega / kT) from the Coefficients.  Every method works on
    floats, NumPy arrays and UFL expressions.  Subclasses set ``name`` and define
    :meth:`energy`, :meth:`energy_dl1` (the law is symmetric: swap the arguments for d/dl2)
    and :meth:`energy_invariants`; the sphere's pressure and its derivative follow from
    :meth:`energy_dl1` unless a law gives them in closed form."""

    name = ""

    def energy(self, l1, l2, k):
        raise NotImplementedError

    def energy_dl1(self, l1, l2, k):
        raise NotImplementedError

    def energy_invariants(self, I1, Js, k):
        """:meth:`energy` of the surface invariants I1 = l1^2 + l2^2, Js = l1 l2."""
        raise NotImplementedError

    def pressure(self, lam, k):
        """True pressure on a sphere of stretch ``lam``: the variation of the energy at
        l1 = l2 = lam, 2 w_1(lam, lam), over the area stretch lam^2."""
        return 2 * self.energy_dl1(lam, lam, k) / lam**2

    def pressure_dlam(self, lam, k):
        """d :meth:`pressure` / d lam (complex step; NumPy values)."""
        import numpy as np
        h = 1e-30
        return np.imag(self.pressure(lam + 1j * h, k)) / h

    def __repr__(self) -> str:
        return f"<membrane law {self.name!r}>"


class NoMembrane(MembraneLaw):
    """Free swelling: no membrane."""

    name = "none"

    def energy(self, l1, l2, k):
        return 0.0 * l1

    def energy_dl1(self, l1, l2, k):
        return 0.0 * l1

    def energy_invariants(self, I1, Js, k):
        return 0.0 * Js

    def pressure(self, lam, k):
        return 0.0 * lam

    def pressure_dlam(self, lam, k):
        return 0.0 * lam


class PaperMembrane(MembraneLaw):
    """w = 2 G_m (l^5/5 + 1/l), l = sqrt(l1 l2); on a sphere its pressure is eq. 21 of the
    paper, P_m = 2 G_m (h/a) (lambda^2 - lambda^-4)."""

    name = "paper"

    def energy(self, l1, l2, k):
        L = (l1 * l2) ** 0.5
        return 2 * k * (L**5 / 5 + 1 / L)

    def energy_dl1(self, l1, l2, k):
        L = (l1 * l2) ** 0.5
        return k * (L**5 - 1 / L) / l1

    def energy_invariants(self, I1, Js, k):
        return 2 * k * (Js**2.5 / 5 + Js**-0.5)

    def pressure(self, lam, k):
        return 2 * k * (lam**2 - lam**-4)

    def pressure_dlam(self, lam, k):
        return 2 * k * (2 * lam + 4 * lam**-5)


class ThinShell(MembraneLaw):
    """The incompressible neo-Hookean membrane w = G_m/2 (l1^2 + l2^2 + (l1 l2)^-2 - 3); on a
    sphere P_m = 2 G_m (h/a) (lambda^-1 - lambda^-7)."""

    name = "thin-shell"

    def energy(self, l1, l2, k):
        return k / 2 * (l1**2 + l2**2 + (l1 * l2) ** -2 - 3)

    def energy_dl1(self, l1, l2, k):
        return k * (l1 - l1**-3 * l2**-2)

    def energy_invariants(self, I1, Js, k):
        return k / 2 * (I1 + Js**-2 - 3)

    def pressure(self, lam, k):
        return 2 * k * (lam**-1 - lam**-7)

    def pressure_dlam(self, lam, k):
        return 2 * k * (-lam**-2 + 7 * lam**-8)


_REGISTRY: dict[str, dict[str, object]] = {
    "permeability": {"paper": PaperPermeability()},
    "mixing": {"paper": PaperMixing()},
    "network": {"neo-hookean": NeoHookean()},
    "membrane": {law.name: law for law in (NoMembrane(), PaperMembrane(), ThinShell())},
}
_BASES = {"permeability": Permeability, "mixing": Mixing, "network": Network,
          "membrane": MembraneLaw}
#: the parameter each kind of law is chosen by
_KEYS = {"permeability": "material.permeability", "mixing": "material.mixing",
         "network": "material.network", "membrane": "membrane.law"}


def register(law, kind: str = "permeability") -> None:
    """Make ``law`` (an instance of :class:`Permeability`, or of :class:`Mixing` with
    ``kind="mixing"``, of :class:`Network` with ``kind="network"``, or of
    :class:`MembraneLaw` with ``kind="membrane"``) choosable by its ``name``.  A name
    taken by another law is refused (the FEM keeps the forms a law was compiled into)."""
    base = _BASES[kind]
    if not isinstance(law, base) or not isinstance(law.name, str) or not law.name:
        raise ParameterError(f"a {kind} law is an instance of gelswell.model.laws."
                             f"{base.__name__} with a name.")
    known = _REGISTRY[kind].get(law.name)
    if known is not None and known is not law:
        raise ParameterError(f"the {kind} law name {law.name!r} is taken: choose another "
                             "name.")
    if known is None:
        check(law, kind)
    _REGISTRY[kind][law.name] = law


def _derivative(f, x: float) -> tuple[float, bool]:
    """(df/dx at x, by complex step): a complex step where ``f`` takes complex values, else
    a central difference (False)."""
    h = 1e-30
    try:
        v = complex(f(complex(x, h)))
        if v.imag != 0.0 or v.real != v.real:
            return v.imag / h, True
    except (TypeError, ValueError, OverflowError):
        pass
    d = 1e-6 * max(abs(x), 1.0)
    return (float(f(x + d)) - float(f(x - d))) / (2 * d), False


def check(law, kind: str) -> None:
    """Refuse a law whose derivatives are not those of its function, compared at a few states
    with a complex step (a central difference for a law that takes no complex values): a
    mixing law's dchi and d2chi, a network's shear (2 dW/dI1) and volumetric (dW/dJ), a
    membrane's energy_dl1 and energy_invariants.  A mixing law with dchi 5 times too large
    ran and gave a wrong equilibrium (3.75 against its chi's 3.19)."""
    import types

    import numpy as np
    # the paper's dimensionless numbers (constitutive.Coefficients of the free preset, with
    # the 2.24 MPa membrane's): the state the laws are evaluated at
    c = types.SimpleNamespace(n=5.51057e-4, alpha=300.0, chi0=0.49, chi1=0.04, beta=1.5,
                              delta=0.1, g_m=1.628e-2, h_over_a=0.125, law="paper",
                              log_floor=0.0)
    tests = []       # (what, where, the law's value, the function, the point)
    if kind == "mixing":
        for J in (1.05, 1.5, 3.0, 10.0, 30.0):
            tests.append(("dchi", f"J = {J:g}", lambda J=J: law.dchi(J, c),
                          lambda x: law.chi(x, c), J))
            tests.append(("d2chi", f"J = {J:g}", lambda J=J: law.d2chi(J, c),
                          lambda x: law.dchi(x, c), J))
    elif kind == "network":
        for J in (1.02, 1.5, 3.0, 10.0):
            I1 = 1.2 * 3.0 * J ** (2.0 / 3.0)
            where = f"I1 = {I1:.4g}, J = {J:g}"
            tests.append(("shear / 2", where, lambda I1=I1, J=J: law.shear(I1, J, c) / 2,
                          lambda x, J=J: law.energy(x, J, c), I1))
            tests.append(("volumetric", where, lambda I1=I1, J=J: law.volumetric(I1, J, c),
                          lambda x, I1=I1: law.energy(I1, x, c), J))
    elif kind == "membrane":
        k = 0.01
        for l1, l2 in ((1.1, 1.3), (1.5, 1.2), (2.0, 2.0)):
            where = f"(l1, l2) = ({l1:g}, {l2:g})"
            tests.append(("energy_dl1", where, lambda l1=l1, l2=l2: law.energy_dl1(l1, l2, k),
                          lambda x, l2=l2: law.energy(x, l2, k), l1))
            try:
                w, wi = float(law.energy(l1, l2, k)), float(law.energy_invariants(
                    l1**2 + l2**2, l1 * l2, k))
            except (NotImplementedError, AttributeError):
                continue
            if not abs(w - wi) <= 1e-9 * max(abs(w), 1e-300):
                raise ParameterError(
                    f"the membrane law {law.name!r} is inconsistent: its energy_invariants at "
                    f"{where} is {wi:.6g}, its energy {w:.6g}; they must be the same energy.")
    for what, where, value, f, x in tests:
        try:
            value = float(np.real(value()))
            d, exact = _derivative(f, x)
        except (NotImplementedError, AttributeError):
            continue          # terms in closed form instead, or numbers beyond the paper's
        tol = (1e-7 if exact else 1e-4) * max(abs(d), abs(value), 1e-8)
        if not abs(value - d) <= tol:
            raise ParameterError(
                f"the {kind} law {law.name!r} is inconsistent: its {what} at {where} is "
                f"{value:.6g}, but the derivative of the function it derives is {d:.6g} there "
                f"({'a complex step' if exact else 'a central difference'}); a law's "
                "derivatives must be those of its function (docs/model.md section 3).")


def names(kind: str = "permeability") -> tuple[str, ...]:
    return tuple(_REGISTRY[kind])


def get(name: str, kind: str = "permeability"):
    """The law of ``name``: a registered one, or ``module:attribute`` imported."""
    table = _REGISTRY[kind]
    if name in table:
        return table[name]
    if ":" in name:
        module, _, attr = name.partition(":")
        try:
            obj = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise ParameterError(f"{_KEYS[kind]} = {name!r} cannot be imported ({exc}).") \
                from None
        law = obj() if isinstance(obj, type) else obj
        if not isinstance(law, _BASES[kind]):
            raise ParameterError(f"{_KEYS[kind]} = {name!r} is no {kind} law (an instance "
                                 f"of gelswell.model.laws.{_BASES[kind].__name__}).")
        check(law, kind)
        table[name] = law
        return law
    raise ParameterError(f"{_KEYS[kind]} = {name!r} is not allowed: choose one of "
                         + ", ".join(repr(k) for k in table) + ", a law registered with "
                         "gelswell.model.laws.register, or module:attribute.")


__all__ = ["Permeability", "PaperPermeability", "Mixing", "PaperMixing", "Network",
           "NeoHookean", "MembraneLaw",
           "NoMembrane", "PaperMembrane", "ThinShell", "register", "names", "get", "ops",
           "check"]
