"""A base-motion CSV read as far as the run needs it, in bounded memory.

The file (a header naming t, x, y, z, alpha, beta, gamma; s, m, rad) is read in blocks of lines, and reading stops
:data:`ROWS_PAST_END` rows after the first row past the run's end: a long recording drives a short run at the cost of
its first rows only. The cubic spline of ``TabulatedBaseMotion`` is global, but a row's influence decays by a factor of
about 0.27 per knot, so the rows left out change the motion inside the run by far less than rounding.

Refused, each with the file and the row named: more than :data:`MAX_ROWS` rows needed (the spline's construction
holds several copies of the table), a line longer than :data:`MAX_LINE_CHARS`, fewer than two rows, a value that is
not finite or not a number. The first of these is found before any parsing (:func:`_needs_too_many_rows`: newlines
counted in blocks of bytes, one time value read), so a file far too long for its run is refused at the cost of reading
its first :data:`MAX_ROWS` lines, not of parsing them.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from model.base_motion import TabulatedBaseMotion

__all__ = ["MAX_LINE_CHARS", "MAX_ROWS", "ROWS_PAST_END", "read_base_csv"]

MAX_ROWS = 500_000
"""most data rows a run reads from a base-motion CSV (what the spline's construction needs grows with them)."""
ROWS_PAST_END = 50
"""rows read beyond the first one past the run's end (the spline's end conditions stay outside the run)."""
MAX_LINE_CHARS = 4096
_BLOCK = 20_000  # lines parsed by numpy at a time
_SCAN_BYTES = 1 << 20  # bytes read at a time while counting lines


def _nth_newline(chunk: bytes, n: int) -> int:
    """The index in ``chunk`` of its ``n``-th newline (1-based; the caller knows there are that many)."""
    pos = -1
    for _ in range(n):
        pos = chunk.find(b"\n", pos + 1)
    return pos


def _scan_lines(path: Path, keep: int, want: int) -> tuple[bytes | None, bool, bool]:
    """(file line ``keep`` (0-based, the header is line 0), whether file line ``want`` > ``keep`` has any byte, whether a
    blank line came before it), found by counting newlines in blocks of bytes: nothing is parsed, memory stays a block."""
    seen = 0  # newlines before this chunk
    kept: bytes | None = None
    capture: bytes | None = None  # the start of line ``keep`` while its end is in a later chunk
    tail = b""
    blank = False
    with path.open("rb") as fh:
        while chunk := fh.read(_SCAN_BYTES):
            blank = blank or b"\n\n" in tail + chunk or b"\n\r\n" in tail + chunk
            tail = chunk[-2:]
            if capture is not None:
                end = chunk.find(b"\n")
                capture += chunk if end < 0 else chunk[:end]
                if end >= 0 or len(capture) > MAX_LINE_CHARS:
                    kept, capture = capture[: MAX_LINE_CHARS + 1], None
            n = chunk.count(b"\n")
            if seen < keep <= seen + n:
                rest = chunk[_nth_newline(chunk, keep - seen) + 1 :]
                end = rest.find(b"\n")
                kept, capture = (rest[:end], None) if end >= 0 else (None, rest)
            if seen < want <= seen + n:
                after = _nth_newline(chunk, want - seen) + 1
                return kept, after < len(chunk) or bool(fh.read(1)), blank
            seen += n
    return kept, False, blank


def _needs_too_many_rows(path: Path, t_col: int, t_end: float) -> float | None:
    """The time of the data row that shows the run needs more than :data:`MAX_ROWS` rows, or None (not shown).

    The reading below keeps the rows up to the first one past ``t_end`` and :data:`ROWS_PAST_END` more, at most all of
    them: more than MAX_ROWS exactly when the file has more than MAX_ROWS data rows and data row
    ``MAX_ROWS - ROWS_PAST_END`` (1-based) is not past the end (the times increase; a file whose times do not is
    refused anyway). A file with blank lines (not rows, so lines are not rows) is left to the reading.
    """
    keep = MAX_ROWS - ROWS_PAST_END
    line, more, blank = _scan_lines(path, keep, MAX_ROWS + 1)
    if not more or blank or line is None:
        return None
    try:
        t = float(line.split(b",")[t_col])
    except (IndexError, ValueError):
        return None  # the reading names the row
    return t if t <= t_end else None


def _header(fh: object, path: Path) -> list[int]:
    line = fh.readline(MAX_LINE_CHARS + 1)  # type: ignore[attr-defined]
    header = [h.strip() for h in line.split(",")]
    missing = [c for c in TabulatedBaseMotion.COLUMNS if c not in header]
    if missing:
        raise ValueError(f"base-motion CSV {path}: missing column(s) {missing}; header is {header[:10]}")
    return [header.index(c) for c in TabulatedBaseMotion.COLUMNS]


def _parse(lines: list[str], first_row: int, path: Path, width: int) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            block = np.loadtxt(lines, delimiter=",", ndmin=2)
        except ValueError as exc:
            raise ValueError(f"base-motion CSV {path}: data rows {first_row + 1}-{first_row + len(lines)}: {exc}") from None
    if block.shape[1] < width:
        raise ValueError(f"base-motion CSV {path}: data row {first_row + 1} has {block.shape[1]} columns; the header names {width}")
    if not np.all(np.isfinite(block)):
        row = first_row + int(np.argwhere(~np.isfinite(block))[0][0])
        raise ValueError(f"base-motion CSV {path}: data row {row + 1} has a value that is not finite")
    return block


def _too_many(path: Path, t_end: float, why: str) -> str:
    return (
        f"base-motion CSV {path}: the run (to t = {t_end:g} s) needs more than {MAX_ROWS} rows of it{why}; "
        f"at most {MAX_ROWS} (cosim.scenario.base_csv.MAX_ROWS): shorten the run or resample the file"
    )


def read_base_csv(path: Path, t_end: float, scale: float = 1.0) -> TabulatedBaseMotion:
    """The base motion of ``path`` over ``[t_0, t_end]`` (and :data:`ROWS_PAST_END` rows beyond), every pose column times
    ``scale``; raises ValueError naming the file."""
    blocks: list[np.ndarray] = []
    rows = 0
    past_end: int | None = None  # rows still to read once a row is past the end
    try:
        with path.open(encoding="utf-8", newline="") as fh:
            cols = _header(fh, path)
            if (t_row := _needs_too_many_rows(path, cols[0], t_end)) is not None:
                raise ValueError(_too_many(path, t_end, f" (data row {MAX_ROWS - ROWS_PAST_END} is at t = {t_row:g} s)"))
            width = max(cols) + 1
            while past_end is None or past_end > 0:
                lines: list[str] = []
                for _ in range(_BLOCK):
                    line = fh.readline(MAX_LINE_CHARS + 1)
                    if not line:
                        break
                    if len(line) > MAX_LINE_CHARS:
                        where = f"data row {rows + len(lines) + 1}"
                        raise ValueError(f"base-motion CSV {path}: {where} is longer than {MAX_LINE_CHARS} characters")
                    if line.strip():
                        lines.append(line)
                if not lines:
                    break
                block = _parse(lines, rows, path, width)[:, cols]
                if past_end is None and (after := np.flatnonzero(block[:, 0] > t_end)).size:
                    past_end = ROWS_PAST_END + 1 + int(after[0])
                if past_end is not None:
                    block = block[:past_end]
                    past_end -= len(block)
                blocks.append(block)
                rows += len(block)
                if rows > MAX_ROWS:
                    raise ValueError(_too_many(path, t_end, ""))
    except OSError as exc:
        raise ValueError(f"cannot read base-motion CSV {path}: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"base-motion CSV {path}: not UTF-8 text ({exc.reason})") from None
    data = np.concatenate(blocks) if blocks else np.empty((0, 7))
    if data.shape[0] < 2:
        raise ValueError(f"base-motion CSV {path}: {data.shape[0]} data row(s) under the header; need at least 2")
    try:
        return TabulatedBaseMotion(data[:, 0], scale * data[:, 1:])
    except ValueError as exc:
        raise ValueError(f"base-motion CSV {path}: {exc}") from None
