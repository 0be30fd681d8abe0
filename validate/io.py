"""Atomic file output of the validation part: every file is written to a temporary file in
its target folder and renamed into place, so a failure never leaves a half-written result."""
from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path

from trajopt.files import publish  # noqa: F401  (re-exported for validate.video)
from trajopt.files import write_bytes as _write_bytes


class OutputError(ValueError):
    """An output path cannot be written (missing or read-only folder)."""


def check_writable(path: str | Path, create_parent: bool = False) -> Path:
    """``path`` as a Path after checking its folder exists (or can be made) and is writable."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if create_parent:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create folder {str(folder)!r} for {str(path)!r}: {exc.strerror}") from None
    if not folder.is_dir():
        raise OutputError(f"cannot write {str(path)!r}: folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise OutputError(f"cannot write {str(path)!r}: folder {str(folder)!r} is not writable")
    if path.is_dir():
        raise OutputError(f"cannot write {str(path)!r}: it is a folder")
    return path


def write_bytes(path: str | Path, data: bytes) -> Path:
    return _write_bytes(check_writable(path), data)


def write_text(path: str | Path, text: str) -> Path:
    return write_bytes(path, text.encode())


def write_json(path: str | Path, obj) -> Path:
    return write_text(path, json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n")


def write_csv(path: str | Path, rows: list[dict], fields: list[str]) -> Path:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in fields})
    return write_text(path, buf.getvalue())


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Save a matplotlib figure atomically (PNG unless the suffix says otherwise)."""
    buf = io.BytesIO()
    fmt = Path(path).suffix.lstrip(".") or "png"
    fig.savefig(buf, format=fmt, dpi=dpi, bbox_inches="tight")
    return write_bytes(path, buf.getvalue())
