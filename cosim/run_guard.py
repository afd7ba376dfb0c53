"""What keeps a run whole: an OS lock on its folder, and signals turned into a clean stop.

:func:`lock_run_folder` takes ``fcntl.flock`` on ``<out>/.lock`` before the run
writes anything: a second run with the same ``--out`` is refused (exit 2)
instead of mixing its files with the first's. The lock goes with the process
(even on SIGKILL), so a stale lock never blocks a later run.

:func:`stop_on_signals` turns SIGINT and SIGTERM into :class:`Interrupted`
(a KeyboardInterrupt naming the signal), so the run closes its parts, writes
its summary and plan_paths.csv, and the CLI exits 130 or 143.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import signal
import threading
from pathlib import Path
from typing import IO, Iterator

from cosim.errors import CosimError, Interrupted

LOCK_FILE_NAME = ".lock"
#: files that show a folder holds a run's outputs
RUN_OUTPUTS = ("log.csv", "summary.json")


class RunFolderBusy(CosimError):
    """Another run is writing to the folder (exit 2)."""


def _busy(out_dir: Path, holder: str) -> RunFolderBusy:
    return RunFolderBusy(f"--out {out_dir}: another run{f' (pid {holder})' if holder else ''} is writing there "
                         "now; give another folder, or wait for that run to end")


def _refuse_outputs(out_dir: Path) -> None:
    existing = [name for name in RUN_OUTPUTS if (out_dir / name).exists()]
    if existing:
        raise RunFolderBusy(f"--out {out_dir}: holds another run's outputs ({', '.join(existing)}); a new run "
                            "there would mix its files with the old ones: give a new or empty folder, or delete "
                            "that one")


def lock_run_folder(out_dir: Path) -> IO:
    """Lock ``out_dir`` for this run (created if needed); keep the returned file open for the run's length.

    Refused (RunFolderBusy) when another run holds the lock, or the folder holds a finished run's outputs.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    f = open(out_dir / LOCK_FILE_NAME, "a+")
    try:
        fcntl.flock(f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.seek(0)
        holder = f.read().strip()
        f.close()
        raise _busy(out_dir, holder) from None
    try:
        _refuse_outputs(out_dir)
    except RunFolderBusy:
        f.close()
        raise
    f.seek(0)
    f.truncate()
    f.write(f"{os.getpid()}\n")
    f.flush()
    return f


def check_run_folder(out_dir: Path) -> None:
    """Refuse early (before planning) a folder another run is writing to or that holds a run; creates nothing."""
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        return
    if (out_dir / LOCK_FILE_NAME).is_file():
        with open(out_dir / LOCK_FILE_NAME) as f:
            try:
                fcntl.flock(f.fileno(), fcntl.LOCK_SH | fcntl.LOCK_NB)
            except BlockingIOError:
                raise _busy(out_dir, f.read().strip()) from None
    _refuse_outputs(out_dir)


def _raise_interrupted(signum: int, _frame) -> None:
    raise Interrupted(signal.Signals(signum).name, signum)


@contextlib.contextmanager
def stop_on_signals() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM raise Interrupted (in the main thread; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, _raise_interrupted) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
