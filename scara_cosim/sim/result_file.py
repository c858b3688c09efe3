"""The one writer of the project's JSON result files: complete or absent, never half written."""

from __future__ import annotations

import json
import os
from pathlib import Path

__all__ = ["write_json"]


def write_json(path: str | Path, data) -> Path:
    """Write ``data`` as indented JSON to ``path`` and return the path.

    numpy scalars become floats. The text goes to a hidden neighbour first, which is then
    renamed over ``path``: a killed process leaves the previous file or the new one, so
    no result already written is lost to a half-written replacement.
    """
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(data, indent=2, default=float) + "\n", encoding="utf-8")
    os.replace(tmp, path)
    return path
