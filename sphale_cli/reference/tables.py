"""CSV tables shipped under ``reference/data`` (``#`` lines are comments, the first row names the columns)."""
from __future__ import annotations

import csv
import io
from importlib import resources

import numpy as np


def read_table(name: str) -> tuple[list[str], np.ndarray]:
    """(column names, rows as a float array) of ``reference/data/<name>``."""
    text = resources.files("sphale_cli.reference").joinpath("data", name).read_text(encoding="utf-8")
    rows = [row for row in csv.reader(io.StringIO(text)) if row and not row[0].lstrip().startswith("#")]
    return [h.strip() for h in rows[0]], np.array([[float(v) for v in row] for row in rows[1:]])
