"""timeseries.csv's rows as text: formatted as ``np.savetxt(fmt="%.10g", delimiter=",")`` writes them (the same bytes), in
this process or in a child process that formats and writes them off the run's loop.

Formatting is what a streamed row costs (about 0.8 us a number for ``%.10g``, some 50 us a row of 80 columns on
the reference machine, more than the FMU's calls); the numbers themselves are cheap. :class:`RowFile` writes them
in this process; :class:`RowWriterProcess` hands each block (raw float64) through a pipe to a child process running
this file as a script (it imports numpy only), which formats and writes them while the run goes on, on another core.
Both write the header line first and, when finished, flush and fsync the file; the bytes are the same either way
(``tests/test_recorder_stream.py``).
"""

from __future__ import annotations

import os
import queue
import struct
import subprocess
import sys
import threading
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = ["RowFile", "RowWriterProcess", "open_rows", "write_csv_rows"]

QUEUED = 128
"""payloads (a block's head, then its rows: 512 rows are ~330 kB) that may wait for the writer process; a writer further
behind holds the loop back."""
_BLOCK = struct.Struct("<qq")
"""a block's head on the pipe: rows, columns (rows < 0: the end); then rows x columns little-endian float64."""
_DONE = b"\x06"
"""the child's one byte on its stdout once the file is written, fsynced and closed."""


def write_csv_rows(fh: IO[str] | Any, data: np.ndarray, rows: int = 1024) -> None:
    """The rows of ``data`` (N x columns) as ``np.savetxt(fh, data, delimiter=",", fmt="%.10g")`` writes them, the same
    bytes, formatted ``rows`` rows at a time in one ``%`` operation on plain floats (savetxt formats row by row from numpy
    scalars)."""
    if data.ndim != 2 or not data.shape[0]:
        return
    line = ",".join(["%.10g"] * data.shape[1]) + "\n"
    for k0 in range(0, data.shape[0], rows):
        block = data[k0 : k0 + rows]
        fh.write((line * block.shape[0]) % tuple(block.ravel().tolist()))


class RowFile:
    """The rows written in this process: ``path`` opened with ``header`` as its first line."""

    def __init__(self, path: Path, header: str) -> None:
        self._fh = Path(path).open("w", encoding="utf-8", newline="\n")
        self._fh.write(header + "\n")

    def write(self, data: np.ndarray) -> None:
        write_csv_rows(self._fh, data)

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
    of the child (a full disk) is an OSError with its message, at the next call."""

    def __init__(self, path: Path, header: str) -> None:
        self.path = Path(path)
        self._proc = subprocess.Popen(
            [sys.executable, "-I", str(Path(__file__).resolve()), str(self.path)],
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
        head = header.encode("utf-8")
        self._queue.put(struct.pack("<q", len(head)) + head)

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
            # the caller's array itself (a new table each call, never written again): no copy in the loop
            self._queue.put(_BLOCK.pack(*data.shape))
            self._queue.put(np.ascontiguousarray(data, dtype="<f8"))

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


def open_rows(path: Path, header: str, child: bool | None = None) -> RowFile | RowWriterProcess:
    """Where a run's rows go: a child process when ``child`` (default: when this process may use more than one CPU, so the
    formatting runs beside the loop), else this process; a child that cannot be started falls back to this process."""
    if child is None:
        child = len(os.sched_getaffinity(0)) > 1 if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1) > 1
    if child:
        try:
            return RowWriterProcess(path, header)
        except OSError:
            pass
    return RowFile(path, header)


def _child(path: str) -> int:
    """The child's side: the header, then blocks until the end; flush, fsync, close."""
    source = sys.stdin.buffer
    (size,) = struct.unpack("<q", source.read(8))
    out = RowFile(Path(path), source.read(size).decode("utf-8"))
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


if __name__ == "__main__":
    import signal

    for _name in ("SIGINT", "SIGTERM", "SIGHUP"):  # the run decides when the file ends (the end of the pipe)
        if hasattr(signal, _name):
            signal.signal(getattr(signal, _name), signal.SIG_IGN)
    try:
        sys.exit(_child(sys.argv[1]))
    except OSError as exc:
        print(f"{type(exc).__name__}: {exc}", file=sys.stderr)
        sys.exit(1)
