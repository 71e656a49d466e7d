"""Python API: one entry point for every solver.

    import gelswell
    params = gelswell.preset("membrane-2.24MPa")
    res = gelswell.simulate(params, solver="fem", hours=20)
    res.final_stretch, res.equilibrium_stretch
"""
from __future__ import annotations

import contextlib
import importlib
import inspect
import math
from pathlib import Path

from gelswell import signals
from gelswell.errors import OutputError, ParameterError
from gelswell.model import equilibrium, stability, timescale
from gelswell.model.parameters import Numerics, Parameters, require
from gelswell.results import SwellingResult, checkpoint, outdir

#: solver name -> module implementing ``solve(params, tau_end, *, seconds_per_tau, ...)``
SOLVERS = {"fem": "gelswell.fem.solver", "fd": "gelswell.reduced.fd"}


def end_tau(params: Parameters, *, t_end: float | None = None, hours: float | None = None,
            tau_end: float | None = None) -> tuple[float, float]:
    """(tau_end, seconds_per_tau) from exactly one of t_end (s), hours or tau_end."""
    given = [x is not None for x in (t_end, hours, tau_end)]
    if sum(given) > 1:
        raise ParameterError("give only one of t_end (s), hours and tau_end.")
    spt = timescale.time_unit_s(params)
    if not (math.isfinite(spt) and spt > 0):
        raise ParameterError(
            f"the time unit a^2/D = {spt!r} s of these parameters is not a positive number in "
            f"double precision: geometry.a = {params.geometry.a!r} m and material.D0 = "
            f"{params.material.D0!r} m^2/s are out of range.")
    if hours is not None:
        if not (isinstance(hours, (int, float)) and math.isfinite(hours) and hours > 0):
            raise ParameterError(f"the end time {hours!r} h is not allowed: it must be a "
                                 "positive, finite number of hours.")
        t_end = 3600.0 * hours
    if tau_end is None:
        seconds = t_end if t_end is not None else 3600.0 * 20.0
        if not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds > 0):
            raise ParameterError(f"the end time {seconds!r} s is not allowed: it must be a "
                                 "positive, finite number of seconds.")
        tau_end = seconds / spt
    if not (math.isfinite(tau_end) and tau_end > 0):
        raise ParameterError(f"tau_end = {tau_end!r} is not allowed: it must be positive and "
                             "finite.")
    return float(tau_end), spt


#: the smallest first step, as a fraction of the run (the time grid overflows below)
MIN_FIRST_STEP = 1e-100





def _check_jump(params: Parameters) -> None:
    """A mesh run whose bath potential jumps at t = 0+ is refused when its surface layer
    swells at once beyond the creasing threshold (equilibrium.jump_surface_ratio, exact at
    t = 0+) and the physics says it is unstable there: a bare bath (the creasing
    threshold), or a membrane-covered one whose local margin at t = 0+ is negative (the
    layer of zero depth, held in plane at l0 under the membrane's pressure at l0).  A
    membrane-covered bath that is stable by its rule runs (the paper's beads).  With a ramp
    (numerics.bath_ramp) the run watches its own surface instead (docs/stability.md)."""
    if not params.geometry.on_mesh or params.numerics.bath_ramp > 0:
        return
    r0 = equilibrium.jump_surface_ratio(params)
    if r0 <= stability.CREASE_RATIO:
        return
    covered = params.membrane.present and params.numerics.surface_rule == "auto"
    margin, limit = equilibrium.jump_surface_margin(params) if covered else (None, None)
    if covered and margin >= 0.0:
        return
    why = (f"unstable under the membrane (local margin {margin:.3g}, {limit} limit)"
           if covered else f"beyond the creasing threshold {stability.CREASE_RATIO:g}, where "
           "the surface creases")
    raise ParameterError(
        f"geometry.shape = {params.geometry.shape!r} is refused for these parameters: just "
        "after immersion the surface layer, held in plane by the dry core, swells to the "
        f"stretch ratio {r0:.3g}, {why}, and the symmetric solution is not the physical one; "
        "start preswollen (larger material.J0), ramp the bath (numerics.bath_ramp, and the "
        "run stops if its surface turns unstable) or use a 1-D shape (docs/stability.md).")


def check_run(params: Parameters, solver: str, tau_end: float, seconds_per_tau: float) -> None:
    """Refuse, in one sentence, what a transient run would silently get wrong: an initial
    state already beyond the final one, a first step past the end time, and a parameter the
    solver would ignore.  Raises :class:`ParameterError` (or ``EquilibriumError``)."""
    num = params.numerics
    if solver == "fd" and params.geometry.on_mesh:
        raise ParameterError(
            f"solver fd is not allowed with geometry.shape = {params.geometry.shape!r}: the "
            "reduced solver is one-dimensional (sphere, cylinder, slab); a mesh needs the "
            "fem solver.")
    if solver == "fd" and num.bath_ramp > 0:
        raise ParameterError(
            "numerics.bath_ramp is not allowed with solver fd: the reduced solver makes the "
            "jump at t = 0+ of the model (the ramp is a fem start-up option).")
    eq = equilibrium.solve(params)
    _check_jump(params)
    if params.material.J0 >= eq.J:
        raise ParameterError(
            f"material.J0 = {params.material.J0!r} is not allowed for these parameters: it is "
            f"not below the equilibrium swelling ratio J = {eq.J:.6g}, and gelswell models "
            "swelling only (the gel would have to shrink).")
    hours = tau_end * seconds_per_tau / 3600.0
    if num.n_steps < 2:
        raise ParameterError(
            f"numerics.n_steps = {num.n_steps!r} is not allowed for a run: it must be at least "
            "2 (the first step numerics.first_step, then growing steps).")
    if num.first_step >= tau_end:
        raise ParameterError(
            f"numerics.first_step = {num.first_step!r} is not allowed: it is not shorter than "
            f"the run (tau_end = {tau_end:.6g}, {hours:.6g} h).")
    if num.first_step < MIN_FIRST_STEP * tau_end:
        raise ParameterError(
            f"numerics.first_step = {num.first_step!r} is not allowed: it must be at least "
            f"{MIN_FIRST_STEP:g} of the run (tau_end = {tau_end:.6g}, {hours:.6g} h), or the "
            "geometric time grid overflows.")
    default = Numerics()
    if num.stepping == "adaptive" and num.n_steps != default.n_steps:
        raise ParameterError(
            f"numerics.n_steps = {num.n_steps!r} sets the geometric time grid, which "
            "numerics.stepping = 'adaptive' does not use: set numerics.time_tol (now "
            f"{num.time_tol:g}) instead, or numerics.stepping = 'geometric'.")
    for key in ("time_tol", "max_step_ratio"):
        if num.stepping == "geometric" and getattr(num, key) != getattr(default, key):
            raise ParameterError(
                f"numerics.{key} = {getattr(num, key)!r} sets the adaptive steps, which "
                "numerics.stepping = 'geometric' does not use: set numerics.n_steps (now "
                f"{num.n_steps}) instead, or numerics.stepping = 'adaptive'.")
    _check_unused(params, solver)


def _check_unused(params: Parameters, solver: str) -> None:
    """Refuse a numerics value the run would ignore."""
    num = params.numerics
    if solver == "fd" and num.n_elements != Numerics().n_elements:
        raise ParameterError(
            f"numerics.n_elements = {num.n_elements!r} sets the FEM mesh, which the fd solver "
            f"does not use: set numerics.fd_points (now {num.fd_points}) instead.")
    if solver == "fem" and num.fd_points != Numerics().fd_points:
        raise ParameterError(
            f"numerics.fd_points = {num.fd_points!r} sets the fd solver's grid, which the fem "
            f"solver does not use: set numerics.n_elements (now {num.n_elements}) instead.")
    for key in ("on_instability", "surface_rule"):
        if not params.geometry.on_mesh and getattr(num, key) != getattr(Numerics(), key):
            raise ParameterError(
                f"numerics.{key} = {getattr(num, key)!r} applies to mesh runs, which stop "
                "where their surface turns unstable; a 1-D run never stops for it and "
                "reports its windows above the thresholds (docs/stability.md).")
    if not params.geometry.on_mesh and num.pressure != Numerics().pressure:
        raise ParameterError(
            f"numerics.pressure = {num.pressure!r} applies to mesh runs: a 1-D run's pore "
            "pressure is always pointwise, p = mu - mu_mix(J) (docs/meshes.md).")


def _out_bytes(params: Parameters, solver: str) -> int:
    num = params.numerics
    if solver == "fd":
        return outdir.run_bytes(num.n_steps, num.n_profiles, num.fd_points)
    points = num.degree_u * num.n_elements + 1
    return outdir.run_bytes(num.n_steps, num.n_profiles, points,
                            xdmf_values=12 * (points + num.n_elements + 1))


def simulate(params: Parameters, solver: str = "fem", *, t_end: float | None = None,
             hours: float | None = None, tau_end: float | None = None,
             out_dir: str | Path | None = None, progress: bool = False, comm=None,
             **options) -> SwellingResult:
    """Run a swelling simulation to ``t_end`` seconds (or ``hours``, or ``tau_end``).

    Default end time: 20 h under the parameters' time scale (``numerics.time_scale``).
    ``out_dir``: where the solver keeps what it has computed (partial results on failure,
    the XDMF file of the FEM solver); it is checked before any computation, and the files of
    an earlier run in it are removed (:func:`gelswell.results.outdir.prepare`).  The fd
    solver's points are ``numerics.fd_points`` unless ``n_points`` is given.  A run whose
    stretch still oscillates from step to step at the end raises :class:`SolverFailure`
    (:func:`gelswell.driver.check_ringing`).
    Returns a :class:`SwellingResult`.
    """
    require(params, "gelswell.simulate")
    if solver not in SOLVERS:
        raise ParameterError(
            f"unknown solver {solver!r}: choose one of " + ", ".join(SOLVERS) + ".")
    tau, spt = end_tau(params, t_end=t_end, hours=hours, tau_end=tau_end)
    check_run(params, solver, tau, spt)
    if solver == "fd":
        options.setdefault("n_points", params.numerics.fd_points)
    module = _import_solver(SOLVERS[solver])
    sig = inspect.signature(module.solve).parameters
    known = set(sig) - {"params", "tau_end", "seconds_per_tau", "out_dir", "progress", "comm",
                        "ringing_check"}
    open_ended = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in sig.values())
    unknown = [] if open_ended else sorted(set(options) - known)
    if unknown:
        raise ParameterError(f"gelswell.simulate(solver={solver!r}) has no option "
                             + ", ".join(repr(k) for k in unknown) + ": its options are "
                             + ", ".join(sorted(known)) + ".")
    if out_dir is not None:
        outdir.prepare(out_dir, need_bytes=_out_bytes(params, solver), comm=comm, take=True)
    with _unlocked_on_the_way_out(out_dir, comm):
        return module.solve(params, tau, seconds_per_tau=spt, out_dir=out_dir,
                            progress=progress, comm=comm, ringing_check=True, **options)


def _import_solver(name: str):
    """The solver's module, imported with signals deferred: a SIGTERM inside the import of
    DOLFINx's C++ extension came out as "ImportError: initialization failed", exit 1; it is
    now a RunInterrupted once the import is done."""
    with signals.deferred():
        return importlib.import_module(name)


@contextlib.contextmanager
def _unlocked_on_the_way_out(out_dir, comm):
    """The folder's lock, taken here (outdir.prepare, outdir.lock), is given back here
    however the run ends, after its last files (a SIGTERM while the solver was set up left
    the lock, and nothing else, behind, when the run driver gave it back)."""
    try:
        yield
    finally:
        if out_dir is not None and (comm is None or comm.rank == 0):
            outdir.unlock(out_dir)


def resume(out_dir: str | Path, *, progress: bool = False, comm=None) -> SwellingResult:
    """Continue the interrupted run (fem or fd) in ``out_dir`` from its last checkpoint
    (written at every profile output time of a serial run) to its end time; the result is
    that of the uninterrupted run (the same steps), saved into ``out_dir``."""
    out = Path(out_dir)
    if not out.is_dir():
        raise ParameterError(f"--resume {str(out)!r}: no such folder.")
    message = outdir.check(out)
    if message:
        raise ParameterError(message)
    message = outdir.lock(out) if (comm is None or comm.rank == 0) else None
    if message:
        raise OutputError(message)
    with _unlocked_on_the_way_out(out, comm):
        data = checkpoint.load(out)
        module = _import_solver(SOLVERS[data["meta"]["solver"]])
        return module.resume(out, data, progress=progress, comm=comm)
