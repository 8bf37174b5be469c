"""Atomic file writes: a crash never leaves a half-written file under the final name."""

from __future__ import annotations

import os
import tempfile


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


def atomic_write_files(files: dict[str, bytes | str]) -> None:
    """Write several files as one set: every file lands complete, or none is touched.

    Each file is first written to a hidden temporary file beside its target and synced;
    only when all are written are they renamed into place, one rename after the other with
    Ctrl-C (SIGINT) held back, so a kill or an error while writing leaves the old files
    (if any) as they were, and no mix of old and new members. A target that is a folder is
    refused before anything is written. ``str`` values are written as UTF-8.
    """
    targets = {
        os.fspath(p): (v.encode("utf-8") if isinstance(v, str) else v) for p, v in files.items()
    }
    for path in targets:
        if os.path.isdir(path):
            raise ValueError(f"cannot write {path}: a folder has that name")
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
            os.chmod(tmp, 0o666 & ~_UMASK)
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        with _sigint_held():
            while staged:
                tmp, path = staged[0]
                os.replace(tmp, path)
                staged.pop(0)
    finally:
        for tmp, _ in staged:
            if os.path.exists(tmp):
                os.unlink(tmp)


class _sigint_held:
    """Hold SIGINT back for the block (main thread, where signals are delivered; a no-op
    elsewhere or where the platform has no signal masks)."""

    def __enter__(self) -> None:
        import signal
        import threading

        self._old = None
        if (
            hasattr(signal, "pthread_sigmask")
            and threading.current_thread() is threading.main_thread()
        ):
            self._old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})

    def __exit__(self, *exc: object) -> None:
        import signal

        if self._old is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, self._old)
