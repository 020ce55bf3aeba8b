#!/usr/bin/env python3
"""ios_bboxes.py - IfcOpenShell's world bounding box of every IfcProduct that has a body.

usage: ios_bboxes.py FILE.ifc [--threads N] [--timeout S]

Prints one JSON object on stdout:
  {"file": path as given, "schema": schema IfcOpenShell opened, ["schema_renamed_from": name,]
   "seconds": wall time of open + iterate, "cpu_seconds": CPU time of the same (absent if timed
              out; on a loaded machine the fairer figure),
   "n_products": products with a body = len(elements) + len(failed) (if timed out: a lower
                 bound, the larger of the products with a body representation and len(elements)),
   "timed_out": bool,
   "elements": [{"id", "global_id", "class", "min": [x, y, z], "max": [x, y, z]}],   (metres, world)
   "failed": [{"id", "global_id", "class", "error"}]}
Elements are sorted by id. "failed" lists products with a body representation for which the
iterator produced nothing, with IfcOpenShell's error for that product alone.

The work runs in a child process so that a timeout (default 300 s) can stop geometry code that never
returns to Python: the parent then prints what had arrived with "timed_out": true.
Exit status: 0 result printed (complete or timed out), 1 the file could not be opened, 2 usage.
"""
import argparse
import json
import multiprocessing
import sys
import time

from ios_common import ifcopenshell, iterate_shapes, native_stdout_silenced, opened_model, world_settings

# Shape representations that describe something other than the product's 3D body.
NON_BODY_IDENTIFIERS = {"axis", "footprint", "annotation", "plan", "profile", "cog",
                        "clearance", "lighting", "survey", "box"}
NON_BODY_TYPES = {"curve", "curve2d", "curve3d", "annotation2d", "geometriccurveset", "point",
                  "pointcloud", "geometricset", "boundingbox", "edge", "vertex"}


def has_body(product):
    """True when the product has a shape representation that can describe a 3D body."""
    shape = product.Representation
    if shape is None or not hasattr(shape, "Representations"):
        return False
    for rep in shape.Representations or []:
        ident = (rep.RepresentationIdentifier or "").lower()
        kind = (rep.RepresentationType or "").lower()
        if ident not in NON_BODY_IDENTIFIERS and kind not in NON_BODY_TYPES:
            return True
    return False


def element_record(shape, model):
    verts = shape.geometry.verts
    xs, ys, zs = verts[0::3], verts[1::3], verts[2::3]
    product = model.by_id(shape.id)
    return {
        "id": shape.id,
        "global_id": shape.guid,
        "class": product.is_a(),
        "min": [min(xs), min(ys), min(zs)],
        "max": [max(xs), max(ys), max(zs)],
    }


def failure_record(settings, product):
    try:
        shape = ifcopenshell.geom.create_shape(settings, product)
        error = "the iterator skipped it" if shape is not None and shape.geometry.verts else \
            "no vertices"
    except Exception as exc:  # IfcOpenShell raises RuntimeError, sometimes others
        error = f"{type(exc).__name__}: {exc}".strip()
    return {"id": product.id(), "global_id": getattr(product, "GlobalId", None),
            "class": product.is_a(), "error": error}


def work(path, threads, conn):
    """Child process: stream (kind, payload) messages to the parent, ending with 'done' or 'error'."""
    try:
        with native_stdout_silenced():
            stream(path, threads, conn)
        conn.send(("done", None))
    except Exception as exc:
        conn.send(("error", f"{type(exc).__name__}: {exc}"))
    finally:
        conn.close()


def stream(path, threads, conn):
    """Open, iterate and retry the failures, sending each piece of the result as it is known."""
    started, started_cpu = time.perf_counter(), time.process_time()
    with opened_model(path) as (model, renamed_from):
        opened, opened_cpu = time.perf_counter() - started, time.process_time() - started_cpu
        candidates = [p for p in model.by_type("IfcProduct") if has_body(p)]
        conn.send(("header", {"schema": model.schema_identifier,
                              "schema_renamed_from": renamed_from,
                              "n_products": len(candidates)}))
        settings = world_settings()
        began, began_cpu = time.perf_counter(), time.process_time()
        seen = set()
        for shape in iterate_shapes(settings, model, threads):
            if shape.geometry.verts:
                # One message per element, so that a timeout loses none that were done.
                conn.send(("element", element_record(shape, model)))
                seen.add(shape.id)
        conn.send(("iterated", (opened + time.perf_counter() - began,
                                opened_cpu + time.process_time() - began_cpu)))
        missing = [p for p in candidates if p.id() not in seen]
        # The iterator also meshes products whose only 3D representation has_body() does not
        # count (e.g. a 'Reference' face of a structural member), so count those as well.
        conn.send(("n_products", len(seen) + len(missing)))
        for product in missing:
            conn.send(("failed", failure_record(settings, product)))


def run(path, threads, timeout):
    """Parent: collect the child's stream until done, error or timeout; return (result, exit code)."""
    result = {"file": path, "schema": None, "seconds": None, "n_products": 0, "timed_out": False,
              "elements": [], "failed": []}
    ctx = multiprocessing.get_context("fork")
    receiver, sender = ctx.Pipe(duplex=False)
    child = ctx.Process(target=work, args=(path, threads, sender), daemon=True)
    started = time.perf_counter()
    child.start()
    sender.close()
    code = 0
    while True:
        remaining = timeout - (time.perf_counter() - started)
        if remaining <= 0 or not receiver.poll(remaining):
            result["timed_out"] = True
            if result["seconds"] is None:
                result["seconds"] = time.perf_counter() - started
            break
        try:
            kind, payload = receiver.recv()
        except EOFError:  # the child died without saying why (e.g. a crash in geometry code)
            print(f"ios_bboxes: geometry process for {path} exited with code {child.exitcode}",
                  file=sys.stderr)
            code = 1
            break
        if kind == "header":
            result.update({k: v for k, v in payload.items() if v is not None})
        elif kind == "element":
            result["elements"].append(payload)
        elif kind == "iterated":
            result["seconds"], result["cpu_seconds"] = payload
        elif kind == "n_products":
            result["n_products"] = payload
        elif kind == "failed":
            result["failed"].append(payload)
        elif kind == "error":
            print(f"ios_bboxes: {path}: {payload}", file=sys.stderr)
            code = 1
            break
        else:  # done
            break
    if result["timed_out"]:
        # The count made before iterating misses products that has_body() does not recognise.
        result["n_products"] = max(result["n_products"], len(result["elements"]))
    if child.is_alive():
        child.terminate()
    child.join(5)
    result["elements"].sort(key=lambda e: e["id"])
    result["failed"].sort(key=lambda e: e["id"])
    return result, code


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("ifc", metavar="FILE.ifc")
    ap.add_argument("--threads", type=int, default=1,
                    help="geometry threads (default 1: a fair comparison with a single-threaded importer)")
    ap.add_argument("--timeout", type=float, default=300.0,
                    help="seconds before a partial result is printed (default 300)")
    a = ap.parse_args(argv)
    if a.threads < 1 or a.timeout <= 0:
        ap.error("--threads must be >= 1 and --timeout > 0")
    result, code = run(a.ifc, a.threads, a.timeout)
    if code == 0:
        json.dump(result, sys.stdout)
        sys.stdout.write("\n")
    return code


if __name__ == "__main__":
    sys.exit(main())
