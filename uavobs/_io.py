"""Atomic file writes: a crash never leaves a half-written file under the final name."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable, Mapping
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
    atomic_write_files({os.fspath(path): data})


_TEMPORARY_EXTRA = len("..") + 8 + len(".tmp")
"""Bytes a temporary's name adds to its target's (".<target>." + 8 random + ".tmp")."""


def _path_limit(path: str, key: str, default: int) -> int:
    """``os.pathconf`` of the nearest existing folder above ``path`` (``default`` when the
    system does not say)."""
    folder = os.path.dirname(path)
    while folder and not os.path.isdir(folder):
        parent = os.path.dirname(folder)
        if parent == folder:
            break
        folder = parent
    try:
        value = os.pathconf(folder or os.curdir, key)
    except (OSError, ValueError):
        return default
    return default if value is None or value <= 0 else int(value)


def check_not_folders(paths: Iterable[str | os.PathLike], name: str | None = None) -> None:
    """Refuse target paths that cannot be written as `atomic_write_files` writes them, before
    any work is done for them (ValueError; ``name``, the option or argument the paths come
    from, leads the message): a path that is a folder, and a path whose temporary file
    (beside it, with a name `_TEMPORARY_EXTRA` bytes longer) would exceed the file system's
    file-name or path length (NAME_MAX, PATH_MAX), which would otherwise fail only at the
    write, after the work."""
    lead = f"{name}: " if name else ""
    for path in paths:
        path = os.fspath(path)
        if os.path.isdir(path):
            raise ValueError(f"{lead}cannot write {path}: a folder has that name")
        full = os.path.abspath(path)
        name_max = _path_limit(full, "PC_NAME_MAX", 255)
        parts = [p for p in full.split(os.sep) if p]
        for i, part in enumerate(parts):
            size = len(os.fsencode(part)) + (_TEMPORARY_EXTRA if i == len(parts) - 1 else 0)
            if size > name_max:
                raise ValueError(
                    f"{lead}cannot write {path}: the name {part!r} is too long "
                    f"({size} bytes with its temporary file's; the file system allows "
                    f"{name_max})"
                )
        path_max = _path_limit(full, "PC_PATH_MAX", 4096)
        size = len(os.fsencode(full)) + _TEMPORARY_EXTRA
        if size >= path_max:  # PATH_MAX counts the terminating NUL
            raise ValueError(
                f"{lead}cannot write {path}: the path is too long ({size} bytes as an "
                f"absolute path with its temporary file's name; the file system allows "
                f"{path_max - 1})"
            )


def atomic_write_files(files: Mapping[str, bytes | str], remove_stale: bool = False) -> None:
    """Write several files as one set: no file is ever half written under its name, and an
    error or a catchable signal leaves either the old set or the new one.

    Each file is first written to a hidden temporary file beside its target and synced;
    only when all are written are they renamed into place, one rename after the other with
    SIGINT (Ctrl-C) and SIGTERM (``kill``, ``timeout``, a cluster's pre-emption) held back,
    so a kill or an error while writing leaves the old files (if any) as they were; the
    folders are then synced (POSIX), so that the renames outlive a power loss. What this
    cannot rule out: a SIGKILL in the microseconds between two renames, a power loss before
    the folder sync returns (where the file system refuses it, before it flushes), or a
    rename failing part-way, leaves some members new and the others old (each whole).
    The renames hold a lock on their folders (`_folders_locked`), so two processes writing
    sets into the same folder land one whole set after the other.
    A target that is a folder is refused before anything is written. With ``remove_stale``
    (the CLI's and the report's outputs; a sweep removes its cells' own when it starts,
    rather than scanning its folder at every save), temporaries of these targets that a
    killed write left more than `STALE_TEMPORARY_S` ago are removed first. ``str`` values
    are written as UTF-8.
    """
    targets = {
        os.fspath(p): (v.encode("utf-8") if isinstance(v, str) else v) for p, v in files.items()
    }
    check_not_folders(targets)
    staged: list[tuple[str, str]] = []
    folders: dict[str, None] = {}
    try:
        for path, data in targets.items():
            folder = os.path.dirname(os.path.abspath(path))
            os.makedirs(folder, exist_ok=True)
            folders[folder] = None
            if remove_stale:
                _remove_stale_temporaries(path)
            # hidden, and ending in ".tmp" rather than the final suffix, so that a file left by a
            # kill is never mistaken for a result (e.g. by a "*.json" glob)
            try:
                fd, tmp = tempfile.mkstemp(
                    dir=folder, prefix=f".{os.path.basename(path)}.", suffix=".tmp"
                )
            except OSError as exc:  # name the target, not the temporary (read-only folder)
                raise OSError(exc.errno, exc.strerror, path) from exc
            staged.append((tmp, path))
            try:
                # the descriptor is owned by the file object first, so that a chmod the file
                # system refuses closes it too (it stayed open, one per failed save)
                with os.fdopen(fd, "wb") as fh:
                    os.chmod(tmp, 0o666 & ~_UMASK)
                    fh.write(data)
                    fh.flush()
                    os.fsync(fh.fileno())
            except OSError as exc:
                if exc.filename is not None:
                    raise
                # a write's error (a full disk, a quota) carries no file name: name the target
                raise OSError(exc.errno, exc.strerror, path) from exc
        with _folders_locked(folders), _signals_held():
            while staged:
                tmp, path = staged[0]
                os.replace(tmp, path)
                staged.pop(0)
        for folder in folders:
            _sync_folder(folder)
    finally:
        for tmp, _ in staged:
            if os.path.exists(tmp):
                os.unlink(tmp)


STALE_TEMPORARY_S = 3600.0
"""Age [s] after which `atomic_write_files` takes a hidden temporary of one of its targets
for one a killed write left behind (a live write renames its temporaries within seconds)."""


_TEMPFILE_CHARACTERS = frozenset("abcdefghijklmnopqrstuvwxyz0123456789_")
"""The characters of tempfile's random names (``tempfile._RandomNameSequence``)."""


def temporary_target(name: str) -> str | None:
    """The file name whose temporary ``name`` is, if it has the form `atomic_write_files`
    gives its temporaries (".<target>." + tempfile's 8 random characters + ".tmp"), else
    None. (mkstemp makes regular files only: a caller also takes a link for someone else's.)"""
    if not (name.startswith(".") and name.endswith(".tmp")):
        return None
    target, _, random = name[1:-4].rpartition(".")
    if not target or len(random) != 8 or not set(random) <= _TEMPFILE_CHARACTERS:
        return None
    return target


def _remove_stale_temporaries(path: str) -> None:
    """Remove ".<name>.<random>.tmp" files beside ``path`` (of its name) older than
    `STALE_TEMPORARY_S`: what a SIGKILL during an earlier write of it left."""
    import time

    folder, name = os.path.split(os.path.abspath(path))
    cutoff = time.time() - STALE_TEMPORARY_S
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return
    for entry in entries:
        # a link or another name is someone else's
        if temporary_target(entry.name) == name:
            try:
                if entry.is_file(follow_symlinks=False):
                    if entry.stat(follow_symlinks=False).st_mtime < cutoff:
                        os.unlink(entry.path)
            except OSError:
                pass


class _folders_locked:
    """Hold an exclusive ``flock`` on each folder (sorted, so that two writers cannot wait
    on each other) for the block: two processes renaming sets into the same folder (two
    ``simulate`` runs with one ``--out``) then land one whole set after the other, rather
    than interleaving their files. Advisory, between writers that take it; where a folder
    cannot be opened or locked (no ``fcntl``, a file system without flock), no lock."""

    def __init__(self, folders: Iterable[str]) -> None:
        self.folders = sorted(set(folders))
        self.fds: list[int] = []

    def __enter__(self) -> _folders_locked:
        try:
            import fcntl
        except ImportError:  # not POSIX
            return self
        flag = getattr(os, "O_DIRECTORY", 0)
        for folder in self.folders:
            try:
                fd = os.open(folder, os.O_RDONLY | flag)
            except OSError:
                continue
            try:
                fcntl.flock(fd, fcntl.LOCK_EX)
            except OSError:
                os.close(fd)
                continue
            except BaseException:  # a Ctrl-C while waiting: release what is held
                os.close(fd)
                self.__exit__()
                raise
            self.fds.append(fd)
        return self

    def __exit__(self, *exc: object) -> None:
        while self.fds:
            os.close(self.fds.pop())  # closing the last descriptor releases its flock


def _sync_folder(folder: str) -> None:
    """fsync a folder, so that the renames into it are on disk (POSIX; elsewhere, or where
    the file system refuses, a no-op)."""
    flag = getattr(os, "O_DIRECTORY", None)
    if flag is None:
        return
    try:
        fd = os.open(folder, os.O_RDONLY | flag)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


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
