"""The one way vibelab writes a file: checked target, temporary file, fsync, rename.

Every file vibelab writes (data, figures, TOML, JSON, HTML, C headers) goes through
:func:`atomic_output` or one of the helpers built on it, so that

* no input of the running command is ever replaced: a target that resolves to a
  protected path (the command's data files, rig, manifest) is refused before anything is
  created;
* a crash or an error leaves the old file or the new one, never half of one: the data go
  to a temporary file in the target's folder, are flushed to disk, and the temporary file
  is renamed over the target (:func:`os.replace` is atomic within one file system);
* the temporary file is removed on any error, so nothing is left behind.

Inputs are protected in two ways, which combine: ``protect=`` on a call, and
:func:`protecting` around a block (the command line wraps each command in it with the
command's inputs, so every write inside is checked without passing paths around).

A folder of files (a simulated campaign) is written with :func:`staged_folder`: built
under a hidden name and swapped into place when complete, under :func:`folder_lock`,
so readers never see half a folder and two writers never mix their files.
"""

from __future__ import annotations

import contextvars
import os
import tempfile
from collections.abc import Iterable
from contextlib import contextmanager
from pathlib import Path

from ..errors import ParameterError

__all__ = [
    "atomic_output",
    "check_figure_target",
    "check_target",
    "create_private",
    "figure_format",
    "folder_lock",
    "protecting",
    "save_figure",
    "staged_folder",
    "write_bytes",
    "write_text",
]

_PROTECTED: contextvars.ContextVar[frozenset[Path]] = contextvars.ContextVar(
    "vibelab_protected_inputs", default=frozenset()
)


def _resolved(paths: Iterable) -> frozenset[Path]:
    out = set()
    for p in paths:
        if p is None:
            continue
        try:
            out.add(Path(os.fspath(p)).resolve())
        except (TypeError, ValueError, OSError):
            continue
    return frozenset(out)


@contextmanager
def protecting(paths: Iterable):
    """Refuse, inside the block, every write whose target resolves to one of ``paths``.

    Parameters
    ----------
    paths : iterable of str or os.PathLike
        The inputs of the work done inside the block (``None`` entries are ignored).
    """
    token = _PROTECTED.set(_PROTECTED.get() | _resolved(paths))
    try:
        yield
    finally:
        _PROTECTED.reset(token)


def check_target(path, *, protect: Iterable = ()) -> Path:
    """Check that ``path`` may be written, without creating anything.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    protect : iterable of str or os.PathLike, optional
        Further inputs that must not be replaced (besides those of :func:`protecting`).

    Returns
    -------
    pathlib.Path
        ``path`` as a :class:`~pathlib.Path`.

    Raises
    ------
    ParameterError
        The target is an input, a folder, in a folder that does not exist or cannot be
        written to.
    """
    path = Path(os.fspath(path))
    target = path.resolve()
    if target in (_PROTECTED.get() | _resolved(protect)):
        raise ParameterError(
            "refusing to write over an input of this command", path=path,
            hint="write to another path; vibelab never modifies its input files",
        )
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise ParameterError(
            "the folder to write into does not exist", path=path,
            hint="create the folder first",
        )
    if path.is_dir():
        raise ParameterError(
            "is a folder; cannot write a file over it", path=path,
            hint="give the path of a file inside it",
        )
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ParameterError(
            "cannot write into the folder (permission denied)", path=path,
            hint="write somewhere you may write",
        )
    return path


@contextmanager
def atomic_output(path, mode: str = "wb", *, protect: Iterable = ()):
    """Open a temporary file next to ``path``; on success it replaces ``path`` atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    mode : {"wb", "w"}
        Binary, or text (UTF-8, newlines as written).
    protect : iterable of str or os.PathLike, optional
        Inputs that must not be replaced (see :func:`check_target`).

    Yields
    ------
    file object
        The temporary file; it is flushed, fsynced and renamed over ``path`` when the
        block ends without an error, and removed otherwise (``path`` is left as it was).
    """
    path = check_target(path, protect=protect)
    folder = path.parent if str(path.parent) else Path(".")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:  # a read-only folder: the user's to fix, not a bug
        raise ParameterError(
            f"cannot write into the folder ({exc.strerror or exc})", path=path,
            hint="write somewhere you may write",
        ) from None
    try:
        kwargs = {} if "b" in mode else {"encoding": "utf-8", "newline": ""}
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        # mkstemp makes the file 0600; give it the mode a plain open() would
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_text(path, text: str, *, protect: Iterable = ()) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; see :func:`atomic_output`.

    Parameters
    ----------
    path : str or os.PathLike
        Target file.
    text : str
        The content, written as UTF-8.
    protect : iterable of str or os.PathLike, optional
        Inputs that must not be replaced.
    """
    return write_bytes(path, text.encode("utf-8"), protect=protect)


def write_bytes(path, data: bytes, *, protect: Iterable = ()) -> Path:
    """Write ``data`` to ``path`` atomically; see :func:`atomic_output`.

    Parameters
    ----------
    path : str or os.PathLike
        Target file.
    data : bytes
        The content.
    protect : iterable of str or os.PathLike, optional
        Inputs that must not be replaced.
    """
    with atomic_output(path, "wb", protect=protect) as fh:
        fh.write(data)
    return Path(path)


def save_figure(fig, path, *, protect: Iterable = (), **savefig_kwargs) -> Path:
    """Save a matplotlib figure to ``path`` atomically, in the format its suffix names.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or os.PathLike
        Target file; its suffix (``.png``, ``.svg``, ``.pdf`` ...) chooses the format.
    protect : iterable of str or os.PathLike, optional
        Inputs that must not be replaced.
    **savefig_kwargs
        Passed to :meth:`matplotlib.figure.Figure.savefig` (e.g. ``dpi``).

    Raises
    ------
    ParameterError
        An image suffix matplotlib cannot write, or a target :func:`check_target` refuses.
    """
    path = Path(os.fspath(path))
    fmt = path.suffix.lower().lstrip(".")
    supported = fig.canvas.get_supported_filetypes()
    if fmt not in supported:
        raise ParameterError(
            f"cannot write a figure as {path.suffix or 'a file without a suffix'!r}",
            path=path, hint="use one of " + ", ".join(f".{k}" for k in sorted(supported)),
        )
    with atomic_output(path, "wb", protect=protect) as fh:
        fig.savefig(fh, format=fmt, **savefig_kwargs)
    return path


def figure_format(path) -> str:
    """The image format the suffix of ``path`` names, checked before any figure is drawn.

    Parameters
    ----------
    path : str or os.PathLike
        Target of a figure (``.png``, ``.svg``, ``.pdf`` ...).

    Returns
    -------
    str
        The format, e.g. ``"png"``.

    Raises
    ------
    ParameterError
        The suffix names no format matplotlib can write.
    """
    from matplotlib.backend_bases import FigureCanvasBase

    path = Path(os.fspath(path))
    fmt = path.suffix.lower().lstrip(".")
    supported = FigureCanvasBase.get_supported_filetypes()
    if fmt not in supported:
        raise ParameterError(
            f"cannot write a figure as {path.suffix or 'a file without a suffix'!r}",
            path=path, hint="use one of " + ", ".join(f".{k}" for k in sorted(supported)),
        )
    return fmt


def check_figure_target(path, *, protect: Iterable = ()) -> Path:
    """:func:`check_target` and :func:`figure_format` together: a figure path may be written.

    Commands call it before their work, so a bad ``--plot`` costs nothing.

    Parameters
    ----------
    path : str or os.PathLike
        Target file.
    protect : iterable of str or os.PathLike, optional
        Inputs that must not be replaced.
    """
    figure_format(path)
    return check_target(path, protect=protect)


def _lock_path(folder: Path) -> Path:
    return folder.parent / f".{folder.name}.lock"


@contextmanager
def folder_lock(path):
    """Hold an exclusive lock on the folder ``path`` for the block; refuse a second writer.

    The lock is :func:`fcntl.flock` on the hidden file ``.<name>.lock`` next to the folder
    (not inside it, so the folder itself may be replaced while the lock is held). The
    kernel releases it when the holder exits, however it exits, so a killed writer never
    leaves a stale lock; the file stays (removing a lock file races with the next
    writer) and holds the pid of the last holder.

    Parameters
    ----------
    path : str or os.PathLike
        The folder to be written (it need not exist; its parent must).

    Raises
    ------
    ParameterError
        Another process holds the lock, or the parent folder cannot be written to.

    Notes
    -----
    Where :mod:`fcntl` does not exist (Windows) the block runs without a lock.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield None
        return

    folder = Path(os.fspath(path))
    lock = _lock_path(folder)
    umask = os.umask(0)
    os.umask(umask)
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o666 & ~umask)
    except OSError as exc:
        raise ParameterError(
            f"cannot write into the folder that holds it ({exc.strerror or exc})",
            path=folder, hint="write somewhere you may write",
        ) from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            other = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
            who = f" (pid {other})" if other.isdigit() else ""
            raise ParameterError(
                f"another process{who} is writing this folder", path=folder,
                hint="wait until it has finished, or write to another folder",
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode("ascii"), 0)
        yield lock
    finally:
        os.close(fd)  # releases the lock


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False if unsupported."""
    import ctypes
    import sys

    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    renameat2.argtypes = (ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                          ctypes.c_uint)
    ok = renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0
    return ok


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextmanager
def staged_folder(path, *, protect: Iterable = ()):
    """Build a folder under a hidden name next to ``path``; on success it replaces ``path``.

    A reader of ``path`` sees the old folder or the complete new one, never a folder
    being written: the block writes into the staging folder ``.<name>.staging-XXXX``
    and, when it ends without an error, the staging folder takes the place of ``path``
    (swapped in one atomic ``renameat2(RENAME_EXCHANGE)`` where Linux offers it, else
    two renames) and the old folder is removed. :func:`folder_lock` is held for the whole
    block, so a second writer of the same folder is refused. On an error the staging
    folder is removed; staging folders that killed writers left behind are removed
    when the next writer takes the lock.

    Parameters
    ----------
    path : str or os.PathLike
        The folder to write. Its parent is created if missing.
    protect : iterable of str or os.PathLike, optional
        Inputs that must not be replaced (besides those of :func:`protecting`).

    Yields
    ------
    pathlib.Path
        The staging folder to write into.

    Raises
    ------
    ParameterError
        ``path`` is an input or a file, its parent cannot be written to, or another
        process is writing it.
    """
    import shutil

    given = Path(os.fspath(path))
    folder = given.resolve()  # "." and "x/.." have no name to stage under; a symlink stays
    if folder in (_PROTECTED.get() | _resolved(protect)):
        raise ParameterError(
            "refusing to write over an input of this command", path=folder,
            hint="write to another path; vibelab never modifies its input files",
        )
    if folder.exists() and not folder.is_dir():
        raise ParameterError("is a file, not a folder", path=given,
                             hint="give a new or existing folder")
    cwd = Path.cwd().resolve()
    if folder == cwd or folder in cwd.parents:
        # replacing it would leave this process (and the user's shell) in a removed folder
        raise ParameterError("is the current folder or holds it; the folder is replaced whole",
                             path=given, hint="run the command from outside that folder")
    parent = folder.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError(f"cannot create the folder ({exc.strerror or exc})", path=given,
                             hint="write somewhere you may write") from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ParameterError(
            "cannot write into the folder that holds it (permission denied)", path=given,
            hint="write somewhere you may write",
        )
    with folder_lock(folder):
        for stale in list(parent.glob(f".{folder.name}.staging-*")):
            shutil.rmtree(stale, ignore_errors=True)  # left by a killed writer
        stage = Path(tempfile.mkdtemp(prefix=f".{folder.name}.staging-", dir=parent))
        try:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(stage, 0o777 & ~umask)
            yield stage
            _fsync_dir(stage)
            if folder.exists() and _exchange(stage, folder):
                shutil.rmtree(stage)  # now the old folder
            else:
                if folder.exists():
                    old = Path(tempfile.mkdtemp(prefix=f".{folder.name}.staging-old-",
                                                dir=parent))
                    os.replace(folder, old)  # an empty directory is replaced
                    os.rename(stage, folder)
                    shutil.rmtree(old)
                else:
                    os.rename(stage, folder)
            _fsync_dir(parent)
        except BaseException:
            shutil.rmtree(stage, ignore_errors=True)
            raise


def create_private(path, data: bytes) -> bool:
    """Create ``path`` holding ``data``, readable by its owner only, unless it exists.

    For a secret (a key) that must never be replaced once made: the data go to a
    temporary file (mode 0600) in the same folder, are flushed to disk, and the file is
    hard-linked to ``path``, which fails if ``path`` exists, so two processes making it at
    once keep one of the two, whole. On a file system without hard links ``path`` is
    created with ``O_EXCL`` instead. The folder is created (mode 0700) if missing.

    Parameters
    ----------
    path : str or os.PathLike
        The file to create.
    data : bytes
        Its content.

    Returns
    -------
    bool
        True when this call created it, False when it existed already.

    Raises
    ------
    OSError
        The folder or the file cannot be made.
    """
    path = Path(os.fspath(path))
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:  # mkstemp: mode 0600
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        try:
            os.link(tmp, path)  # atomic, and never over a file another process made
            return True
        except FileExistsError:
            return False
        except OSError:  # no hard links here: an exclusive create
            try:
                fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
            except FileExistsError:
                return False
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
            return True
    finally:
        os.unlink(tmp)
