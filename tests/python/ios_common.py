"""Shared helpers for the IfcOpenShell reference scripts (ios_bboxes.py, ios_grid.py).

IfcOpenShell is the reference that sitefleet's importer is checked against, so these helpers keep
IfcOpenShell's defaults wherever they can: the geometry iterator's default element filter, its
default conversion to metres, and world coordinates.
"""
import contextlib
import os
import re
import shutil
import sys
import tempfile

try:
    import ifcopenshell
    import ifcopenshell.geom
except ImportError:  # pragma: no cover - reported to the Rust side as a setup problem
    print("ifcopenshell is not installed (see docs/testing.md)", file=sys.stderr)
    sys.exit(2)

# Pre-release IFC4X3 schema names that IfcOpenShell 0.9 refuses to open. The final schema
# IFC4X3_ADD2 reads them well enough for geometry, which is all we need from it.
PRE_RELEASE_SCHEMAS = {"IFC4X3", "IFC4X3_ADD1", "IFC4X3_RC2", "IFC4X3_RC4"}
RENAMED_SCHEMA = "IFC4X3_ADD2"

# FILE_SCHEMA(('NAME')) in the header; whitespace is allowed between every token.
FILE_SCHEMA_RE = re.compile(rb"(FILE_SCHEMA\s*\(\s*\(\s*')([^']*)(')", re.IGNORECASE)


def header_schema_span(raw):
    """Return the regex match of FILE_SCHEMA inside the HEADER section of raw bytes, or None."""
    end = raw.find(b"ENDSEC")
    if end < 0:
        return None
    return FILE_SCHEMA_RE.search(raw, 0, end)


@contextlib.contextmanager
def opened_model(path):
    """Open an IFC file with IfcOpenShell, renaming a pre-release IFC4X3 schema first.

    Yields (model, renamed_from) where renamed_from is the original schema name when the header was
    rewritten in a temporary copy, else None. The input file is never modified.
    """
    with open(path, "rb") as fh:
        raw = fh.read()
    match = header_schema_span(raw)
    declared = match.group(2).decode("ascii", "replace").upper() if match else None
    if declared not in PRE_RELEASE_SCHEMAS:
        yield ifcopenshell.open(path), None
        return
    tmpdir = tempfile.mkdtemp(prefix="sitefleet-ios-")
    try:
        copy = os.path.join(tmpdir, os.path.basename(path))
        renamed = raw[: match.start(2)] + RENAMED_SCHEMA.encode("ascii") + raw[match.end(2):]
        with open(copy, "wb") as fh:
            fh.write(renamed)
        yield ifcopenshell.open(copy), declared
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)


@contextlib.contextmanager
def native_stdout_silenced():
    """Point file descriptor 1 at /dev/null for the duration, then restore it.

    IfcOpenShell's C++ geometry code prints debug lines ("local z: ...") straight to fd 1 on some
    alignment files, which would corrupt the JSON the scripts print on stdout.
    """
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def world_settings():
    """Geometry settings for the reference: world coordinates, lengths in metres (the default)."""
    settings = ifcopenshell.geom.settings()
    settings.set("use-world-coords", True)
    return settings


def iterate_shapes(settings, model, threads, include=None):
    """Yield every triangulated element the IfcOpenShell geometry iterator produces."""
    if include is not None and not include:
        return
    iterator = ifcopenshell.geom.iterator(settings, model, threads, include=include)
    if not iterator.initialize():
        return
    while True:
        yield iterator.get()
        if not iterator.next():
            break
