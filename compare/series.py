"""Tidy time series shared by both codes: rows of (time, quantity, probe, value).

``series.csv`` has the header ``time,quantity,probe,value``; ``run.json`` holds the run metadata.
Both are written atomically (temporary file in the same folder, then rename), so a reader sees
either the old complete file or the new complete one.
"""
from __future__ import annotations

import csv
import gzip
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Iterable

import numpy as np

HEADER = ("time", "quantity", "probe", "value")


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# mkstemp creates its file 0600: give the final file the mode open() would (0666 & ~umask)
_FILE_MODE = 0o666 & ~_umask()


class Series:
    """Columns of a tidy series with lookup by (quantity, probe)."""

    def __init__(self, time: np.ndarray, quantity: np.ndarray, probe: np.ndarray,
                 value: np.ndarray):
        self.time = np.asarray(time, dtype=float)
        self.quantity = np.asarray(quantity, dtype=object)
        self.probe = np.asarray(probe, dtype=object)
        self.value = np.asarray(value, dtype=float)

    @classmethod
    def from_rows(cls, rows: Iterable[tuple[float, str, str, float]]) -> "Series":
        rows = list(rows)
        if not rows:
            return cls(np.zeros(0), np.zeros(0, object), np.zeros(0, object), np.zeros(0))
        t, q, p, v = zip(*rows)
        return cls(np.array(t), np.array(q, dtype=object), np.array(p, dtype=object),
                   np.array(v))

    def keys(self) -> list[tuple[str, str]]:
        return sorted(set(zip(self.quantity.tolist(), self.probe.tolist())))

    def get(self, quantity: str, probe: str) -> tuple[np.ndarray, np.ndarray]:
        """Times and values of one quantity at one probe, sorted by time."""
        sel = (self.quantity == quantity) & (self.probe == probe)
        t, v = self.time[sel], self.value[sel]
        order = np.argsort(t, kind="stable")
        return t[order], v[order]

    def __len__(self) -> int:
        return len(self.time)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder, fsync and a
    rename: a reader (or a run killed at any moment) sees the old file or the new one whole."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), _FILE_MODE)
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    fsync_dir(path.parent)


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_copy(src: Path, dest: Path) -> None:
    """Copy a file's bytes to ``dest`` atomically (see :func:`atomic_write_bytes`)."""
    atomic_write_bytes(dest, Path(src).read_bytes())


def fsync_dir(path: Path) -> None:
    """Sync a folder's entries: a rename in it survives a power cut only once it is synced."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_csv(path: Path, series: Series) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(HEADER)
    for t, q, p, v in zip(series.time, series.quantity, series.probe, series.value):
        w.writerow((f"{t:.7g}", q, p, f"{v:.9g}"))
    atomic_write_text(path, buf.getvalue())


def read_csv(path: Path) -> Series:
    """A series file, plain or gzip-compressed (``.gz``)."""
    opener = gzip.open if str(path).endswith(".gz") else open
    with opener(path, "rt", newline="", encoding="utf-8") as f:
        r = csv.reader(f)
        header = tuple(next(r, ()))
        if header != HEADER:
            raise ValueError(f"{path}: not a series file (header {header})")
        rows = [(float(t), q, p, float(v)) for t, q, p, v in r]
    return Series.from_rows(rows)


def write_json(path: Path, data: dict[str, Any]) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=True, default=_jsonable) + "\n")


def read_json(path: Path) -> dict[str, Any]:
    return json.loads(Path(path).read_text(encoding="utf-8"))


def _jsonable(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(type(o))
