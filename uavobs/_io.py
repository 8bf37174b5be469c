"""Atomic file writes: a crash never leaves a half-written file under the final name."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from typing import Any


def _read_umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# read once at import: os.umask can only be read by setting it, which is not thread-safe
_UMASK = _read_umask()


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename
    (`atomic_write_files` with one file)."""
    atomic_write_files({path: data})


def check_not_folders(paths: Iterable[str | os.PathLike], name: str | None = None) -> None:
    """Refuse target paths that are folders, before any work is done for them (ValueError;
    ``name``, the option or argument the paths come from, leads the message)."""
    for path in paths:
        path = os.fspath(path)
        if os.path.isdir(path):
            lead = f"{name}: " if name else ""
            raise ValueError(f"{lead}cannot write {path}: a folder has that name")


def atomic_write_files(files: dict[str, bytes | str]) -> None:
    """Write several files as one set: every file lands complete, or none is touched.

    Each file is first written to a hidden temporary file beside its target and synced;
    only when all are written are they renamed into place, one rename after the other with
    SIGINT (Ctrl-C) and SIGTERM (``kill``, ``timeout``, a cluster's pre-emption) held back,
    so a kill or an error while writing leaves the old files (if any) as they were, and no
    mix of old and new members. A target that is a folder is
    refused before anything is written. ``str`` values are written as UTF-8.
    """
    targets = {
        os.fspath(p): (v.encode("utf-8") if isinstance(v, str) else v) for p, v in files.items()
    }
    check_not_folders(targets)
    staged: list[tuple[str, str]] = []
    try:
        for path, data in targets.items():
            folder = os.path.dirname(os.path.abspath(path))
            os.makedirs(folder, exist_ok=True)
            # hidden, and ending in ".tmp" rather than the final suffix, so that a file left by a
            # kill is never mistaken for a result (e.g. by a "*.json" glob)
            fd, tmp = tempfile.mkstemp(
                dir=folder, prefix=f".{os.path.basename(path)}.", suffix=".tmp"
            )
            staged.append((tmp, path))
            try:
                os.chmod(tmp, 0o666 & ~_UMASK)
                with os.fdopen(fd, "wb") as fh:
                    fh.write(data)
                    fh.flush()
                    os.fsync(fh.fileno())
            except OSError as exc:
                if exc.filename is not None:
                    raise
                # a write's error (a full disk, a quota) carries no file name: name the target
                raise OSError(exc.errno, exc.strerror, path) from exc
        with _signals_held():
            while staged:
                tmp, path = staged[0]
                os.replace(tmp, path)
                staged.pop(0)
    finally:
        for tmp, _ in staged:
            if os.path.exists(tmp):
                os.unlink(tmp)


class _signals_held:
    """Hold SIGINT and SIGTERM back for the block; one that arrives meanwhile is acted on
    (with the handler that was in place) when the block ends.

    Done with Python-level handlers, not a signal mask: a process-directed signal goes to
    any thread that does not block it, so masking it in the main thread alone does not
    hold it back once numpy, matplotlib or joblib have started threads. Python handlers
    can only be set in the main thread; elsewhere this is a no-op.
    """

    def __enter__(self) -> None:
        import signal
        import threading

        self._old: dict[int, Any] = {}
        self._caught: list[int] = []
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._defer)

    def _defer(self, signum: int, frame: object) -> None:
        self._caught.append(signum)

    def __exit__(self, *exc: object) -> None:
        import signal

        for sig, handler in self._old.items():
            signal.signal(sig, signal.SIG_DFL if handler is None else handler)
        if not self._caught:
            return
        signum = self._caught[0]
        handler = self._old.get(signum)
        if callable(handler):
            handler(signum, None)  # e.g. Python's SIGINT handler raises KeyboardInterrupt
        elif handler in (None, signal.SIG_DFL):
            os.kill(os.getpid(), signum)  # the default action, now that the set is whole
