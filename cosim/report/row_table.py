"""timeseries.csv's table of a recorder's rows as plain data, which the CSV writer process applies itself.

A :class:`RowTable` is the columns gathered from a :class:`cosim.recorder.Recorder` row, then the computed groups written
over their places: the Euler angles of a quaternion's columns (``model.kinematics.to_euler``) or the error ``ref_p - x``
of a position's. ``cosim.report.tables`` builds it from timeseries.csv's column groups (its one home); handed to
``cosim.report.csv_stream``'s writer process as JSON, the table is computed there, beside the run's loop, from the rows
the loop recorded. This module imports numpy and ``model.kinematics`` only: the writer process imports it.
"""

from __future__ import annotations

import json
from collections.abc import Callable

import numpy as np

from model.kinematics import to_euler

__all__ = ["OPERATIONS", "RowTable", "computed"]

_OPERATIONS: dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    "euler": lambda x, ref_p: to_euler(x),  # N x 3 Euler angles of N x 4 scalar-first quaternions
    "error": lambda x, ref_p: ref_p[None, :] - x,  # the translation error ref_p - p
}
OPERATIONS = tuple(_OPERATIONS)
"""the computed groups' operations: ``euler`` (the Euler angles of a quaternion), ``error`` (``ref_p - x``)."""


def _operation(name: str) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The operation called ``name``; an unknown one is refused, naming it and the known."""
    try:
        return _OPERATIONS[name]
    except KeyError:
        raise ValueError(f"unknown computed column group {name!r} (expected one of {', '.join(OPERATIONS)})") from None


def computed(operation: str, x: np.ndarray, ref_p: np.ndarray) -> np.ndarray:
    """A computed group's numbers from its channel's (``x``: N x 4 or N x 3)."""
    return _operation(operation)(x, ref_p)


class RowTable:
    """The table of a recorder's rows: ``columns`` (the row's column of each table column; a computed one's is written
    over), ``groups`` (per computed group: its first and end table column, its operation, the row's columns it reads) and
    ``ref_p`` (the error's reference)."""

    def __init__(self, columns: list[int], groups: list[tuple[int, int, str, list[int]]], ref_p: np.ndarray) -> None:
        self.columns = np.asarray(columns, dtype=np.intp)
        self.groups = [(int(a), int(b), str(op), [int(c) for c in read]) for a, b, op, read in groups]
        self.ref_p = np.asarray(ref_p, dtype=float)
        for _, _, op, _ in self.groups:  # refused here, not at the first rows (in the writer process)
            _operation(op)

    def __call__(self, rows: np.ndarray) -> np.ndarray:
        """The table (N x its columns) of N recorder rows."""
        data = np.take(rows, self.columns, axis=1)
        for start, stop, operation, read in self.groups:
            data[:, start:stop] = computed(operation, rows[:, read], self.ref_p)
        return data

    def as_json(self) -> str:
        return json.dumps({"columns": self.columns.tolist(), "groups": self.groups, "ref_p": self.ref_p.tolist()})

    @classmethod
    def from_json(cls, text: str) -> RowTable:
        d = json.loads(text)
        return cls(d["columns"], [tuple(g) for g in d["groups"]], np.array(d["ref_p"], dtype=float))
