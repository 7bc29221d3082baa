"""timeseries.csv's rows as text: formatted as ``np.savetxt(fmt="%.10g", delimiter=",")`` writes them (the same bytes), in
this process or in a child process that formats and writes them off the run's loop.

Formatting is what a streamed row costs; the numbers themselves are cheap. With Python's ``%`` a row of 80 numbers
costs a good part of a plant step, so the text comes from a compiled formatter (``cosim/c/number_format.c``, built on
first use into the artefact cache, :func:`compiled_text`) that writes the same bytes several times faster, and from
Python's ``%`` where no C compiler is found (:func:`python_text`; ``python -m cosim.bench`` shows what writing costs).
:class:`RowFile` writes them in this process; :class:`RowWriterProcess` hands each block (raw float64) through a pipe to
a child process running this file as a script (it imports numpy, loads the formatter the parent built and, given a
table of a recorder's rows, ``cosim.report.row_table``), which computes the table and formats and writes it while the
run goes on, on another core. Both write the header line first and, when finished, flush and fsync the file; the bytes
are the same either way (``tests/test_recorder_stream.py``, ``tests/test_number_format.py``).
"""

from __future__ import annotations

import ctypes
import os
import queue
import struct
import subprocess
import sys
import threading
from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from cosim.report.row_table import RowTable

__all__ = ["CompiledText", "RowFile", "RowWriterProcess", "compiled_text", "open_rows", "python_text", "rows_text", "write_csv_rows"]

QUEUED = 128
"""payloads (a block's head, then its rows: 512 rows are ~330 kB) that may wait for the writer process; a writer further
behind holds the loop back."""
_BLOCK = struct.Struct("<qq")
"""a block's head on the pipe: rows, columns (rows < 0: the end); then rows x columns little-endian float64."""
SYNC_EVERY = 1 << 18
"""the writer process syncs the file's data to disk each time about this many bytes more are written: a run's end then
waits for the last part's writeback only, not the whole file's (some milliseconds a megabyte)."""
_DONE = b"\x06"
"""the child's one byte on its stdout once the file is written, fsynced and closed."""


_SOURCE = Path(__file__).resolve().parents[1] / "c" / "number_format.c"
_FLAGS = ("-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-ffp-contract=off", "-fno-fast-math")

Text = Callable[[np.ndarray], str]
"""rows (N x columns float64) -> their CSV lines."""


def python_text(block: np.ndarray) -> str:
    """The lines of ``block`` by Python's ``%``: one operation on plain floats (savetxt formats row by row from numpy
    scalars)."""
    line = ",".join(["%.10g"] * block.shape[1]) + "\n"
    return (line * block.shape[0]) % tuple(block.ravel().tolist())


class CompiledText:
    """The lines of a block by the compiled formatter loaded from ``library`` (``cosim/c/number_format.c``)."""

    def __init__(self, library: str) -> None:
        self.library = library
        self._lib = ctypes.CDLL(library)
        self._lib.format_rows.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_long, ctypes.c_void_p]
        self._lib.format_rows.restype = ctypes.c_size_t
        self._room = int(self._lib.max_chars())
        self._out = np.empty(0, dtype=np.uint8)

    def __call__(self, block: np.ndarray) -> str:
        block = np.ascontiguousarray(block, dtype=np.float64)
        if self._out.size < block.size * self._room:
            self._out = np.empty(block.size * self._room, dtype=np.uint8)
        n = self._lib.format_rows(block.ctypes.data, block.shape[0], block.shape[1], self._out.ctypes.data)
        return self._out[:n].tobytes().decode("ascii")


@cache
def compiled_text() -> CompiledText | None:
    """The compiled formatter (built on first use into the artefact cache), or None without a C compiler or where it
    cannot be built or loaded (said once on stderr): the text is Python's then, the same bytes."""
    from model.artefacts import ArtefactError, c_library  # not in the writer process: it is handed the library's path

    try:
        path = c_library("number_format", _SOURCE, _FLAGS, ("-lm",))
        return CompiledText(str(path)) if path is not None else None
    except (ArtefactError, OSError) as exc:
        print(f"warning: the compiled CSV formatter is not available ({exc}); Python formats the numbers", file=sys.stderr)
        return None


def rows_text() -> Text:
    """This process's formatter: the compiled one where it can be had, else Python's."""
    return compiled_text() or python_text


def write_csv_rows(fh: IO[str] | Any, data: np.ndarray, rows: int = 1024, text: Text | None = None) -> int:
    """The rows of ``data`` (N x columns) as ``np.savetxt(fh, data, delimiter=",", fmt="%.10g")`` writes them, the same
    bytes, formatted ``rows`` rows at a time by ``text`` (default :func:`rows_text`); the characters written."""
    if data.ndim != 2 or not data.shape[0]:
        return 0
    text = text or rows_text()
    return sum(fh.write(text(data[k0 : k0 + rows])) for k0 in range(0, data.shape[0], rows))


class RowFile:
    """The rows written in this process: ``path`` opened with ``header`` as its first line; with a ``table``
    (:class:`cosim.report.row_table.RowTable`), :meth:`write` takes a recorder's rows and writes their table."""

    def __init__(self, path: Path, header: str, text: Text | None = None, sync_every: int = 0, table: RowTable | None = None) -> None:
        self._text = text or rows_text()
        self._table = table
        self.takes_rows = table is not None
        self._fh = Path(path).open("w", encoding="utf-8", newline="\n")
        self._fh.write(header + "\n")
        self._sync_every, self._unsynced = sync_every, 0

    def write(self, data: np.ndarray) -> None:
        """The rows appended; with ``sync_every``, the file's data synced to disk each time that many bytes more are
        written (the writer process, idle between blocks: :meth:`finish` is left the last part's writeback)."""
        if self._table is not None:
            data = self._table(data)
        written = write_csv_rows(self._fh, data, text=self._text)
        if self._sync_every:
            self._unsynced += written  # characters: bytes, the text being ASCII
            if self._unsynced >= self._sync_every:
                self._fh.flush()
                getattr(os, "fdatasync", os.fsync)(self._fh.fileno())  # macOS has fsync only
                self._unsynced = 0

    def end(self) -> None:
        """Nothing: this process writes each block as it comes (:meth:`finish` flushes)."""

    def finish(self) -> None:
        """Flush, fsync and close the file."""
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._fh.close()

    def abort(self) -> None:
        if not self._fh.closed:
            self._fh.close()


class RowWriterProcess:
    """The rows written by a child process (this file run as a script). ``write`` queues a block's numbers for a feeder
    thread that writes them into the pipe (the pipe's waits, while the child formats, are the thread's, not the loop's;
    at most :data:`QUEUED` blocks wait); ``finish`` waits for the child to have written and fsynced everything. A failure
    of the child (a full disk) is an OSError with its message, at the next call. With a ``table``
    (:class:`cosim.report.row_table.RowTable`), ``write`` takes a recorder's rows and the child computes their table too."""

    def __init__(self, path: Path, header: str, table: RowTable | None = None) -> None:
        self.path = Path(path)
        self.takes_rows = table is not None
        formatter = compiled_text()  # built here: the child is handed its path
        library = [formatter.library] if formatter is not None else []
        self._proc = subprocess.Popen(
            [sys.executable, "-I", str(Path(__file__).resolve()), str(self.path), *library],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,  # its one byte, _DONE: the file written, fsynced and closed
            stderr=subprocess.PIPE,
            # its own session: a Ctrl-C or a hang-up of the terminal is the run's stop request, never the writer's end (the
            # run stops at its next step and writes its rows); the child ends when the pipe does
            start_new_session=True,
        )
        _widen(self._proc.stdin)
        self._queue: queue.Queue[bytes | np.ndarray | None] = queue.Queue(maxsize=QUEUED)
        self._error: OSError | None = None
        self._ended = False
        self._feeder = threading.Thread(target=self._feed, name=f"rows of {self.path.name}", daemon=True)
        self._feeder.start()
        head, plan = header.encode("utf-8"), table.as_json().encode("utf-8") if table is not None else b""
        self._queue.put(struct.pack("<q", len(head)) + head + struct.pack("<q", len(plan)) + plan)

    def _feed(self) -> None:
        """The feeder thread: the queued payloads into the pipe, in order, until None (after an error it only drains)."""
        stdin = self._proc.stdin
        assert stdin is not None  # Popen(stdin=PIPE)
        while (payload := self._queue.get()) is not None:
            if self._error is None:
                try:
                    stdin.write(payload if isinstance(payload, bytes) else payload.data)
                except OSError as exc:  # the child has gone (BrokenPipeError): said at the next call
                    self._error = exc
        try:
            stdin.close()
        except OSError as exc:
            self._error = self._error or exc

    def write(self, data: np.ndarray) -> None:
        if self._error is not None:
            self._failed()
        if data.ndim == 2 and data.shape[0]:
            self._queue.put(_BLOCK.pack(*data.shape))
            # a recorder's rows are its chunk's, written again later: a copy; a table is the caller's new array: none
            self._queue.put(np.array(data, dtype="<f8", order="C") if self.takes_rows else np.ascontiguousarray(data, dtype="<f8"))

    def end(self) -> None:
        """Send the end (no more blocks): the child formats what it has left while the caller goes on; :meth:`finish` waits."""
        if not self._ended:
            self._ended = True
            self._queue.put(_BLOCK.pack(-1, 0))
            self._queue.put(None)

    def finish(self) -> None:
        """Send the end (:meth:`end`), wait for the feeder and for the child's word that the file is written, fsynced and
        closed (its interpreter's exit, some tens of milliseconds with numpy loaded, is left to a thread that reaps it)."""
        self.end()
        self._feeder.join()
        stdout = self._proc.stdout
        done = stdout.read(1) if stdout is not None else b""
        if done != _DONE or self._error is not None:
            self._proc.wait()
            self._failed()
        for pipe in (stdout, self._proc.stderr):
            if pipe is not None:
                pipe.close()
        threading.Thread(target=self._proc.wait, name=f"end of the writer of {self.path.name}", daemon=True).start()

    def abort(self) -> None:
        """Stop the child and the feeder (the caller removes the file)."""
        self._stop()
        for pipe in (self._proc.stdout, self._proc.stderr):
            if pipe is not None:
                pipe.close()

    def _stop(self) -> None:
        if self._proc.poll() is None:
            self._proc.kill()
        self._proc.wait()
        if self._feeder.is_alive():  # its writes fail at once now: it drains the queue and ends at the None
            self._queue.put(None)
            self._feeder.join()

    def _failed(self) -> None:
        self._stop()
        stderr = self._proc.stderr
        message = stderr.read().decode(errors="replace").strip() if stderr is not None and not stderr.closed else ""
        for pipe in (stderr, self._proc.stdout):
            if pipe is not None:
                pipe.close()
        raise OSError(f"writing {self.path} failed (the CSV writer process exited with {self._proc.returncode}): {message or 'no message'}")


def _widen(pipe: IO[bytes] | None) -> int:
    """The pipe's buffer widened to the system's limit where it can be (Linux: 1 MiB by default; else 64 KiB): its size."""
    try:
        import fcntl

        fd = pipe.fileno() if pipe is not None else -1
        limit = int(Path("/proc/sys/fs/pipe-max-size").read_text())
        return int(fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, limit))
    except (ImportError, AttributeError, OSError, ValueError):
        return 1 << 16


def open_rows(path: Path, header: str, child: bool | None = None, table: RowTable | None = None) -> RowFile | RowWriterProcess:
    """Where a run's rows go: a child process when ``child`` (default: when this process may use more than one CPU, so the
    formatting, and the ``table`` of a recorder's rows if one is given, run beside the loop), else this process; a child
    that cannot be started falls back to this process."""
    if child is None:
        child = len(os.sched_getaffinity(0)) > 1 if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1) > 1
    if child:
        try:
            return RowWriterProcess(path, header, table)
        except OSError:
            pass
    return RowFile(path, header, table=table)


def _child(path: str, library: str | None) -> int:
    """The child's side: the header, then blocks until the end, formatted by the parent's compiled formatter (its
    ``library``) or Python's; flush, fsync, close."""
    text = CompiledText(library) if library else python_text
    np.seterr(all="ignore")  # a diverged run's non-finite numbers are its rows' to show, not warnings on this stderr
    source = sys.stdin.buffer
    (size,) = struct.unpack("<q", source.read(8))
    header = source.read(size).decode("utf-8")
    (size,) = struct.unpack("<q", source.read(8))
    out = RowFile(Path(path), header, text, SYNC_EVERY, _table(source.read(size).decode("utf-8")) if size else None)
    while True:
        head = source.read(_BLOCK.size)
        if len(head) < _BLOCK.size:
            print("the run's process closed the pipe before the end", file=sys.stderr)
            out.abort()
            return 1
        rows, cols = _BLOCK.unpack(head)
        if rows < 0:
            out.finish()
            sys.stdout.buffer.write(_DONE)
            sys.stdout.buffer.flush()
            return 0
        raw = source.read(rows * cols * 8)
        out.write(np.frombuffer(raw, dtype="<f8").reshape(rows, cols))


def _table(plan: str) -> RowTable:
    """The parent's table of its recorder's rows (``cosim.report.row_table``, found beside this file's package: this
    process runs isolated, without the parent's path)."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
    from cosim.report.row_table import RowTable

    return RowTable.from_json(plan)


if __name__ == "__main__":
    import signal

    for _name in ("SIGINT", "SIGTERM", "SIGHUP"):  # the run decides when the file ends (the end of the pipe)
        if hasattr(signal, _name):
            signal.signal(getattr(signal, _name), signal.SIG_IGN)
    try:
        sys.exit(_child(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else None))
    except (OSError, ImportError) as exc:  # a full disk; a table's module that cannot be found beside this file
        print(f"{type(exc).__name__}: {exc}", file=sys.stderr)
        sys.exit(1)
