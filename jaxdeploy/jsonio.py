"""Strict JSON for every layer: output that never contains NaN or inf (non-finite values become
``null``), input that refuses the ``NaN``/``Infinity`` literals Python's ``json`` accepts by
default, and atomic writes (a temporary file in the target folder, ``fsync``, ``os.replace``),
so a file is either the old one or the new one, never half written."""

from __future__ import annotations

import contextlib
import json
import math
import os
import pathlib
from typing import Any

__all__ = ["to_jsonable", "SCHEMA_VERSION", "schema_id", "with_schema", "dump_json", "loads_strict", "read_json",
           "load_json_file", "atomic_path", "write_atomic"]

import numpy as np


def to_jsonable(obj: Any) -> Any:
    """Convert arrays/scalars to plain Python; non-finite floats become ``None`` (JSON null)."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if hasattr(obj, "shape") and hasattr(obj, "dtype"):
        arr = np.asarray(obj)
        return to_jsonable(arr.tolist()) if arr.ndim else to_jsonable(arr.item())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        return value if math.isfinite(value) else None
    return obj


#: Version of every schema the command line writes (``"jaxdeploy.<name>/<SCHEMA_VERSION>"``);
#: raised when a document's keys change meaning or go away (new keys do not raise it).
SCHEMA_VERSION = 1


def schema_id(name: str, version: int = SCHEMA_VERSION) -> str:
    """The schema string of document ``name``: ``"jaxdeploy.<name>/<version>"``."""
    if not isinstance(name, str) or not name or "/" in name:
        raise ValueError(f"schema name must be a non-empty string without '/', got {name!r}")
    return f"jaxdeploy.{name}/{int(version)}"


def with_schema(name: str, obj: Any, version: int = SCHEMA_VERSION) -> dict:
    """``obj`` stamped with its schema: a dict gets ``"schema"`` as its first key (its other keys
    kept, in order); a list becomes ``{"schema": ..., "rows": obj}``. The one helper for the
    stamp: every JSON document the command line prints or writes goes through it."""
    stamp = {"schema": schema_id(name, version)}
    if isinstance(obj, dict):
        return {**stamp, **{k: v for k, v in obj.items() if k != "schema"}}
    if isinstance(obj, (list, tuple)):
        return {**stamp, "rows": list(obj)}
    raise ValueError(f"a schema-stamped document is a dict or a list, got {type(obj).__name__}")


def dump_json(obj: Any) -> str:
    """Serialise with :func:`to_jsonable`, strict JSON (``allow_nan=False``)."""
    return json.dumps(to_jsonable(obj), indent=2, allow_nan=False)


def _refuse_constant(name):
    raise ValueError(f"non-finite literal {name} is not allowed in strict JSON (numbers must be finite; "
                     "use null for a missing value)")


class _DuplicateKeys(dict):
    """An object of the document that repeated a key (``duplicates``: the repeated keys)."""

    duplicates: tuple = ()


def _pairs(pairs, found):
    d = dict(pairs)
    if len(d) == len(pairs):
        return d
    seen, dup = set(), []
    for k, _ in pairs:
        if k in seen and k not in dup:
            dup.append(k)
        seen.add(k)
    out = _DuplicateKeys(d)
    out.duplicates = tuple(dup)
    found.append(out)
    return out


def _find_duplicate(node, where):
    """``(key, where)`` of the first repeated key in document order below ``node``."""
    if isinstance(node, _DuplicateKeys):
        return node.duplicates[0], where
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for k, v in items:
        if isinstance(v, (dict, list)):
            sub = f"{where}[{k}]" if isinstance(k, int) else (f"{where}.{k}" if where else str(k))
            hit = _find_duplicate(v, sub)
            if hit is not None:
                return hit
    return None


def loads_strict(text: str, what: str = "JSON") -> Any:
    """Parse ``text``, the one strict JSON reader of every input (scenes, specs, checkpoint
    metadata; files through :func:`read_json`): malformed JSON, ``NaN``/``Infinity``/
    ``-Infinity`` literals and an object that repeats a key (Python's ``json`` silently keeps
    the last one) raise ``ValueError`` naming ``what`` (e.g. the file), and for a repeated key
    the key and the object holding it (``objectives[0].target``)."""
    found: list = []
    try:
        doc = json.loads(text, parse_constant=_refuse_constant, object_pairs_hook=lambda p: _pairs(p, found))
    except ValueError as err:  # JSONDecodeError, or a refused NaN/Infinity literal
        raise ValueError(f"{what} is not valid JSON: {err}") from err
    if found:
        key, where = _find_duplicate(doc, "")
        raise ValueError(f"{what} repeats the key {key!r} in {'the object at ' + where if where else 'its top-level object'}"
                         " (each key may appear once per object)")
    return doc


def read_json(path, what: str = "file", *, label: str | None = None) -> Any:
    """Read and strictly parse the JSON file ``path`` (:func:`loads_strict`: no NaN literals, no
    repeated keys); a missing file, a folder or an unreadable file raises ``ValueError`` naming
    ``what`` and the path (``scene 'x/' is a folder (a directory), expected a JSON file``);
    ``label`` replaces ``"<what> '<path>'"`` in the messages (e.g. the spec field naming the file)."""
    label = f"{what} {str(path)!r}" if label is None else label
    if not os.path.exists(path):
        raise ValueError(f"{label} does not exist")
    if os.path.isdir(path):
        raise ValueError(f"{label} is a folder (a directory), expected a JSON file")
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except (OSError, UnicodeDecodeError) as err:
        raise ValueError(f"{label} cannot be read: {getattr(err, 'strerror', None) or err}") from err
    return loads_strict(text, label)


#: Former name of :func:`read_json` (same function).
load_json_file = read_json


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _remove_stale_temporaries(path: pathlib.Path) -> None:
    """Delete the temporary files a killed writer of ``path`` left behind (not a live one's)."""
    for tmp in path.parent.glob(f".{path.name}.*.tmp"):
        pid = tmp.name[len(path.name) + 2: -len(".tmp")]
        if pid.isdigit() and int(pid) != os.getpid() and not _alive(int(pid)):
            tmp.unlink(missing_ok=True)


def _fsync(path: pathlib.Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path in the folder of ``path`` (parents created); when the block ends
    without an error, the file written there is ``fsync``-ed and renamed onto ``path``
    (``os.replace``, atomic on one file system); on an error it is removed and ``path`` is left
    as it was. For writers that want a file name (``Figure.savefig``); text and bytes go
    through :func:`write_atomic`. Temporaries left by a killed writer are removed first. A
    target that cannot be written (a folder in the way, a read-only folder) is a
    ``ValueError`` naming the path, before anything is written."""
    path = pathlib.Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ValueError(f"cannot write {str(path)!r}: folder {str(path.parent)!r} cannot be made "
                         f"({err.strerror or err})") from err
    if path.is_dir():
        raise ValueError(f"cannot write {str(path)!r}: it is a folder")
    if not os.access(path.parent, os.W_OK | os.X_OK):
        raise ValueError(f"cannot write {str(path)!r}: folder {str(path.parent)!r} is not writable")
    _remove_stale_temporaries(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        yield tmp
        _fsync(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_atomic(path, data: str | bytes) -> pathlib.Path:
    """Write ``data`` to ``path`` atomically (parents created; see :func:`atomic_path`);
    returns the path. Temporary files left by a writer that was killed are removed on the next
    write."""
    path = pathlib.Path(path)
    mode = "wb" if isinstance(data, bytes) else "w"
    with atomic_path(path) as tmp:
        with open(tmp, mode) as fh:
            fh.write(data)
    return path
