"""Parameter sweeps (``gelswell sweep``): one preset for every value of one parameter.

    from gelswell.model.presets import preset
    from gelswell.studies import sweep
    s = sweep.run_sweep(preset("membrane-2.24MPa"), "membrane.G_m", [1e6, 2e6, 5e6],
                        solver="fem", out="results/gm", jobs=2)
    s.rows[0]["final_stretch"], s.rows[0]["time_to_95pct_h"]

What a sweep writes into ``OUT``: ``sweep.csv`` (one row per case, byte-identical however
the cases ran), ``cases/<hash>/`` (each case's outputs: the cache a restarted sweep reuses),
``sweep.json`` (timings) and the plots ``sweep_kinetics`` and ``sweep_final``.  A case that
fails is a row with ``status = failed``; bad input stops the sweep before anything runs
(:class:`ParameterError`).  Cases run in ``jobs`` processes or split across MPI ranks.

The modules: :mod:`~gelswell.studies.sweep.values` (the swept values, the csv columns),
:mod:`~gelswell.studies.sweep.cases` (plan, cache, one case), :mod:`~gelswell.studies.sweep.pool`
(processes and ranks), :mod:`~gelswell.studies.sweep.result` (SweepResult, sweep.csv,
sweep.json), :mod:`~gelswell.studies.sweep.plots`, :mod:`~gelswell.studies.sweep.run`
(:func:`run_sweep`).  The paper's Fig. 7 is built on them in :mod:`gelswell.studies.paper.fig7`.
"""
from gelswell.studies.sweep.cases import DEFAULT_HOURS, SOLVERS, case_digest
from gelswell.studies.sweep.plots import plot_sweep
from gelswell.studies.sweep.result import SweepResult, csv_text, read_csv, write_csv
from gelswell.studies.sweep.run import run_sweep
from gelswell.studies.sweep.values import csv_columns, parse_values

__all__ = ["DEFAULT_HOURS", "SOLVERS", "SweepResult", "case_digest", "csv_columns", "csv_text",
           "parse_values", "plot_sweep", "read_csv", "run_sweep", "write_csv"]
