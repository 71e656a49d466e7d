"""``fields.xdmf`` in the layout every reader takes: one temporal collection.

DOLFINx writes one temporal collection per function, which ParaView merges but
``meshio.xdmf.TimeSeriesReader`` does not (it keeps the last collection: one field of
five), and names the 1-D cells ``PolyLine`` (XDMF and meshio: ``Polyline``).
:func:`one_collection` rewrites the XML at the end of a run (the HDF5 data stays as it is):
the mesh grid first, then one grid per output time holding every field of that time.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from gelswell.results.outdir import write_atomic

XI = "http://www.w3.org/2001/XInclude"
#: the mesh's topology and geometry, included into every time's grid
MESH_POINTER = "xpointer(/Xdmf/Domain/Grid[@GridType='Uniform'][1]/*[self::Topology or " \
               "self::Geometry])"


def temporal_collections(path: Path) -> int:
    """The number of temporal collections in the XDMF file ``path``: 1 once
    :func:`one_collection` has rewritten it, one per field in DOLFINx's own layout."""
    domain = ET.parse(path).getroot().find("Domain")
    return 0 if domain is None else sum(1 for g in domain
                                        if g.get("CollectionType") == "Temporal")


def one_collection(path: Path) -> bool:
    """Rewrite the XDMF file ``path`` as one temporal collection; False (unchanged) if it
    is not the layout DOLFINx writes."""
    ET.register_namespace("xi", XI)
    tree = ET.parse(path)
    domain = tree.getroot().find("Domain")
    if domain is None:
        return False
    grids = list(domain)
    mesh = next((g for g in grids if g.get("GridType") == "Uniform"), None)
    series = [g for g in grids if g.get("CollectionType") == "Temporal"]
    if mesh is None or not series:
        return False
    topo = mesh.find("Topology")
    if topo is not None and topo.get("TopologyType") == "PolyLine":
        topo.set("TopologyType", "Polyline")
    times: dict[str, list] = {}
    for collection in series:
        for grid in collection:
            t = grid.find("Time")
            if t is None:
                continue
            times.setdefault(t.get("Value"), []).extend(grid.findall("Attribute"))
    merged = ET.Element("Grid", Name="fields", GridType="Collection",
                        CollectionType="Temporal")
    for value in sorted(times, key=float):
        g = ET.SubElement(merged, "Grid", Name="fields", GridType="Uniform")
        ET.SubElement(g, f"{{{XI}}}include", xpointer=MESH_POINTER)
        ET.SubElement(g, "Time", Value=value)
        g.extend(times[value])
    for collection in series:
        domain.remove(collection)
    domain.append(merged)
    ET.indent(tree, space="  ")
    write_atomic(path, lambda fh: tree.write(fh, encoding="unicode", xml_declaration=True))
    return True


__all__ = ["one_collection"]
