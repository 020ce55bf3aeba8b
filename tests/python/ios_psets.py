#!/usr/bin/env python3
"""ios_psets.py - the property sets IfcOpenShell reads on chosen elements.

usage: ios_psets.py FILE.ifc GLOBALID...

Prints one JSON object on stdout: {GlobalId: {pset name: {property: value}}} as
ifcopenshell.util.element.get_psets returns them (values in the file's own units; the "id" entries
IfcOpenShell adds are dropped). Exit status: 0 printed, 1 the file could not be opened, 2 a GlobalId
that is not in the file.
"""
import json
import sys

import ifcopenshell.util.element

from ios_common import opened_model


def main(argv):
    if len(argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    path, global_ids = argv[0], argv[1:]
    out = {}
    with opened_model(path) as (model, _renamed_from):
        for global_id in global_ids:
            try:
                element = model.by_guid(global_id)
            except RuntimeError:
                print(f"ios_psets: {path}: no element {global_id}", file=sys.stderr)
                return 2
            psets = ifcopenshell.util.element.get_psets(element)
            out[global_id] = {
                name: {k: v for k, v in props.items() if k != "id"} for name, props in psets.items()
            }
    json.dump(out, sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
