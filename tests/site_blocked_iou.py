#!/usr/bin/env python3
"""Check sitefleet's obstacle mask against an independent one computed from IfcOpenShell geometry.

usage: site_blocked_iou.py SITE.ifc OUT_DIR/grid.json [--min-iou 0.95] [--samples 8]

For the products that `sitefleet import` mapped to the role `obstacle` (grid.json `mapping`), this script
meshes the same elements with IfcOpenShell (world coordinates, metres), projects their triangles to XY and
estimates each cell's covered share by supersampling (samples x samples points per cell, point-in-triangle
tests: an independent method from sitefleet's exact polygon clipping). A cell is blocked when the share
reaches grid.json's `obstacle_cover`. Cells sitefleet marks outside the site or without terrain are left
out of both masks. Prints the intersection over union and exits 1 when it is below --min-iou.

Run with the bimcheck venv: `bash ../shared/tools/bimcheck/setup.sh` then
`~/.cache/bimcheck-venv/bin/python tests/site_blocked_iou.py FILE.ifc out/grid.json`.
"""
import argparse
import json
import multiprocessing
import sys

import ifcopenshell
import ifcopenshell.geom
import numpy as np


def sample_mask(grid, triangles, samples):
    """Boolean sample raster (height*samples, width*samples) of points covered by any triangle."""
    w, h, s = grid["width"], grid["height"], grid["cell_size"]
    ox, oy = grid["origin"]
    step = s / samples
    mask = np.zeros((h * samples, w * samples), dtype=bool)
    for tri in triangles:
        (ax, ay), (bx, by), (cx, cy) = tri
        det = (by - cy) * (ax - cx) + (cx - bx) * (ay - cy)
        if abs(det) < 1e-12:
            continue
        x0, x1 = min(ax, bx, cx), max(ax, bx, cx)
        y0, y1 = min(ay, by, cy), max(ay, by, cy)
        i0 = max(int(np.floor((x0 - ox) / step - 0.5)), 0)
        i1 = min(int(np.ceil((x1 - ox) / step - 0.5)), w * samples - 1)
        j0 = max(int(np.floor((y0 - oy) / step - 0.5)), 0)
        j1 = min(int(np.ceil((y1 - oy) / step - 0.5)), h * samples - 1)
        if i1 < i0 or j1 < j0:
            continue
        xs = ox + (np.arange(i0, i1 + 1) + 0.5) * step
        ys = oy + (np.arange(j0, j1 + 1) + 0.5) * step
        px, py = np.meshgrid(xs, ys)
        l1 = ((by - cy) * (px - cx) + (cx - bx) * (py - cy)) / det
        l2 = ((cy - ay) * (px - cx) + (ax - cx) * (py - cy)) / det
        inside = (l1 >= 0) & (l2 >= 0) & (1 - l1 - l2 >= 0)
        mask[j0 : j1 + 1, i0 : i1 + 1] |= inside
    return mask


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ifc")
    ap.add_argument("grid_json")
    ap.add_argument("--min-iou", type=float, default=0.95)
    ap.add_argument("--samples", type=int, default=8)
    args = ap.parse_args()

    with open(args.grid_json, encoding="utf-8") as f:
        grid = json.load(f)
    if grid.get("version") != 1:
        sys.exit(f"{args.grid_json}: unsupported grid.json version {grid.get('version')}")
    wanted = {m["global_id"] for m in grid["mapping"] if m["role"] == "obstacle"}

    model = ifcopenshell.open(args.ifc)
    elements = [e for e in model.by_type("IfcProduct") if e.GlobalId in wanted]
    triangles = []
    if elements:
        settings = ifcopenshell.geom.settings()
        settings.set("use-world-coords", True)
        it = ifcopenshell.geom.iterator(settings, model, multiprocessing.cpu_count(), include=elements)
        if it.initialize():
            while True:
                g = it.get().geometry
                v = np.array(g.verts, dtype=float).reshape(-1, 3)
                for a, b, c in np.array(g.faces, dtype=int).reshape(-1, 3):
                    triangles.append((v[a, :2], v[b, :2], v[c, :2]))
                if not it.next():
                    break

    s = args.samples
    w, h = grid["width"], grid["height"]
    share = sample_mask(grid, triangles, s).reshape(h, s, w, s).mean(axis=(1, 3))
    theirs = share >= grid["obstacle_cover"] - 1e-9
    reasons = grid["layers"]["blocked_reason"]
    ours = np.array([[r == "obstacle" for r in row] for row in reasons])
    known = np.array([[r not in ("outside_site", "no_terrain") for r in row] for row in reasons])
    theirs &= known
    ours &= known
    union = int((theirs | ours).sum())
    inter = int((theirs & ours).sum())
    iou = 1.0 if union == 0 else inter / union
    print(
        f"{args.ifc}: {len(elements)} obstacle elements, {len(triangles)} triangles; "
        f"sitefleet {int(ours.sum())} cells, ifcopenshell {int(theirs.sum())} cells, "
        f"intersection {inter}, union {union}, IoU {iou:.3f}"
    )
    if iou < args.min_iou:
        sys.exit(1)


if __name__ == "__main__":
    main()
