"""The per-case cache of a sweep: one small JSON file per finished case, checked on every read.

See :mod:`mhrtrajopt.sweep.engine` for the engine that uses it.

Layout: ``<cache>/<first two hex digits of the key>/<key>.json``, each file
written atomically (a temporary ``.<key>.<random>.tmp`` beside it, then a
rename). An entry holds the key, the kind's name, the package version, the
case inputs, its outputs, status and reason, and a SHA-256 ``digest`` of all
of these. On reading, an entry that cannot be parsed, misses a field, has a
field of the wrong type, belongs to another case or whose digest does not
match its content (a truncated or hand-edited file) is treated as missing:
the case is recomputed and its file rewritten.
"""

from __future__ import annotations

import hashlib
import json
import re
import time
from pathlib import Path
from typing import Any, Mapping

from mhrtrajopt.sweep.records import CaseStatus
from mhrtrajopt.io import atomic_write_json, to_jsonable

__all__ = ["CacheWarning", "CACHE_TEMP_AGE", "canonical_json", "entry_path", "entry_digest", "write_entry",
           "read_entry", "remove_stale_temporaries"]

#: A temporary cache file older than this is left over from a killed run and is removed [s]
#: (a live write takes milliseconds; the margin keeps a second sweep sharing the folder safe).
CACHE_TEMP_AGE = 120.0

_FIELDS: Mapping[str, type] = {"key": str, "kind": str, "version": str, "inputs": dict, "outputs": dict,
                               "status": str, "reason": str}
_SHARD = re.compile(r"[0-9a-f]{2}")
#: The temporary files :func:`mhrtrajopt.io.atomic_write_json` makes for an entry (mkstemp's names).
_TEMP = re.compile(r"\.[0-9a-f]{64}\.[A-Za-z0-9_]+\.tmp")


class CacheWarning(UserWarning):
    """A cache entry that failed its checks (recomputed and rewritten), or a cache left untidy."""


def canonical_json(obj: Any) -> str:
    """Compact JSON with sorted keys: the text hashed for keys and digests.

    Parameters
    ----------
    obj : Any
        The value (converted by :func:`mhrtrajopt.io.to_jsonable`; NaN is refused).

    Returns
    -------
    str
    """
    return json.dumps(to_jsonable(obj), sort_keys=True, separators=(",", ":"), allow_nan=False)


def entry_path(cache_dir: Path, key: str) -> Path:
    """The file of one case.

    Parameters
    ----------
    cache_dir : Path
        The cache folder.
    key : str
        The case's key (a hex digest; its first two digits name the subfolder).

    Returns
    -------
    Path
        ``<cache_dir>/<key[:2]>/<key>.json``.
    """
    return Path(cache_dir) / key[:2] / f"{key}.json"


def entry_digest(entry: Mapping[str, Any]) -> str:
    """SHA-256 hex digest of an entry's fields (all but ``digest``).

    Parameters
    ----------
    entry : mapping of str to Any
        The entry (missing fields count as None).

    Returns
    -------
    str
    """
    return hashlib.sha256(canonical_json({k: entry.get(k) for k in _FIELDS}).encode("utf-8")).hexdigest()


def write_entry(cache_dir: Path, key: str, kind: str, version: str, inputs: Mapping[str, Any],
                outputs: Mapping[str, Any], status: CaseStatus, reason: str) -> Path:
    """Write (or replace) the entry of one case atomically.

    Parameters
    ----------
    cache_dir : Path
        The cache folder.
    key : str
        The case's key (a hex digest; its first two digits name the subfolder).
    kind : str
        The sweep kind's name.
    version : str
        The package version that computed the case.
    inputs : mapping of str to Any
        The case's inputs.
    outputs : mapping of str to Any
        Its outputs.
    status : CaseStatus
        Its status (or the status's value).
    reason : str
        Why it failed (empty when it succeeded).

    Returns
    -------
    Path
        The entry's file.
    """
    entry = {"key": key, "kind": kind, "version": version, "inputs": to_jsonable(dict(inputs)),
             "outputs": to_jsonable(dict(outputs)), "status": CaseStatus(status).value, "reason": str(reason)}
    entry["digest"] = entry_digest(entry)
    return atomic_write_json(entry_path(cache_dir, key), entry)


def read_entry(cache_dir: Path, key: str, kind: str, version: str,
               inputs: Mapping[str, Any]) -> tuple[dict[str, Any] | None, str]:
    """The checked entry of one case.

    Parameters
    ----------
    cache_dir : Path
        The cache folder.
    key : str
        The case's key (a hex digest; its first two digits name the subfolder).
    kind : str
        The sweep kind's name the entry must hold.
    version : str
        The package version the entry must hold.
    inputs : mapping of str to Any
        The case inputs the entry must hold.

    Returns
    -------
    (dict or None, str)
        The entry and ``""`` when it is valid; ``(None, "")`` when there is
        no file; ``(None, problem)`` when the file fails a check (the problem
        says which).
    """
    path = entry_path(cache_dir, key)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return None, ""
    except (OSError, UnicodeDecodeError) as err:
        return None, f"cannot be read ({err})"
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        return None, "is not complete JSON (truncated?)"
    if not isinstance(data, dict):
        return None, "is not a JSON object"
    for name, kind_of in _FIELDS.items():
        if not isinstance(data.get(name), kind_of):
            return None, f"has no valid {name!r} field"
    if "digest" not in data:
        return None, "has no digest (written by an older mhrtrajopt)"
    if data["digest"] != entry_digest(data):
        return None, "does not match its digest (edited or damaged)"
    if data["key"] != key or data["kind"] != kind or data["version"] != version \
            or canonical_json(data["inputs"]) != canonical_json(inputs):
        return None, "belongs to another case"
    if data["status"] not in {s.value for s in CaseStatus}:
        return None, f"has an unknown status {data['status']!r}"
    return data, ""


def remove_stale_temporaries(cache_dir: Path, max_age: float = CACHE_TEMP_AGE) -> list[Path]:
    """Remove the temporary entry files a killed run left in the cache folder; return them.

    Only files named as this module's own temporaries (``.<64 hex>.<x>.tmp`` in
    a ``<2 hex>`` subfolder) and older than ``max_age`` [s] are removed;
    anything else in the folder is left alone.

    Parameters
    ----------
    cache_dir : Path
        The cache folder (nothing happens when it does not exist).
    max_age : float, optional
        Age above which a temporary file is removed [s].

    Returns
    -------
    list of Path
        The files removed.
    """
    removed: list[Path] = []
    cache_dir = Path(cache_dir)
    if not cache_dir.is_dir():
        return removed
    now = time.time()
    for shard in cache_dir.iterdir():
        if not (_SHARD.fullmatch(shard.name) and shard.is_dir()):
            continue
        for path in shard.iterdir():
            if not _TEMP.fullmatch(path.name):
                continue
            try:
                if path.is_file() and now - path.stat().st_mtime > max_age:
                    path.unlink()
                    removed.append(path)
            except FileNotFoundError:  # another run finished or removed it meanwhile
                continue
    return removed
