"""``gelswell.read_fields``: the fields a run wrote into ``fields.xdmf`` (every field at every
output time; :mod:`gelswell.results.xdmf`), read back by meshio as named arrays."""
from __future__ import annotations

import io
from contextlib import redirect_stdout
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gelswell.errors import OutputError


@dataclass
class Fields:
    """The mesh and the fields of a run's ``fields.xdmf``.

    ``points`` (n, gdim) are the reference (dry) coordinates in units of ``geometry.a`` (1-D:
    the dry coordinate), ``cells`` meshio's cell blocks, ``time_h`` the output times (hours),
    and ``data[name]`` the values of each field at every output time, shaped (times, points)
    for a scalar and (times, points, components) for a vector (the README lists the names)."""

    points: np.ndarray
    cells: list
    time_h: np.ndarray
    data: dict

    @property
    def names(self) -> list:
        return sorted(self.data)

    def at(self, name: str, time_h: float | None = None) -> np.ndarray:
        """The field ``name`` at the output time nearest ``time_h`` (default: the last)."""
        if name not in self.data:
            raise OutputError(f"no field {name!r} in these fields: they are "
                              + ", ".join(self.names) + ".")
        k = -1 if time_h is None else int(np.argmin(np.abs(self.time_h - time_h)))
        return self.data[name][k]


def read_fields(out_dir) -> Fields:
    """Read ``out_dir/fields.xdmf`` (and its ``fields.h5``) written by a run."""
    if not isinstance(out_dir, (str, Path)) or not str(out_dir).strip():
        raise OutputError(f"read_fields takes the folder of a run, not "
                          f"{type(out_dir).__name__} {out_dir!r:.60}.")
    path = Path(out_dir) / "fields.xdmf"
    if not path.is_file():
        raise OutputError(f"{str(out_dir)!r} holds no fields.xdmf: the run was made with "
                          "--no-fields, or written by SwellingResult.save (a run writes its "
                          "fields into the out_dir it is given), or this is not a run's "
                          "folder.")
    import xml.etree.ElementTree as ET

    import meshio

    from gelswell.results.xdmf import temporal_collections
    try:
        if temporal_collections(path) > 1:
            raise OutputError(f"{path} holds one time series per field (the layout of a run "
                              "that stopped before its end rewrote it): a reader would see "
                              "one field only; ParaView opens it.")
        with redirect_stdout(io.StringIO()), meshio.xdmf.TimeSeriesReader(str(path)) as rd:
            points, cells = rd.read_points_cells()
            times, steps = [], []
            for k in range(rd.num_steps):
                t, point_data, _ = rd.read_data(k)
                times.append(float(t))
                steps.append({n: np.asarray(v) for n, v in point_data.items()})
    except (OSError, KeyError, ValueError, IndexError, AttributeError, ET.ParseError) as exc:
        raise OutputError(f"{path} cannot be read ({type(exc).__name__}: {exc}); a run "
                          "stopped while writing it leaves it incomplete.") from exc
    names = sorted(set().union(*steps)) if steps else []
    data = {}
    for n in names:
        if all(n in s for s in steps):
            a = np.stack([s[n] for s in steps])
            data[n] = a[..., 0] if a.ndim == 3 and a.shape[-1] == 1 else a
    return Fields(points=np.asarray(points), cells=list(cells), time_h=np.asarray(times),
                  data=data)

