"""Tanaka-Fillmore (TF) linear model of a swelling sphere (docs/model.md section 10, paper
section 7.2; docs/linear.md).

A fitting model: the initial radius ``a0`` and the final radius ``a`` are inputs, the
kinetics (``D``, and for a membrane-constrained gel the membrane stiffness) are fitted.

Model (linear poroelasticity on the final-size sphere, ``0 < r < a``)
-------------------------------------------------------------------
``u(r, t)`` is the radial displacement measured from the final state, ``theta = div u =
du/dr + 2u/r``.  With bulk modulus ``K``, shear modulus ``mu_s`` and friction ``f``:

    f du/dt = (K + 4/3 mu_s) d(theta)/dr,   i.e.   du/dt = D d/dr( (1/r^2) d(r^2 u)/dr ),
    D = (K + 4/3 mu_s) / f,     u(0, t) = 0,     u(r, 0) = -(Delta a0) r / a,  Delta a0 = a - a0,
    sigma_rr = (K - 2/3 mu_s) theta + 2 mu_s du/dr = (K + 4/3 mu_s) theta - 4 mu_s u / r.

Surface condition (the choice made here)
---------------------------------------
A linear membrane of modulus ``E_m`` whose natural radius is the initial radius ``a0`` pushes
on the surface with the true radial stress ``-E_m (a + u(a) - a0)/a0 = -E_m (u(a) + Delta a0)/a0``.
The final state ``u = 0`` therefore already carries the stress ``sigma_f = -E_m Delta a0 / a0``
(the actuation stress): linearising about that pre-stressed final state, the stress *change*
``sigma_rr(u)`` (the formula above) obeys

    sigma_rr(u)(a) = -E_m u(a) / a0          (E_m = 0: free surface, sigma_rr(u)(a) = 0)

and the total surface stress is ``sigma_f + sigma_rr(u)(a) = -E_m (u(a) + Delta a0)/a0``:
zero at ``t = 0`` (membrane unstretched), ``sigma_f`` at the end.  This condition is linear
and makes ``u -> 0``, so the final radius is the given ``a``, as a fitting model requires.

The paper's eq. 25 prints ``sigma_rr(a) = -E_m (u - Delta a0)/a0``.
Taken literally, with ``sigma_rr`` the stress of ``u`` alone and ``u`` the displacement from
the final state, it has the wrong sign in front of ``Delta a0`` (the membrane strain is
``(u + Delta a0)/a0``) and, because ``sigma_rr(u) = 0`` at ``u = 0``, its steady state is not
``u = 0``: the uniform state ``u = c r`` (``sigma_rr = 3 K c``) gives
``u(a) = +Delta a0 e X/(3 + e X)`` (``e = E_m/K``, ``X = a/a0``), a gel ending *larger* than
the given final radius (with the sign corrected but still read as the stress of ``u`` alone:
``-Delta a0 e X/(3 + e X)``, smaller).  Read as the *total* stress with the sign corrected it
is exactly the condition used here.
The initial condition in eq. 25 (``(u - Delta a0 r)/a``) is garbled too; ``-Delta a0 r/a`` is
the uniform dilatation back to the initial size.

Non-dimensional form
--------------------
``rho = r/a``, ``v = u/Delta a0``, ``tau = D t / a^2``:

    v_tau = d/drho( (1/rho^2) d(rho^2 v)/drho ),   v(0) = 0,   v(rho, 0) = -rho,
    theta(1) + beta v(1) = 0,   beta = (E_m a/a0 - 4 mu_s) / (K + 4/3 mu_s)
                                     = (e a/a0 - 4 s) / (1 + 4 s/3),   s = mu_s/K,  e = E_m/K.

The shear modulus and the membrane enter *only* through ``beta`` (shear acts as a negative
surface spring): the kinetics cannot tell them apart, and only ``D`` and ``beta`` are
identifiable from a stretch history (``E_m/K`` follows once ``mu_s/K`` is fixed).  The surface
stretch is ``lambda(t) = (a + Delta a0 v(1, tau)) / a0``.  ``beta > -3`` always (``K > 0``).

Solutions
---------
* :func:`free_series_fraction`: the classic series for ``beta = 0`` (free, shear-free),
  ``(a(t) - a)/(a0 - a) = (6/pi^2) sum n^-2 exp(-n^2 t/tau_TF)``, ``tau_TF = a^2/(pi^2 D)``,
  to 1e-15 at every time (short-time ``ierfc`` form below ``D t/a^2 = 0.05``).
* :func:`surface_modes`: the exact eigenfunction expansion for any ``beta``
  (``v = sum c_n j1(x_n rho) exp(-x_n^2 tau)``, ``x j0(x) + beta j1(x) = 0``), with the slowly
  converging tail summed in closed form (Kummer).  Used by the fit.
* :func:`surface_numerical`: the numerical solver: P1 Galerkin in ``rho`` with the ``rho^2``
  weight integrated exactly (symmetric weak form ``(v_tau, w) + (theta(v), theta(w)) +
  beta v(1) w(1) = 0``), mesh graded toward the surface, Crank-Nicolson in time on steps
  graded as ``tau_k = tau_end (k/N)^4`` with the first 8 steps backward Euler (Rannacher
  start-up: the initial data do not satisfy the surface condition).  Second order in space and
  time; beyond the point where 1e-6 of the change is left the run continues with
  backward-Euler steps growing by 25 % (CN would make the slowest mode change sign).

Fitting: :func:`fit_tf` (least squares on the log of the stretch, ``log D`` and ``log(E_m/K)``
Fitting ``D`` and ``beta`` to a stretch history is a study:
:func:`gelswell.studies.tf_fit.fit_tf` (least squares on the log of the stretch, ``log D`` and
``log(E_m/K)`` as parameters, standard errors from the Jacobian at the optimum).  CLI:
``gelswell linear`` (:mod:`gelswell.cli.linear`).

Modules: :mod:`~gelswell.reduced.tanaka_fillmore.params` (:class:`TFParameters`, ``beta``),
:mod:`~gelswell.reduced.tanaka_fillmore.series` (the free series),
:mod:`~gelswell.reduced.tanaka_fillmore.modes` (the eigen-expansion),
:mod:`~gelswell.reduced.tanaka_fillmore.numerical` (the FE/CN solver and its convergence
study) and :mod:`~gelswell.reduced.tanaka_fillmore.solver` (:func:`solve_tf`); their public
names are re-exported here.
"""
from gelswell.reduced.tanaka_fillmore.modes import (
    END_FRACTION,
    Modes,
    default_n_modes,
    default_tau_end,
    fit_n_modes,
    mode_roots,
    surface_modes,
)
from gelswell.reduced.tanaka_fillmore.numerical import (
    CHECK_FRACTIONS,
    N_ELEMENTS,
    N_STARTUP,
    N_STEPS,
    SPACE_GRADING,
    TAIL_GROWTH,
    TIME_GRADING,
    assemble,
    convergence_study,
    radial_mesh,
    step_sequence,
    surface_numerical,
    time_grid,
)
from gelswell.reduced.tanaka_fillmore.params import (
    BETA_MAX,
    TFParameters,
    beta_of,
    check_non_negative,
    check_positive,
    check_radii,
    membrane_ratio_of,
)
from gelswell.reduced.tanaka_fillmore.series import (
    SHORT_TIME_TAU,
    free_series_fraction,
    free_series_stretch,
    series_of_tau,
)
from gelswell.reduced.tanaka_fillmore.solver import METHODS, end_tau, solve_tf

__all__ = [
    "BETA_MAX", "CHECK_FRACTIONS", "END_FRACTION", "METHODS", "N_ELEMENTS", "N_STARTUP",
    "N_STEPS", "SHORT_TIME_TAU", "SPACE_GRADING", "TAIL_GROWTH", "TIME_GRADING", "Modes",
    "TFParameters", "assemble", "beta_of", "check_non_negative", "check_positive", "check_radii",
    "convergence_study", "default_n_modes", "default_tau_end", "end_tau", "fit_n_modes",
    "free_series_fraction", "free_series_stretch", "membrane_ratio_of", "mode_roots",
    "radial_mesh", "series_of_tau", "solve_tf", "step_sequence", "surface_modes",
    "surface_numerical", "time_grid",
]
