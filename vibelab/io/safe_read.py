"""Reading a file that a folder's own records name: inside the folder, regular, bounded.

``details.json`` names its figures by a path relative to the output folder, and the
cache holds figures by key; both can be edited by hand. What such a record names is
read by :func:`read_inside` only: a relative path of plain components, opened one
component at a time relative to the folder with ``O_NOFOLLOW`` (a symbolic link
anywhere on the way is refused, so nothing outside the folder is reached), a regular
file (a FIFO, a device, ``/dev/zero`` are refused without blocking: the file is opened
``O_NONBLOCK`` and checked with ``fstat`` before a byte is read), at most ``max_bytes``
read, and, when asked, the format checked by its signature (a PNG starts with the
eight bytes of the PNG specification).

A path the caller itself chose (a cache entry, a run file to hash) is opened by
:func:`open_regular` / :func:`read_regular`: the same checks on one path, raising
:class:`NotRegularFile` (an ``OSError``) so that callers handle it with other I/O errors.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path, PurePosixPath

from ..errors import FileFormatError

__all__ = ["PNG_SIGNATURE", "MAX_FIGURE_BYTES", "NotRegularFile", "open_regular",
           "read_inside", "read_regular"]

#: The first eight bytes of every PNG file (PNG specification, section 5.2).
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

#: Largest figure vibelab reads back: a 150 dpi evidence figure is ~100 kB. [bytes]
MAX_FIGURE_BYTES = 16 * 1024 * 1024

_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_DIRECTORY = getattr(os, "O_DIRECTORY", 0)
_NONBLOCK = getattr(os, "O_NONBLOCK", 0)
_BINARY = getattr(os, "O_BINARY", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)


class NotRegularFile(OSError):
    """The path is a FIFO, a device, a socket, a folder or (when links are not followed)
    a symbolic link, or it is larger than accepted: never read (it may block or stream
    for ever)."""


def _file_kind(mode: int) -> str:
    return ("a folder" if stat.S_ISDIR(mode) else
            "a FIFO (named pipe)" if stat.S_ISFIFO(mode) else
            "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else
            "a socket" if stat.S_ISSOCK(mode) else
            "a symbolic link" if stat.S_ISLNK(mode) else "not a regular file")


def _read_bounded(fd: int, max_bytes: int) -> bytes:
    """Up to ``max_bytes + 1`` bytes from ``fd`` (one more than accepted shows that the
    file grew while read)."""
    chunks, total = [], 0
    while total <= max_bytes:
        chunk = os.read(fd, min(1 << 20, max_bytes + 1 - total))
        if not chunk:
            break
        chunks.append(chunk)
        total += len(chunk)
    return b"".join(chunks)


def open_regular(path, *, follow: bool = True) -> tuple[int, int]:
    """Open ``path`` for reading only if it is a regular file.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    follow : bool, optional
        False: a symbolic link is refused too (``O_NOFOLLOW``).

    Returns
    -------
    fd : int
        The open descriptor (the caller closes it).
    size : int
        The file's size at opening. [bytes]

    Raises
    ------
    NotRegularFile
        ``path`` is not a regular file (or is a link, with ``follow=False``).
    OSError
        It cannot be opened (e.g. ``FileNotFoundError``).

    Notes
    -----
    The open never blocks (``O_NONBLOCK``: a FIFO without a writer opens at once and is
    then refused by ``fstat`` on the open descriptor).
    """
    flags = os.O_RDONLY | _NONBLOCK | _CLOEXEC | _BINARY
    if not follow:
        flags |= _NOFOLLOW
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        if not follow and exc.errno == errno.ELOOP:
            raise NotRegularFile(errno.EINVAL, "is a symbolic link, not a regular file",
                                 os.fspath(path)) from None
        raise
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise NotRegularFile(errno.EINVAL, f"is {_file_kind(st.st_mode)}, not a "
                                 "regular file", os.fspath(path))
    except BaseException:
        os.close(fd)
        raise
    return fd, st.st_size


def read_regular(path, max_bytes: int, *, follow: bool = False) -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    max_bytes : int
        Largest size accepted [bytes]; a larger file is refused before it is read.
    follow : bool, optional
        True: a symbolic link is followed (default: refused).

    Returns
    -------
    bytes
        The file's content.

    Raises
    ------
    NotRegularFile
        Not a regular file (:func:`open_regular`), or larger than ``max_bytes``
        (``errno.EFBIG``), also when it grew while read.
    OSError
        It cannot be opened or read.
    """
    fd, size = open_regular(path, follow=follow)
    try:
        if size > max_bytes:
            raise NotRegularFile(errno.EFBIG, f"is larger than {max_bytes} bytes",
                                 os.fspath(path))
        data = _read_bounded(fd, max_bytes)
    finally:
        os.close(fd)
    if len(data) > max_bytes:  # grew while being read
        raise NotRegularFile(errno.EFBIG, f"is larger than {max_bytes} bytes",
                             os.fspath(path))
    return data


def _parts(rel) -> tuple[str, ...]:
    if not isinstance(rel, str | os.PathLike):
        raise FileFormatError(f"a file name must be a string, not {type(rel).__name__}",
                              hint="rerun vibelab identify to rewrite the folder's records")
    text = os.fspath(rel)
    if isinstance(text, bytes) or not text or "\x00" in text or "\\" in text:
        raise FileFormatError(f"{text!r} is not a relative file name",
                              hint="rerun vibelab identify to rewrite the folder's records")
    path = PurePosixPath(text)
    parts = tuple(p for p in path.parts if p != ".")
    if path.is_absolute() or not parts or any(p == ".." for p in parts):
        raise FileFormatError(f"{text!r} is not a path inside the folder",
                              hint="a figure is named relative to the output folder, "
                              "without '..'")
    return parts


def read_inside(root, rel, *, max_bytes: int = MAX_FIGURE_BYTES,
                signature: bytes | None = None) -> bytes:
    """The bytes of the regular file ``rel`` inside the folder ``root``.

    Parameters
    ----------
    root : str or os.PathLike
        The folder the file must be in (itself may be reached through a link).
    rel : str or os.PathLike
        The file, relative to ``root``, ``/``-separated, without ``..``.
    max_bytes : int, optional
        Largest size accepted [bytes]; a larger file is refused before it is read.
    signature : bytes, optional
        The bytes the file must start with (e.g. :data:`PNG_SIGNATURE`).

    Returns
    -------
    bytes
        The file's content.

    Raises
    ------
    FileFormatError
        ``rel`` is absolute, leaves ``root`` or is not a string; a component of it is a
        symbolic link or missing; the file is not a regular file (FIFO, device, folder),
        is larger than ``max_bytes``, or does not start with ``signature``.

    Notes
    -----
    Each component is opened with ``openat(dir_fd, name, O_NOFOLLOW)`` so that a link
    swapped in between a check and the open cannot redirect the read; the file itself
    is opened ``O_NONBLOCK`` (a FIFO with no writer would otherwise block the open) and
    checked with ``fstat`` on the open descriptor.
    """
    parts = _parts(rel)
    shown = Path(os.fspath(root)) / "/".join(parts)
    flags_dir = os.O_RDONLY | _DIRECTORY | _NOFOLLOW
    try:
        fd = os.open(os.fspath(root), os.O_RDONLY | _DIRECTORY)
    except OSError as exc:
        raise FileFormatError(f"cannot open the folder: {exc.strerror}", path=root) from None
    try:
        for name in parts[:-1]:
            try:
                nxt = os.open(name, flags_dir, dir_fd=fd)
            except OSError as exc:
                raise FileFormatError(
                    f"{name!r} is not a folder inside {os.fspath(root)} ({exc.strerror}; "
                    "links are not followed)", path=shown) from None
            os.close(fd)
            fd = nxt
        try:
            ffd = os.open(parts[-1], os.O_RDONLY | _NOFOLLOW | _NONBLOCK | _BINARY,
                          dir_fd=fd)
        except OSError as exc:
            raise FileFormatError(f"cannot be read ({exc.strerror}; links are not followed)",
                                  path=shown) from None
    finally:
        os.close(fd)
    try:
        info = os.fstat(ffd)
        if not stat.S_ISREG(info.st_mode):
            raise FileFormatError("is not a regular file (a FIFO, a device or a folder)",
                                  path=shown)
        if info.st_size > max_bytes:
            raise FileFormatError(f"is {info.st_size} bytes, more than the {max_bytes} "
                                  "accepted", path=shown)
        data = _read_bounded(ffd, max_bytes)
    finally:
        os.close(ffd)
    if len(data) > max_bytes:
        raise FileFormatError(f"grew beyond the {max_bytes} bytes accepted while read",
                              path=shown)
    if signature is not None and not data.startswith(signature):
        raise FileFormatError("is not the expected format (its first bytes are not the "
                              "file signature)", path=shown,
                              hint="rerun vibelab identify to draw the figure again")
    return data
