"""Artifact convention: one HDF5 file per job output (see ``docs/artifacts.md``).

Every writer in flowup goes through :func:`write_artifact`, so every artifact

* is written to a temporary name beside the target and renamed on success (a crash or a
  failed write never leaves a file under the final name);
* stores datasets with gzip + shuffle (arrays) and a ``units`` attribute on each;
* carries provenance attributes at the root: ``flowup_version``, ``git_commit``, ``case``,
  ``wildcards`` (JSON), ``config_hash``, ``created`` (UTC ISO time), plus any extra attrs.

Readers use :func:`read_artifact`, which names the file in every error (truncated,
corrupt or missing files).
"""

from __future__ import annotations

import datetime as _dt
import glob
import hashlib
import json
import os
import subprocess
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flowup import __version__

# HDF5 file locking breaks on some network file systems; artifacts are never written
# concurrently (one writer per file, then an atomic rename), so locking buys nothing.
os.environ.setdefault("HDF5_USE_FILE_LOCKING", "FALSE")

import h5py  # noqa: E402  (must follow the environment setting above)

PROVENANCE_KEYS = ("flowup_version", "git_commit", "case", "wildcards", "config_hash", "created")


class ArtifactError(RuntimeError):
    """An artifact cannot be read or written; the message names the file."""


@dataclass(frozen=True)
class Artifact:
    """The content of one artifact read back from disk.

    Attributes
    ----------
    path : Path
        File the artifact was read from.
    data : dict[str, numpy.ndarray]
        Datasets by their full path inside the file (``"group/name"``); 0-d datasets are
        returned as numpy scalars.
    units : dict[str, str]
        ``units`` attribute of each dataset.
    attrs : dict[str, Any]
        Root attributes (provenance and stage-specific metadata).
    group_attrs : dict[str, dict[str, Any]]
        Attributes of each group, by group path.
    """

    path: Path
    data: dict[str, Any]
    units: dict[str, str]
    attrs: dict[str, Any]
    group_attrs: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Any:
        try:
            return self.data[name]
        except KeyError:
            raise ArtifactError(
                f"{self.path}: no dataset {name!r} (has: {', '.join(sorted(self.data))})"
            ) from None


def config_hash(config: Any) -> str:
    """Stable short hash (sha256, 16 hex digits) of a JSON-serialisable config."""
    blob = json.dumps(config, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def git_commit() -> str:
    """Commit of the flowup source tree, or ``"unknown"`` outside a git checkout."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else "unknown"


def provenance(
    case: str | None = None,
    wildcards: Mapping[str, Any] | None = None,
    config: Any = None,
) -> dict[str, str]:
    """Provenance attributes for the root of an artifact.

    Parameters
    ----------
    case : str, optional
        Case name (``"A"``, ``"D.r"``, ...); empty string when not case-bound.
    wildcards : mapping, optional
        Snakemake wildcards of the job that made the artifact.
    config : Any, optional
        The (resolved) configuration the job used; only its hash is stored.
    """
    return {
        "flowup_version": __version__,
        "git_commit": git_commit(),
        "case": case or "",
        "wildcards": json.dumps(dict(wildcards or {}), sort_keys=True, default=str),
        "config_hash": config_hash(config) if config is not None else "",
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
    }


def _as_attr(value: Any) -> Any:
    if isinstance(value, (dict, list, tuple)) and not (
        isinstance(value, (list, tuple)) and value and all(
            isinstance(v, (int, float, np.number)) for v in value
        )
    ):
        return json.dumps(value, sort_keys=True, default=str)
    if value is None:
        return ""
    if isinstance(value, Path):
        return str(value)
    return value


def read_json(path: str | os.PathLike, what: str) -> Any:
    """The JSON document of a stage's artifact; ``what`` names it in errors.

    Raises
    ------
    ArtifactError
        Naming the file when it is missing or not readable JSON.

    Examples
    --------
    >>> import tempfile
    >>> p = Path(tempfile.mkdtemp()) / "fit.json"
    >>> try:
    ...     read_json(p, "fit")
    ... except ArtifactError as exc:
    ...     print(str(exc).endswith("fit.json: fit does not exist"))
    True
    >>> _ = p.write_text('{"alpha": 6.1}')
    >>> read_json(p, "fit")
    {'alpha': 6.1}
    """
    p = Path(path)
    try:
        return json.loads(p.read_text())
    except FileNotFoundError:
        raise ArtifactError(f"{p}: {what} does not exist") from None
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ArtifactError(f"{p}: not a readable JSON {what}: {exc}") from exc


def read_csv_table(path: str | os.PathLike, what: str, required: tuple[str, ...] | list[str],
                   dtype: Mapping[str, Any] | None = None,
                   error: type[Exception] = ArtifactError):
    """A CSV table of a stage (pandas DataFrame) with the columns its writer writes.

    Raises
    ------
    ArtifactError (or ``error``)
        Naming the file when it is missing, unparsable or lacks one of ``required``.
    """
    import pandas as pd

    p = Path(path)
    try:
        table = pd.read_csv(p, dtype=dict(dtype or {}))
    except FileNotFoundError:
        raise error(f"{p}: {what} table does not exist") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise error(f"{p}: cannot parse the {what} table: {exc}") from exc
    missing = [c for c in required if c not in table.columns]
    if missing:
        raise error(f"{p}: not a {what} table, missing column(s) {missing}")
    return table


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


def _remove_orphaned_temporaries(final: Path, tmp_suffix: str) -> list[Path]:
    """Remove ``.NAME.PID<tmp_suffix>`` beside ``final`` whose writer ``PID`` is dead."""
    prefix = f".{final.name}."
    removed = []
    for candidate in final.parent.glob(f"{glob.escape(prefix)}*{glob.escape(tmp_suffix)}"):
        pid = candidate.name[len(prefix):len(candidate.name) - len(tmp_suffix)]
        if pid.isdigit() and int(pid) != os.getpid() and not _pid_alive(int(pid)):
            candidate.unlink(missing_ok=True)
            removed.append(candidate)
    return removed


def write_atomic(path: str | os.PathLike, write: Callable[[Path], Any],
                 tmp_suffix: str = ".tmp") -> Path:
    """Call ``write(tmp)`` on a temporary name beside ``path``, then rename it to ``path``:
    a failure leaves no partial file (the parent directory is created).

    The one temp-file-and-rename writer of flowup (artifacts, sidecars, tables, JSON, the
    DEM data file). The temporary name is ``.NAME.PID`` + ``tmp_suffix`` in the same
    directory, so the rename is atomic on one file system. A process killed between the
    write and the rename (``kill -9``, a cluster's time limit) cannot clean up; its temporary
    file is removed by the next writer of the same ``path`` once its PID is no longer alive
    (on a shared file system, alive on this host: the workflow runs one job per output).

    Examples
    --------
    >>> import tempfile
    >>> d = Path(tempfile.mkdtemp())
    >>> write_atomic(d / "a.txt", lambda tmp: tmp.write_text("K")).read_text()
    'K'
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(f".{final.name}.{os.getpid()}{tmp_suffix}")
    _remove_orphaned_temporaries(final, tmp_suffix)
    try:
        write(tmp)
        os.replace(tmp, final)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return final


def write_artifact(
    path: str | os.PathLike,
    datasets: Mapping[str, tuple[Any, str]],
    attrs: Mapping[str, Any] | None = None,
    provenance_attrs: Mapping[str, Any] | None = None,
    group_attrs: Mapping[str, Mapping[str, Any]] | None = None,
) -> Path:
    """Write one artifact atomically.

    Parameters
    ----------
    path : path-like
        Final file name; the parent directory is created.
    datasets : mapping of str to (array-like, str)
        ``{"group/name": (values, units)}``. Units are free text (``"m"``, ``"Pa"``,
        ``"1"`` for dimensionless, ``"m^2/(Pa s)"``); every dataset must have one.
        Arrays with more than one element are stored with gzip + shuffle.
    attrs : mapping, optional
        Extra root attributes (dicts and lists are stored as JSON strings).
    provenance_attrs : mapping, optional
        Output of :func:`provenance`; computed with no case when omitted.
    group_attrs : mapping, optional
        ``{"group": {attr: value}}`` for attributes on groups.

    Returns
    -------
    Path
        The final path.
    """
    final = Path(path)
    prov = dict(provenance_attrs) if provenance_attrs is not None else provenance()
    missing = [k for k in PROVENANCE_KEYS if k not in prov]
    if missing:
        raise ArtifactError(f"{final}: provenance lacks {missing}")

    def write(tmp: Path) -> None:
        with h5py.File(tmp, "w") as h5:
            for key, value in {**prov, **dict(attrs or {})}.items():
                h5.attrs[key] = _as_attr(value)
            for name, entry in datasets.items():
                if not (isinstance(entry, tuple) and len(entry) == 2):
                    raise ArtifactError(f"{final}: dataset {name!r} must be (values, units)")
                values, units = entry
                if not isinstance(units, str) or not units:
                    raise ArtifactError(f"{final}: dataset {name!r} has no units")
                arr = np.asarray(values)
                if arr.dtype == object or arr.dtype.kind == "U":
                    arr = arr.astype("S") if arr.dtype.kind == "U" else arr
                    if arr.dtype == object:
                        arr = np.asarray([str(v) for v in arr.ravel()], dtype="S").reshape(
                            arr.shape
                        )
                if arr.dtype == bool:
                    arr = arr.astype(np.uint8)
                    units = units if units != "1" else "bool"
                kwargs: dict[str, Any] = {}
                if arr.ndim > 0 and arr.size > 1:
                    kwargs = {"compression": "gzip", "compression_opts": 4, "shuffle": True}
                dset = h5.create_dataset(name, data=arr, **kwargs)
                dset.attrs["units"] = units
            for gname, gat in (group_attrs or {}).items():
                grp = h5.require_group(gname)
                for key, value in gat.items():
                    grp.attrs[key] = _as_attr(value)

    return write_atomic(final, write, tmp_suffix=".tmp.h5")


def _unreadable(path: Path, exc: Exception) -> str:
    return f"{path}: cannot read HDF5 artifact (truncated or corrupt?): {exc}"


def _decode(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray) and value.dtype.kind == "S":
        return np.char.decode(value)
    return value


def read_artifact(path: str | os.PathLike, names: list[str] | None = None) -> Artifact:
    """Read an artifact (all datasets, or only ``names``).

    Raises
    ------
    ArtifactError
        If the file is missing, truncated, corrupt, or lacks a requested dataset; the
        message names the file.
    """
    p = Path(path)
    if not p.exists():
        raise ArtifactError(f"{p}: artifact does not exist")
    data: dict[str, Any] = {}
    units: dict[str, str] = {}
    gattrs: dict[str, dict[str, Any]] = {}
    try:
        with h5py.File(p, "r") as h5:
            attrs = {k: _decode(v) for k, v in h5.attrs.items()}

            def visit(name: str, obj: Any) -> None:
                if isinstance(obj, h5py.Dataset):
                    if names is None or name in names:
                        val = obj[()]
                        if obj.attrs.get("units") == "bool":
                            val = np.asarray(val).astype(bool)
                        data[name] = _decode(val)
                        units[name] = _decode(obj.attrs.get("units", ""))
                elif isinstance(obj, h5py.Group) and obj.attrs:
                    gattrs[name] = {k: _decode(v) for k, v in obj.attrs.items()}

            h5.visititems(visit)
    except ArtifactError:
        raise
    except Exception as exc:  # h5py raises OSError/KeyError/RuntimeError on damage
        raise ArtifactError(_unreadable(p, exc)) from exc
    if names is not None:
        absent = [n for n in names if n not in data]
        if absent:
            raise ArtifactError(f"{p}: missing dataset(s) {absent}")
    return Artifact(path=p, data=data, units=units, attrs=attrs, group_attrs=gattrs)


def describe_artifact(path: str | os.PathLike) -> str:
    """Human-readable tree of an artifact: datasets with shape, dtype, units; attributes."""
    p = Path(path)
    lines: list[str] = [str(p)]
    try:
        with h5py.File(p, "r") as h5:
            lines.append("provenance / attributes:")
            for key in sorted(h5.attrs):
                val = _decode(h5.attrs[key])
                text = str(val)
                if len(text) > 200:
                    text = text[:197] + "..."
                lines.append(f"  {key} = {text}")

            def visit(name: str, obj: Any) -> None:
                depth = name.count("/")
                pad = "  " * (depth + 1)
                base = name.rsplit("/", 1)[-1]
                if isinstance(obj, h5py.Group):
                    lines.append(f"{pad}{base}/")
                    for key in sorted(obj.attrs):
                        lines.append(f"{pad}  @{key} = {_decode(obj.attrs[key])}")
                else:
                    unit = _decode(obj.attrs.get("units", "?"))
                    shape = "scalar" if obj.shape == () else "x".join(map(str, obj.shape))
                    extra = ""
                    if obj.shape == () or obj.size <= 6:
                        extra = f" = {np.array2string(np.asarray(_decode(obj[()])), precision=6)}"
                    lines.append(f"{pad}{base}  [{shape} {obj.dtype}] units={unit}{extra}")

            lines.append("datasets:")
            h5.visititems(visit)
    except Exception as exc:
        raise ArtifactError(_unreadable(p, exc)) from exc
    return "\n".join(lines)
