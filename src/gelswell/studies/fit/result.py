"""What a fit returns: :class:`FitResult` (values, standard errors, correlations, warnings,
the stages) with a :class:`CurveFit` per curve, and its files: ``fit.json``, ``fitted.toml``,
``CURVE.toml`` per curve and ``fit.png``."""
from __future__ import annotations

import json
import math
import os
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gelswell.errors import ParameterError
from gelswell.model.parameters import Parameters, split_key
from gelswell.results import jsonable
from gelswell.studies.plotting import pyplot


@dataclass
class CurveFit:
    """Data and model of one curve after a fit."""

    name: str
    source: str | None
    case: dict[str, Any]
    case_preset: str | None
    size_column: str
    reference: str
    quantity: str
    time_s: np.ndarray
    measured: np.ndarray            # measured ratio (the fitted quantity)
    fitted_mask: np.ndarray
    plateau_mask: np.ndarray
    model: np.ndarray               # fitted model at the data times
    model_start: np.ndarray | None  # model at the starting values
    residual_rms: float
    completion: float               # of the fitted model at the last data time
    equilibrium_ratio: float        # fitted final value of the fitted quantity
    dense_time_s: np.ndarray
    dense_model: np.ndarray
    dense_start: np.ndarray | None
    params: Parameters = field(repr=False, default=None)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "source": self.source, "case": self.case,
                "case_preset": self.case_preset, "size_column": self.size_column,
                "reference": self.reference, "quantity": self.quantity,
                "n_points": int(self.time_s.size), "n_fitted": int(self.fitted_mask.sum()),
                "n_plateau": int(self.plateau_mask.sum()),
                "residual_rms": self.residual_rms,
                "completion_at_last_point": self.completion,
                "fitted_final_ratio": self.equilibrium_ratio,
                "time_s": self.time_s, "measured": self.measured,
                "fitted": self.fitted_mask, "plateau": self.plateau_mask,
                "model": self.model, "model_start": self.model_start,
                "dense_time_s": self.dense_time_s, "dense_model": self.dense_model,
                "dense_model_start": self.dense_start}


@dataclass
class FitResult:
    """What :func:`gelswell.studies.fit.fit` returns.  ``values``/``stderr``/``start`` are
    keyed by the key labels (``material.chi0``, ``membrane.G_m@coated``); ``covariance`` and
    ``correlation`` are in the order of ``keys``.  ``params`` is the base with the shared
    fitted values, ``curve_params`` each curve's full parameters."""

    keys: list[str]
    values: dict[str, float]
    stderr: dict[str, float]
    start: dict[str, float]
    bounds: dict[str, tuple[float, float]]
    covariance: np.ndarray
    correlation: np.ndarray
    residual_norm: float             # sqrt(RSS), RSS of the ln residuals
    rss: float
    s2: float                        # RSS / (n - p)
    n_points: int
    n_params: int
    estimator: str                   # "staged" or "refined"
    solver: str
    solver_options: dict[str, Any]
    time_scale: str
    warnings: list[str]
    notes: list[str]
    stages: list[dict[str, Any]]
    seconds: float
    transient_solves: int
    cycles: int
    curves: list[CurveFit]
    params: Parameters = field(repr=False, default=None)
    curve_params: dict[str, Parameters] = field(repr=False, default_factory=dict)

    @property
    def residual_rms(self) -> float:
        return math.sqrt(self.rss / self.n_points)

    def to_dict(self) -> dict[str, Any]:
        d = {
            "parameters": {k: {"value": self.values[k], "stderr": self.stderr[k],
                               "start": self.start[k], "bounds": list(self.bounds[k])}
                           for k in self.keys},
            "keys": self.keys,
            "correlation": self.correlation,
            "covariance": self.covariance,
            "residual_norm": self.residual_norm,
            "residual_rms": self.residual_rms,
            "rss": self.rss, "s2": self.s2,
            "n_points": self.n_points, "n_params": self.n_params,
            "degrees_of_freedom": self.n_points - self.n_params,
            "residual_quantity": "ln(model) - ln(measured) of the diameter ratio (see "
                                 "curves[].quantity), every fitted point with weight 1",
            "estimator": self.estimator,
            "standard_errors": "from one forward-difference Jacobian J of the full transient "
                               "model w.r.t. every fitted key on every fitted point at the "
                               "estimate: cov = s^2 H^-1 M M^T H^-T, H = M J, M the estimating "
                               "equations of the estimator (M = J^T for the refined least "
                               "squares: cov = s^2 (J^T J)^-1), s^2 = RSS/(n - p)",
            "warnings": self.warnings, "notes": self.notes,
            "solver": self.solver, "solver_options": self.solver_options,
            "time_scale": self.time_scale,
            "stages": self.stages, "seconds": self.seconds,
            "transient_solves": self.transient_solves, "cycles": self.cycles,
            "curves": [c.to_dict() for c in self.curves],
            "fitted_parameters": self.params.to_dict() if self.params else None,
        }
        return jsonable(d)

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def table(self) -> str:
        """The fitted values as a text table."""
        w = max(len(k) for k in self.keys)
        lines = [f"  {'key':<{w}}  {'value':>13}  {'stderr':>10}  {'rel.':>8}  {'start':>12}"]
        for k in self.keys:
            v, s = self.values[k], self.stderr[k]
            rel = f"{abs(s / v):8.2%}" if math.isfinite(s) and v != 0 else "       -"
            ss = f"{s:10.3g}" if math.isfinite(s) else "  not det."
            lines.append(f"  {k:<{w}}  {v:13.6g}  {ss}  {rel}  {self.start[k]:12.6g}")
        return "\n".join(lines)

    def toml_fitted(self) -> str:
        """TOML with the shared fitted ``material.*`` values (combine with any preset)."""
        lines = ["# gelswell fit: the fitted values (shared material keys); stderr in the "
                 "comments.",
                 "# Combine with a case, e.g.:  gelswell run --preset membrane-2.24MPa "
                 "--config fitted.toml",
                 "# Complete parameters of each fitted curve: CURVE.toml next to this file.", ""]
        per_sec: dict[str, list[str]] = {}
        skipped = []
        for k in self.keys:
            if "@" in k or not k.startswith("material."):
                skipped.append(k)
                continue
            sec, name = split_key(k)
            s = self.stderr[k]
            per_sec.setdefault(sec, []).append(
                f"{name} = {self.values[k]!r}" + (f"  # +/- {s:.3g}" if math.isfinite(s) else
                                                   "  # not determined"))
        for sec, items in per_sec.items():
            lines.append(f"[{sec}]")
            lines.extend(items)
            lines.append("")
        if skipped:
            lines.append("# fitted per case (see the curves' TOML files): " + ", ".join(skipped))
        return "\n".join(lines) + "\n"

    def save(self, out_dir: str | Path, *, plot: bool = True) -> Path:
        """Write ``fit.json``, ``fitted.toml``, ``CURVE.toml`` per curve and ``fit.png`` into
        ``out_dir``; the files are made in a temporary folder and moved in at the end."""
        out = Path(out_dir)
        if out.exists() and not out.is_dir():
            raise ParameterError(f"--out {str(out)!r} exists and is not a folder.")
        parent = out.parent if str(out.parent) else Path(".")
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".fit-tmp-", dir=parent))
        try:
            files = {"fit.json": self.to_json() + "\n", "fitted.toml": self.toml_fitted()}
            for c in self.curves:
                files[_safe(c.name) + ".toml"] = (
                    f"# gelswell fit: complete parameters of curve {c.name!r} with the fitted "
                    f"values\n# reproduce: gelswell run --config {_safe(c.name)}.toml\n"
                    + c.params.to_toml())
            for name, text in files.items():
                (tmp / name).write_text(text)
            if plot:
                self.plot(tmp / "fit.png")
            out.mkdir(parents=True, exist_ok=True)
            for f in tmp.iterdir():
                os.replace(f, out / f.name)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        return out

    def plot(self, path: str | Path) -> Path:
        """Data against the fitted model (and the model at the starting values)."""
        plt = pyplot()
        fig, (ax, axr) = plt.subplots(2, 1, figsize=(7.5, 7.0), sharex=True,
                                      gridspec_kw={"height_ratios": [3, 1.3]})
        colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
        for i, c in enumerate(self.curves):
            col = colours[i % len(colours)]
            th = c.time_s / 3600.0
            ax.plot(th[c.fitted_mask], c.measured[c.fitted_mask], "o", ms=4, color=col,
                    mfc="none", label=f"{c.name} (data)")
            if np.any(~c.fitted_mask):
                ax.plot(th[~c.fitted_mask], c.measured[~c.fitted_mask], "x", ms=5, color=col)
            ax.plot(c.dense_time_s / 3600.0, c.dense_model, "-", color=col, lw=1.6,
                    label=f"{c.name} (fitted)")
            if c.dense_start is not None:
                ax.plot(c.dense_time_s / 3600.0, c.dense_start, "--", color=col, lw=1.0,
                        alpha=0.7, label=f"{c.name} (start values)")
            r = np.log(c.measured[c.fitted_mask]) - np.log(c.model[c.fitted_mask])
            axr.plot(th[c.fitted_mask], 100 * r, "o", ms=3.5, color=col)
        axr.axhline(0.0, color="k", lw=0.8)
        ax.set_ylabel("diameter ratio (fitted quantity)")
        axr.set_ylabel("ln(data/model) (%)")
        axr.set_xlabel("time (h)")
        txt = ", ".join(f"{k.split('.')[-1]} = {self.values[k]:.4g}" for k in self.keys)
        ax.set_title(f"gelswell fit ({self.estimator}, {self.solver}): {txt}", fontsize=9)
        ax.legend(fontsize=7, ncol=2)
        ax.grid(alpha=0.3)
        axr.grid(alpha=0.3)
        fig.tight_layout()
        from gelswell.results.outdir import write_atomic
        try:
            suffix = Path(path).suffix.lstrip(".") or "png"
            write_atomic(path, lambda fh: fig.savefig(fh, format=suffix, dpi=130), mode="wb")
        finally:
            plt.close(fig)
        return Path(path)


def _safe(name: str) -> str:
    """``name`` as a file name."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name) or "curve"

