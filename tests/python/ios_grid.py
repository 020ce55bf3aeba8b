#!/usr/bin/env python3
"""ios_grid.py - an independent blocked-cell mask from IfcOpenShell geometry.

usage: ios_grid.py FILE.ifc --origin X Y --cell-size C --width W --height H [--share 0.5]
                   (--ids GLOBALID... | --ids-file F)

The listed elements are triangulated by IfcOpenShell in world coordinates (metres); the XY projections
of all their triangles are united (shapely), and cell (i, j), spanning [X + i*C, X + (i+1)*C] x
[Y + j*C, Y + (j+1)*C], is blocked when that union covers at least `share` of the cell's area.

Prints one JSON object on stdout:
  {"width": W, "height": H, "blocked": [[0/1 x W] x H], "n_elements": elements that gave triangles,
   "no_geometry": [GlobalIds that gave none], ["schema_renamed_from": name]}
where row j of "blocked" is y index j. Exit status: 0 ok, 1 the file could not be opened,
2 usage (including a GlobalId that is not an IfcProduct of the file).
"""
import argparse
import contextlib
import json
import sys

import numpy as np
import shapely

from ios_common import iterate_shapes, native_stdout_silenced, opened_model, world_settings

# Triangles whose projection is smaller than this (m^2) are walls seen edge-on: they add no area
# and only slow the union down.
MIN_TRIANGLE_AREA = 1e-12


def projected_triangles(shape):
    """The XY projections of one element's triangles as an (n, 3, 2) array, degenerate ones dropped."""
    verts = np.asarray(shape.geometry.verts, dtype=float).reshape(-1, 3)
    faces = np.asarray(shape.geometry.faces, dtype=np.int64).reshape(-1, 3)
    tri = verts[faces][:, :, :2]
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    doubled = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    return tri[np.abs(doubled) > 2 * MIN_TRIANGLE_AREA]


def blocked_mask(footprint, origin, cell, width, height, share):
    """0/1 rows (row j = y index j): cells whose area is covered by `footprint` to at least `share`."""
    i, j = np.meshgrid(np.arange(width), np.arange(height))
    x0, y0 = origin[0] + i.ravel() * cell, origin[1] + j.ravel() * cell
    cells = shapely.box(x0, y0, x0 + cell, y0 + cell)
    shapely.prepare(footprint)
    blocked = shapely.covers(footprint, cells)
    # Only cells that the footprint's boundary crosses need an exact intersection area.
    partial = shapely.intersects(footprint, cells) & ~blocked
    if partial.any():
        covered = shapely.area(shapely.intersection(footprint, cells[partial]))
        # A relative tolerance so that a cell covered exactly to `share` counts as blocked.
        blocked[partial] = covered >= share * cell * cell * (1 - 1e-9)
    return blocked.reshape(height, width).astype(int).tolist()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("ifc", metavar="FILE.ifc")
    ap.add_argument("--origin", type=float, nargs=2, metavar=("X", "Y"), required=True)
    ap.add_argument("--cell-size", type=float, required=True, metavar="C")
    ap.add_argument("--width", type=int, required=True, metavar="W")
    ap.add_argument("--height", type=int, required=True, metavar="H")
    ap.add_argument("--share", type=float, default=0.5,
                    help="covered share of a cell's area that blocks it (default 0.5)")
    ids = ap.add_mutually_exclusive_group(required=True)
    ids.add_argument("--ids", nargs="+", metavar="GLOBALID")
    ids.add_argument("--ids-file", metavar="F", help="GlobalIds, one per line")
    a = ap.parse_args(argv)
    if a.cell_size <= 0 or a.width < 1 or a.height < 1 or not 0 < a.share <= 1:
        ap.error("need --cell-size > 0, --width >= 1, --height >= 1 and 0 < --share <= 1")
    if a.ids_file:
        with open(a.ids_file, encoding="utf-8") as fh:
            global_ids = [line.strip() for line in fh if line.strip()]
    else:
        global_ids = a.ids

    with contextlib.ExitStack() as stack:
        try:
            model, renamed_from = stack.enter_context(opened_model(a.ifc))
        except Exception as exc:
            print(f"ios_grid: cannot open {a.ifc}: {type(exc).__name__}: {exc}", file=sys.stderr)
            return 1
        products = []
        for gid in global_ids:
            try:
                product = model.by_guid(gid)
            except RuntimeError:
                product = None
            if product is None or not product.is_a("IfcProduct"):
                print(f"ios_grid: {a.ifc}: GlobalId {gid!r} is not an IfcProduct of this file",
                      file=sys.stderr)
                return 2
            products.append(product)
        pieces, produced = [], set()
        with native_stdout_silenced():
            for shape in iterate_shapes(world_settings(), model, 1, include=products):
                tri = projected_triangles(shape)
                if len(tri):
                    pieces.append(shapely.polygons(tri))
                    produced.add(shape.id)
        polygons = np.concatenate(pieces) if pieces else np.empty(0, dtype=object)
        footprint = shapely.union_all(polygons)
        result = {
            "width": a.width,
            "height": a.height,
            "blocked": blocked_mask(footprint, a.origin, a.cell_size, a.width, a.height, a.share),
            "n_elements": len(produced),
            "no_geometry": sorted(p.GlobalId for p in products if p.id() not in produced),
        }
        if renamed_from:
            result["schema_renamed_from"] = renamed_from
    json.dump(result, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
