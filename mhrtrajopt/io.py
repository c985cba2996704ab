"""Small file-output helpers: every file is written whole or not at all."""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import enum
import io
import json
import math
import os
import shutil
import tempfile
import uuid
import tomllib
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np

from mhrtrajopt.errors import InvalidInput, OutputPathError

__all__ = ["atomic_path", "atomic_write_text", "atomic_write_bytes", "atomic_write_json", "to_jsonable",
           "atomic_savefig", "pyplot", "read_toml", "csv_text", "check_input_file", "check_output_dir",
           "check_output_file", "OutputFolder", "replace_folder", "remove_path"]


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_path(path: Path, suffix: str) -> Iterator[str]:
    """A temporary file beside ``path`` that replaces it when the block ends without error.

    Parameters
    ----------
    path : Path
        The file to write (its folder is created if missing).
    suffix : str
        The temporary file's suffix (e.g. ``".png"``, so that a writer choosing
        the format from the suffix picks the right one).

    Yields
    ------
    str
        The temporary file's path; it is renamed onto ``path`` when the block
        ends without error and removed when it raises.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, _umask_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename.

    Parameters
    ----------
    path : Path
        The file to write.
    data : bytes
        Its whole content.

    Returns
    -------
    Path
        ``path``.
    """
    with atomic_path(path, ".tmp") as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)


def atomic_write_text(path: Path, text: str) -> Path:
    """Write text (UTF-8) atomically.

    Parameters
    ----------
    path : Path
        The file to write.
    text : str
        Its whole content.

    Returns
    -------
    Path
        ``path``.
    """
    return atomic_write_bytes(path, text.encode("utf-8"))


def to_jsonable(obj: Any) -> Any:
    """Convert numpy arrays/scalars, enums, tuples and dataclass-like objects to JSON types.

    Non-finite floats become ``None`` (JSON has no NaN).

    Parameters
    ----------
    obj : Any
        A value, mapping, list, tuple or set (converted recursively; keys become
        strings, enums their values, paths strings, objects with ``to_dict`` and
        dataclasses their dictionaries).

    Returns
    -------
    Any
        The value in JSON types; anything not listed above is returned unchanged.
    """
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return value if math.isfinite(value) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, enum.Enum):
        return obj.value
    if isinstance(obj, Path):
        return str(obj)
    if callable(getattr(obj, "to_dict", None)):
        return to_jsonable(obj.to_dict())
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return to_jsonable(dataclasses.asdict(obj))
    return obj


def atomic_write_json(path: Path, obj: Any) -> Path:
    """Write ``obj`` as indented JSON atomically.

    Parameters
    ----------
    path : Path
        The file to write.
    obj : Any
        The value, converted by :func:`to_jsonable`.

    Returns
    -------
    Path
        ``path``.
    """
    return atomic_write_text(path, json.dumps(to_jsonable(obj), indent=1, allow_nan=False) + "\n")


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the non-interactive Agg backend unless a backend was chosen already."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def atomic_savefig(fig: Any, path: Path, **kwargs: Any) -> Path:
    """Save a matplotlib figure atomically (format taken from the suffix), then close it (also on failure).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : Path
        The file to write; its suffix selects the format.
    **kwargs : Any
        Passed on to ``fig.savefig`` (e.g. ``dpi``).

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib.pyplot as plt

    try:
        with atomic_path(path, Path(path).suffix) as tmp:
            fig.savefig(tmp, **kwargs)
    finally:
        plt.close(fig)
    return Path(path)


def _exists(path: Path) -> bool:
    try:
        return path.exists()
    except OSError:  # e.g. a folder on the way that cannot be searched
        return False


def _file_on_the_way(path: Path) -> Path | None:
    """The nearest existing ancestor of ``path`` when it is a file (so ``path`` cannot exist), else None."""
    probe = path.parent
    while not _exists(probe) and probe.parent != probe:
        probe = probe.parent
    return probe if _exists(probe) and not probe.is_dir() else None


def check_input_file(path: str | Path, what: str) -> Path:
    """``path`` as a readable regular file, or :class:`InvalidInput` naming ``what`` and the problem.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str
        What the file holds ("robot", "problem", "spec", ...), for the message.

    Raises
    ------
    InvalidInput
        ``path`` does not exist, lies under a file, is a folder or another non-regular file (a FIFO
        or a device, which would block or read as empty), or cannot be read.
    """
    path = Path(path)
    if not _exists(path):
        above = _file_on_the_way(path)
        if above is not None:
            raise InvalidInput(f"{what} file {str(path)!r} does not exist: {str(above)!r} is a file, not a folder")
        raise InvalidInput(f"{what} file {str(path)!r} does not exist")
    if path.is_dir():
        raise InvalidInput(f"{what} file {str(path)!r} is a folder; give a file")
    if not path.is_file():
        raise InvalidInput(f"{what} file {str(path)!r} is not a regular file (a FIFO, socket or device); give a file")
    if not os.access(path, os.R_OK):
        raise InvalidInput(f"{what} file {str(path)!r} cannot be read (permission denied)")
    return path


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """Parse a TOML file; a missing, unreadable or malformed file is :class:`InvalidInput` naming ``what``.

    Parameters
    ----------
    path : str or Path
        The TOML file.
    what : str
        What the file holds ("robot", "problem", "spec", ...), for the message.

    Returns
    -------
    dict
        The parsed table.

    Raises
    ------
    InvalidInput
        The file is missing, not a readable regular file, or not valid TOML.
    """
    path = check_input_file(path, what)
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except OSError as err:
        raise InvalidInput(f"{what} file {str(path)!r} cannot be read: {err.strerror or err}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise InvalidInput(f"{what} file {str(path)!r} is not valid TOML: {err}") from None


def _probe_writable(folder: Path, option: str, target: Path) -> None:
    """Create and remove a temporary file in the existing ``folder`` (the real test, also as root)."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".mhrtrajopt-probe-", dir=folder)
    except OSError as err:
        raise OutputPathError(
            f"{option} {str(target)!r}: cannot write in {str(folder)!r} ({err.strerror or err}); "
            "choose a writable folder") from None
    os.close(fd)
    os.unlink(tmp)


def check_output_dir(path: str | Path, option: str = "--out") -> Path:
    """Check, before any work, that ``path`` is (or can become) a writable folder; nothing is created.

    Parameters
    ----------
    path : str or Path
        The output folder.
    option : str
        How the user named it (an option or a field), for the message.

    Raises
    ------
    OutputPathError
        ``path`` is a file, lies under a file, or its nearest existing folder is not writable.
    """
    path = Path(path)
    if _exists(path) and not path.is_dir():
        raise OutputPathError(f"{option} {str(path)!r} is a file, not a folder; give a folder (or remove the file)")
    probe = path
    while not _exists(probe):
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise OutputPathError(f"{option} {str(path)!r} lies under {str(probe)!r}, which is a file, not a folder")
    _probe_writable(probe, option, path)
    return path


def check_output_file(path: str | Path, option: str) -> Path:
    """Check, before any work, that the file ``path`` can be written (its folder via :func:`check_output_dir`).

    Parameters
    ----------
    path : str or Path
        The output file.
    option : str
        How the user named it (an option or a field), for the message.

    Returns
    -------
    Path
        ``path`` as a :class:`~pathlib.Path`; nothing is created.

    Raises
    ------
    OutputPathError
        ``path`` is a folder or another non-regular file, or its folder cannot be written.
    """
    path = Path(path)
    if path.is_dir():
        raise OutputPathError(f"{option} {str(path)!r} is a folder; give a file name")
    if _exists(path) and not path.is_file():
        raise OutputPathError(f"{option} {str(path)!r} is not a regular file; give a file name")
    check_output_dir(path.parent, option)
    return path


class OutputFolder:
    """An output folder that never shows a previous run's results as the latest.

    Every run that writes into a folder lists its files in a manifest
    (``.mhrtrajopt-manifest.json``). :meth:`claim` removes the files the
    previous run listed (only those: other files in the folder are left alone)
    before the new run writes anything, so a run that fails half-way leaves
    no stale success beside its own outputs. :meth:`record` adds the files a
    run wrote; the manifest is rewritten atomically each time.

    Parameters
    ----------
    path : str or Path
        The folder (checked with :func:`check_output_dir`).
    option : str
        How the user named it, for messages.
    outputs : iterable of str, optional
        File names the command always writes there (e.g. ``REPORT.md``): :meth:`claim` removes them
        too, so a folder written before manifests existed does not keep its old results either.
    """

    MANIFEST = ".mhrtrajopt-manifest.json"

    def __init__(self, path: str | Path, option: str = "--out", outputs: Iterable[str] = ()) -> None:
        self.path = check_output_dir(path, option)
        self.outputs = tuple(outputs)
        bad = [n for n in self.outputs if not _plain_name(n)]
        if bad:
            raise ValueError(f"outputs {bad!r}: give plain file names (no folders)")
        self._written: list[str] = []

    def previous(self) -> list[Path]:
        """Files the previous run in this folder wrote (from its manifest)."""
        manifest = self.path / self.MANIFEST
        try:
            names = json.loads(manifest.read_text()).get("files", [])
        except (OSError, ValueError, AttributeError):
            return []
        return [self.path / n for n in names if isinstance(n, str) and _plain_name(n)]

    def claim(self) -> "OutputFolder":
        """Create the folder and remove the previous run's files (call once the inputs are valid)."""
        self.path.mkdir(parents=True, exist_ok=True)
        for old in [*self.previous(), *(self.path / n for n in self.outputs)]:
            if old.is_file() or old.is_symlink():
                old.unlink(missing_ok=True)
        (self.path / self.MANIFEST).unlink(missing_ok=True)
        return self

    def record(self, *paths: str | Path) -> None:
        """Add files this run wrote (inside the folder) to the manifest.

        Parameters
        ----------
        *paths : str or Path
            The files written; those not directly inside the folder are ignored.
        """
        for p in paths:
            p = Path(p)
            if p.parent.resolve() == self.path.resolve() and p.name not in self._written:
                self._written.append(p.name)
        atomic_write_text(self.path / self.MANIFEST, json.dumps({"files": self._written}, indent=1) + "\n")


def _plain_name(name: str) -> bool:
    return bool(name) and name not in (".", "..") and "/" not in name and "\\" not in name


def remove_path(path: str | Path) -> None:
    """Remove a file, a link or a whole folder if it exists.

    Parameters
    ----------
    path : str or Path
        What to remove; nothing happens when it does not exist.
    """
    path = Path(path)
    if path.is_symlink() or path.is_file():
        path.unlink(missing_ok=True)
    elif path.is_dir():
        shutil.rmtree(path, ignore_errors=True)


def replace_folder(new: str | Path, target: str | Path) -> Path:
    """Put the finished folder ``new`` at ``target``, replacing an old ``target`` as a whole.

    Two renames on the same file system (the old ``target`` aside, ``new`` into its place), then the
    old one is removed: ``target`` never holds a mix of the old and the new files. ``new`` must lie
    on the same file system as ``target`` (e.g. a hidden folder beside it).

    Parameters
    ----------
    new : str or Path
        The finished folder.
    target : str or Path
        Where it goes (an existing file, link or folder there is replaced).

    Returns
    -------
    Path
        ``target``.
    """
    new, target = Path(new), Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    old = None
    if target.is_symlink() or _exists(target):
        old = target.with_name(f".{target.name}.old-{uuid.uuid4().hex[:12]}")
        os.replace(target, old)
    os.replace(new, target)
    if old is not None:
        remove_path(old)
    return target


def csv_text(header: Sequence[str], rows: Iterable[Sequence[Any]]) -> str:
    r"""CSV text of a header and rows; floats as ``%.10g`` with a decimal point (``0.0``, not ``0``, so a reader
    infers a float column), None and NaN as empty cells.

    Parameters
    ----------
    header : sequence of str
        The column names.
    rows : iterable of sequence
        The rows (enums are written as their values).

    Returns
    -------
    str
        The CSV text, one line per row, ``\n`` line ends.
    """
    def cell(v: Any) -> Any:
        if v is None:
            return ""
        if isinstance(v, (float, np.floating)):
            if not math.isfinite(v):
                return ""
            text = f"{float(v):.10g}"
            return text if ("." in text or "e" in text) else text + ".0"
        return v.value if isinstance(v, enum.Enum) else v

    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([cell(v) for v in row])
    return buf.getvalue()
