"""Atomic files and whole run directories in the drawing-drake-run/1 format."""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import cv2
import numpy as np
import yaml


def write_bytes(path: Path, data: bytes) -> None:
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _cell(v: float) -> str:
    return "" if not np.isfinite(v) else f"{v:.10g}"


def write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    names = list(columns)
    cols = [np.asarray(columns[n], dtype=float) for n in names]
    lines = [",".join(names)]
    for row in zip(*cols, strict=True):
        lines.append(",".join(_cell(v) for v in row))
    write_bytes(path, ("\n".join(lines) + "\n").encode())


def write_yaml(path: Path, data) -> None:
    text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None)
    write_bytes(path, text.encode())


def write_png(path: Path, img) -> None:
    ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 3])
    if not ok:
        raise RuntimeError(f"could not encode {path}")
    write_bytes(path, buf.tobytes())


def write_run_dir(final: Path, writer) -> Path:
    """Make final whole: writer(tmp_dir) fills a staging directory."""
    final = Path(final)
    if final.exists():
        raise FileExistsError(f"{final} exists")
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=final.parent))
    try:
        writer(tmp)
        files = sorted(
            p.relative_to(tmp).as_posix() for p in tmp.rglob("*") if p.is_file()
        )
        manifest = {"kind": "run log", "files": files}
        write_bytes(
            tmp / ".drawing-drake-manifest.json",
            (json.dumps(manifest, indent=1) + "\n").encode(),
        )
        os.chmod(tmp, 0o755)
        os.rename(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final
