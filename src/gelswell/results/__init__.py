"""What every solver returns (:class:`SwellingResult`), how it is built during a run
(:class:`RunRecorder`) and how it is written and read (``history.csv``, ``profiles.npz``,
``summary.json``)."""
from gelswell.results.io import jsonable, read_history_csv
from gelswell.results.recorder import RunRecorder
from gelswell.results.result import HISTORY_COLUMNS, PROFILE_FIELDS, SwellingResult

__all__ = ["HISTORY_COLUMNS", "PROFILE_FIELDS", "RunRecorder", "SwellingResult", "jsonable",
           "read_history_csv"]
