"""Output files, safely: checked before a run starts, written atomically, never over a device,
a link, a read-only file or one of the command's own inputs.

:func:`check_output_path` is called before any work, so a bad ``--out`` costs nothing; it refuses
a folder, a device (/dev/full), a pipe or a socket, a symbolic link (a write would replace the
link, or through it another file), and a read-only file (no write permission bit: even root
does not replace it). :func:`check_not_input` refuses an output that is one of the inputs
(the same file, also through a hard link). :func:`input_problem` says why a file cannot be read
(missing, a folder, a pipe, a device) before anything opens it.
:func:`atomic_write` writes a temporary file in the target's own folder, flushes it to disk
(``fsync``), then renames it over the target (``os.replace``, atomic on POSIX): a reader sees
the old file or the new one, never half of one; an interrupted or failed write (disk full,
Ctrl-C) removes the temporary file. :func:`atomic_write_all` does so for several files at once:
all are written before any is renamed, so a failure leaves every one as it was. A new file gets
the usual permissions (0o666 without the umask bits), not mkstemp's 0o600; a replaced one keeps
its own.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import BinaryIO

from .exceptions import OutputFileError

#: a file name: text, or a path object (pathlib.Path, os.PathLike)
PathInput = str | os.PathLike[str]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _text(path: object) -> str:
    try:
        text = os.fspath(path) if isinstance(path, (str, os.PathLike)) else None
    except TypeError:  # a __fspath__ that fails
        text = None
    if not isinstance(text, str):
        raise OutputFileError(
            f"an output path must be a file name (str or pathlib.Path), got {type(path).__name__} {path!r:.80}"
        )
    return text


def check_output_path(path: PathInput, what: str = "output file") -> Path:
    """The target of ``what`` if it can be written: a name that is not empty, in a folder that
    exists and is writable, and either absent or a regular file (not a folder, a device such as
    /dev/full, a pipe or a socket). Raises :class:`OutputFileError` otherwise."""
    text = _text(path)
    if not text.strip():
        raise OutputFileError(f"{what} name is empty; give a file name", text)
    if "\0" in text:
        raise OutputFileError(f"{what} name contains a NUL character", text)
    target = Path(text)
    folder = target.parent
    try:
        if target.is_symlink():
            raise OutputFileError(
                f"{what} {text} is a symbolic link (to {os.readlink(target)}): writing would replace the link, not "
                "what it points to; give the name of a regular file, or remove the link",
                text,
            )
        if target.exists():
            mode = target.stat().st_mode
            if stat.S_ISDIR(mode):
                raise OutputFileError(f"{what} {text} is a folder; give a file name", text)
            if not stat.S_ISREG(mode):
                raise OutputFileError(
                    f"{what} {text} is not a regular file (a device, pipe or socket); give the name of a regular file",
                    text,
                )
            if not (mode & 0o222 and os.access(target, os.W_OK)):
                raise OutputFileError(
                    f"{what} {text} is read-only (mode {stat.S_IMODE(mode):o}): it is not replaced; give another "
                    "name, or make it writable",
                    text,
                )
        if not folder.is_dir():
            raise OutputFileError(f"folder {folder} of {what} {text} does not exist", text)
        if not os.access(folder, os.W_OK | os.X_OK):
            raise OutputFileError(f"folder {folder} of {what} {text} is not writable", text)
    except OSError as e:  # a name too long, a loop of links, ...
        raise OutputFileError(f"{what} {text[:200]} cannot be used: {e.strerror or e}", text) from e
    return target


def check_output_folder(path: PathInput, what: str = "output folder") -> Path:
    """A folder that exists and is writable, or can be created (its nearest existing ancestor is a
    writable folder). Nothing is created here."""
    text = _text(path)
    if not text.strip():
        raise OutputFileError(f"{what} name is empty; give a folder name", text)
    folder = Path(text)
    try:
        probe = folder
        while not probe.exists():
            if probe.is_symlink():
                raise OutputFileError(f"{what} {text}: {probe} is a broken link", text)
            probe = probe.parent
        if not probe.is_dir():
            raise OutputFileError(f"{what} {text}: {probe} exists and is not a folder", text)
        if not os.access(probe, os.W_OK | os.X_OK):
            raise OutputFileError(f"{what} {text}: folder {probe} is not writable", text)
    except OSError as e:
        raise OutputFileError(f"{what} {text[:200]} cannot be used: {e.strerror or e}", text) from e
    return folder


def check_not_input(path: PathInput, inputs: dict, what: str = "output file") -> None:
    """Refuse an output ``path`` that is one of ``inputs`` ({description: path}; None or a missing
    file is skipped): the same file, by name, through a link, or as a hard link. An
    :class:`OutputFileError` names the input."""
    text = _text(path)
    for label, source in inputs.items():
        if source is None:
            continue
        try:
            same = os.path.samefile(text, source)
        except (OSError, TypeError, ValueError):  # either one missing, or not a name
            same = False
        if same:
            raise OutputFileError(
                f"{what} {text} is {label}, an input of this command: it would be written over; give another name",
                text,
            )


def input_problem(path: PathInput) -> str | None:
    """Why ``path`` cannot be read as an input file, in words ("does not exist", "is a folder",
    "is a pipe (FIFO)", ...), or None for a regular file (also through a link). Checked before
    opening: opening a FIFO waits for a writer for ever."""
    try:
        text = os.fspath(path)
        info = os.stat(text)
    except FileNotFoundError:
        return "is a broken link" if os.path.islink(text) else "does not exist"
    except (OSError, TypeError, ValueError) as e:  # a name too long, a loop of links, a NUL
        return f"cannot be looked up ({getattr(e, 'strerror', None) or e})"
    mode = info.st_mode
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "is a folder, not a file"
    if stat.S_ISFIFO(mode):
        return "is a pipe (FIFO), not a regular file"
    if stat.S_ISSOCK(mode):
        return "is a socket, not a regular file"
    return "is a device, not a regular file"


def _new_mode(target: Path) -> int:
    """The permissions of the file that replaces ``target``: its own, or a new file's."""
    try:
        return stat.S_IMODE(target.stat().st_mode)
    except FileNotFoundError:
        return 0o666 & ~_umask()


def _write_temporary(target: Path, write: Callable[[BinaryIO], object], what: str) -> str:
    """A temporary file next to ``target``, filled by ``write``, flushed, synced and given the
    final permissions; its name. Removed again if anything fails."""
    folder = str(target.parent)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=folder)
    except OSError as e:
        raise OutputFileError(
            f"cannot create a file in {folder} for {what} {target}: {e.strerror or e}", str(target)
        ) from e
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, _new_mode(target))
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return tmp


def atomic_write(path: PathInput, write: Callable[[BinaryIO], object], what: str = "output file") -> Path:
    """Write a file atomically: ``write(handle)`` fills a binary temporary file in the same folder,
    which is flushed, fsynced and renamed over ``path``. On any failure (including
    KeyboardInterrupt) the temporary file is removed and ``path`` is left as it was; OS errors
    (disk full, read-only file system) become :class:`OutputFileError`."""
    return atomic_write_all([(path, write)], what)[0]


def atomic_write_all(
    files: Sequence[tuple[PathInput, Callable[[BinaryIO], object]]], what: str = "output file"
) -> list[Path]:
    """Write several files as one: ``files`` is a list of (path, write); every target is checked
    (:func:`check_output_path`), every temporary file written and synced, and only then is each
    renamed over its target. A failure before the renames (a full disk, an error in a ``write``,
    Ctrl-C) removes the temporary files and leaves every target as it was."""
    targets = [check_output_path(path, what) for path, _ in files]
    resolved = [t.parent.resolve() / t.name for t in targets]
    if len(set(resolved)) < len(resolved):
        raise OutputFileError(f"{what}: the same file is named twice in {[str(t) for t in targets]}")
    temporary: list[str] = []
    current = targets[0] if targets else Path()
    try:
        for target, (_, write) in zip(targets, files, strict=True):
            current = target
            temporary.append(_write_temporary(target, write, what))
        for target in targets:  # still absent or regular (not replaced by a device or a link meanwhile)
            check_output_path(target, what)
        for tmp, target in zip(temporary, targets, strict=True):
            current = target
            os.replace(tmp, target)
    except BaseException as e:
        for tmp in temporary:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        if isinstance(e, OSError) and not isinstance(e, OutputFileError):
            reason = "the disk is full" if e.errno in (errno.ENOSPC, errno.EDQUOT) else (e.strerror or str(e))
            raise OutputFileError(f"could not write {what} {current}: {reason}", str(current)) from e
        raise
    return targets


def atomic_write_text(path: PathInput, text: str, what: str = "output file") -> Path:
    """:func:`atomic_write` of a UTF-8 text."""
    data = text.encode("utf-8")
    return atomic_write(path, lambda handle: handle.write(data), what)
