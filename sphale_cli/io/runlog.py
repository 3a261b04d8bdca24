"""log.jsonl (one JSON object per line, written as the run goes) and summary.json.

Non-finite floats are written as the strings ``"NaN"``, ``"Infinity"`` and ``"-Infinity"``
(the spellings Python's own ``json`` would use unquoted), so the files stay strict JSON
that any tool can parse, while a diverged run still says *which* non-finite value it hit
(``null`` would lose that). Reading does not turn them back into floats: a string field
could legitimately hold "NaN", so callers convert where they know the field is numeric.
numpy scalars and arrays become Python numbers and lists.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from .run_directory import write_text_atomic


def _float(value: float) -> float | str:
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "Infinity" if value > 0 else "-Infinity"
    return value


def to_jsonable(value: Any) -> Any:
    """``value`` with numpy types, tuples and paths turned into plain, strict-JSON data."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or value is None or isinstance(value, (int, str)):
        return value
    if isinstance(value, float):
        return _float(value)
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot write {type(value).__name__} value {value!r} as JSON")


def _dumps(value: Any, **kwargs: Any) -> str:
    # allow_nan=False: anything non-finite that slipped past to_jsonable is a bug, not output.
    return json.dumps(to_jsonable(value), allow_nan=False, ensure_ascii=False, **kwargs)


class RunLog:
    """Appends one JSON line per ``record`` to log.jsonl, flushed so ``tail -f`` follows the run."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._handle = self.path.open("w", encoding="utf-8")

    def record(self, **fields: Any) -> None:
        self._handle.write(_dumps(fields) + "\n")
        self._handle.flush()

    def close(self) -> None:
        """Close the file; safe to call more than once."""
        self._handle.close()

    def __enter__(self) -> RunLog:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def read_log(path: str | Path) -> list[dict]:
    """Every record of a log.jsonl.

    A final line without its newline is the mark of a run killed mid-write; it is dropped
    if it does not parse. Any other bad line is an error, reported with its line number.
    """
    text = Path(path).read_text(encoding="utf-8")
    lines = text.split("\n")
    records = []
    for number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as error:
            if number == len(lines):  # last piece, no trailing newline: truncated write
                break
            raise ValueError(f"{path}:{number}: invalid JSON log line: {error}") from error
    return records


def write_summary(path: str | Path, summary: dict) -> None:
    """Write summary.json as indented JSON, atomically so it is never seen half-written."""
    write_text_atomic(path, _dumps(summary, indent=2) + "\n")


def read_summary(path: str | Path) -> dict:
    return json.loads(Path(path).read_text(encoding="utf-8"))
