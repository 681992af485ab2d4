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
so readers never see half a folder and two writers never mix their files. Every file
written into the staging folder is listed in its :data:`WRITTEN_LIST` before it is
created, so vibelab can tell the files it wrote from a user's: it writes only into a
new or empty folder or one that holds nothing but what vibelab wrote, and it deletes
only the files it listed (a staging folder a killed writer left with anything else in
it is left alone, with a warning).
"""

from __future__ import annotations

import contextvars
import os
import re
import tempfile
import warnings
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
    "foreign_files",
    "protecting",
    "save_figure",
    "staged_folder",
    "write_bytes",
    "write_text",
    "WRITTEN_LIST",
]

#: Name of the list, inside a folder built by :func:`staged_folder`, of the files vibelab
#: wrote into it (one path relative to the folder per line, each added before the file
#: is created): what tells vibelab's files from a user's.
WRITTEN_LIST = ".vibelab-written"

#: First line of :data:`WRITTEN_LIST`.
_WRITTEN_HEADER = "# files vibelab wrote into this folder (vibelab.io.output.staged_folder)\n"

#: The temporary file of :func:`atomic_output` for a target ``name``: ``.name.XXXXXXXX.tmp``.
_TEMP_FILE = re.compile(r"^\.(?P<name>.+)\.[A-Za-z0-9_]{8}\.tmp$")

#: The staging folders being written by this process: resolved path -> its written list.
_STAGES: contextvars.ContextVar[dict | None] = contextvars.ContextVar(
    "vibelab_staging_folders", default=None
)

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
    _note_written(path)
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


def _note_written(path: Path) -> None:
    """Add ``path`` to the written list of the staging folder it is in, if any."""
    stages = _STAGES.get()
    if not stages:
        return
    try:
        parent = path.parent.resolve()
    except OSError:
        return
    for stage, listing in stages.items():
        if parent == stage or stage in parent.parents:
            rel = (parent / path.name).relative_to(stage).as_posix()
            with open(listing, "a", encoding="utf-8") as fh:
                fh.write(rel + "\n")
            return


def _written(folder: Path) -> set[str]:
    """The paths the written list of ``folder`` names (empty: no list, or not vibelab's)."""
    listing = folder / WRITTEN_LIST
    try:
        if listing.is_symlink() or not listing.is_file():
            return set()
        with open(listing, encoding="utf-8", errors="replace") as fh:
            if fh.readline() != _WRITTEN_HEADER:
                return set()
            text = fh.read(64 << 20)  # a list of a million files is 64 MB at most
    except OSError:
        return set()
    # only paths inside the folder: a hand-edited list cannot point anywhere else
    return {line for line in text.split("\n")
            if line and not line.startswith("/") and ".." not in line.split("/")}


def _entries(folder: Path, prefix: str = ""):
    """Relative paths of the files (and empty folders, with a trailing ``/``) below
    ``folder``; symbolic links are entries, never followed."""
    try:
        items = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError:
        return
    for item in items:
        rel = prefix + item.name
        if item.is_dir(follow_symlinks=False):
            before = yield from _count(_entries(Path(item.path), rel + "/"))
            if not before:
                yield rel + "/"
        else:
            yield rel


def _count(gen):
    """Re-yield ``gen`` and return how many items it yielded."""
    n = 0
    for item in gen:
        n += 1
        yield item
    return n


def _is_owned(rel: str, owned: set[str]) -> bool:
    if rel in owned or rel == WRITTEN_LIST:
        return True
    head, _, name = rel.rpartition("/")
    m = _TEMP_FILE.match(name)  # a temporary file atomic_output left for an owned target
    return m is not None and (f"{head}/{m['name']}" if head else m["name"]) in owned


def foreign_files(folder, owned: Iterable = ()) -> list[str]:
    """The files in ``folder`` that vibelab did not write: what it must never move or delete.

    A file is vibelab's when the folder's :data:`WRITTEN_LIST` names it (a folder built
    by :func:`staged_folder`), when ``owned`` names it, or when it is the temporary
    file (``.NAME.XXXXXXXX.tmp``) of a write of such a file that was killed.

    Parameters
    ----------
    folder : str or os.PathLike
        The folder (a missing one holds nothing).
    owned : iterable of str, optional
        Further paths, relative to ``folder`` with ``/``, that count as vibelab's (e.g.
        the files a manifest vibelab wrote before it kept a written list).

    Returns
    -------
    list of str
        The other entries, relative to ``folder``, sorted (an empty folder that nothing
        owns ends in ``/``; symbolic links are entries, never followed).
    """
    folder = Path(os.fspath(folder))
    if not folder.is_dir() or folder.is_symlink():
        return []
    mine = _written(folder) | set(owned)
    return [rel for rel in _entries(folder) if not _is_owned(rel, mine)]


def _remove_written(folder: Path, owned: Iterable = ()) -> list[str]:
    """Delete the files of ``folder`` that vibelab wrote, then the folder if it is empty.

    Returns what is left (the foreign files, :func:`foreign_files`), never deleted: only
    files vibelab owns are unlinked and only emptied folders it made are removed.
    """
    if folder.is_symlink() or not folder.is_dir():
        return [folder.name] if folder.is_symlink() else []
    mine = _written(folder) | set(owned)
    for rel in list(_entries(folder)):
        if not rel.endswith("/") and rel != WRITTEN_LIST and _is_owned(rel, mine):
            try:
                os.unlink(folder / rel)
            except FileNotFoundError:
                pass
    made = {str(parent) for rel in mine for parent in Path(rel).parents} - {"."}
    for rel in sorted(made, key=lambda d: -d.count("/")):  # deepest first
        try:
            os.rmdir(folder / rel)  # only an empty one
        except OSError:
            pass
    left = [rel for rel in _entries(folder) if rel != WRITTEN_LIST]
    if not left:
        try:
            os.unlink(folder / WRITTEN_LIST)
        except FileNotFoundError:
            pass
        try:
            os.rmdir(folder)
        except OSError:  # something appeared meanwhile: it stays
            left = [rel for rel in _entries(folder)]
    return left


def _listing(names: list[str], most: int = 3) -> str:
    shown = ", ".join(names[:most])
    return f"{shown}, ... ({len(names)} in all)" if len(names) > most else shown


def _left_alone(folder: Path, left: list[str], why: str) -> None:
    warnings.warn(f"{folder}: {why}; it holds {len(left)} file(s) vibelab did not write "
                  f"({_listing(left)}), so it was left alone: move what you want to keep "
                  "and delete the folder", stacklevel=4)


@contextmanager
def staged_folder(path, *, protect: Iterable = (), owned=None):
    """Build a folder under a hidden name next to ``path``; on success it replaces ``path``.

    A reader of ``path`` sees the old folder or the complete new one, never a folder
    being written: the block writes into the staging folder ``.<name>.staging-XXXX``
    and, when it ends without an error, the staging folder takes the place of ``path``
    (swapped in one atomic ``renameat2(RENAME_EXCHANGE)`` where Linux offers it, else
    two renames) and the old folder's files are removed. :func:`folder_lock` is held for
    the whole block, so a second writer of the same folder is refused.

    vibelab never moves or deletes a file it did not write: every file written into the
    staging folder (through :func:`atomic_output`) is listed in its
    :data:`WRITTEN_LIST` first, and that list goes with the folder. ``path`` must be
    new, empty, or hold only files vibelab wrote (:func:`foreign_files`), checked
    before the block runs and again before the swap; an error leaves ``path`` as it
    was. Only listed files are deleted: a staging folder that a killed writer left is
    removed when the next writer takes the lock if it holds nothing else, and left
    alone with a warning naming it otherwise.

    Parameters
    ----------
    path : str or os.PathLike
        The folder to write. Its parent is created if missing.
    protect : iterable of str or os.PathLike, optional
        Inputs that must not be replaced (besides those of :func:`protecting`).
    owned : callable, optional
        ``owned(folder) -> iterable of str``: further paths, relative to ``folder``, that
        count as vibelab's in an existing folder (the files of a folder vibelab wrote
        before it kept a written list, or an input the new folder takes over).

    Yields
    ------
    pathlib.Path
        The staging folder to write into.

    Raises
    ------
    ParameterError
        ``path`` is an input or a file, holds files vibelab did not write, its parent
        cannot be written to, or another process is writing it.
    """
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

    def owned_in(where: Path) -> set[str]:
        return set(owned(where)) if owned is not None else set()

    def check_foreign() -> set[str]:
        mine = owned_in(folder)
        foreign = foreign_files(folder, mine)
        if foreign:
            raise ParameterError(
                f"holds {len(foreign)} file(s) vibelab did not write ({_listing(foreign)}); "
                "vibelab writes a folder only if it is new, empty or holds only what "
                "vibelab wrote, and never moves or deletes other files", path=given,
                hint="move those files out, or write to a new or empty folder",
            )
        return mine

    check_foreign()  # before the parent is created or anything is locked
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
        for stale in sorted(parent.glob(f".{folder.name}.staging-*")):
            if stale.is_symlink() or not stale.is_dir():
                continue
            left = _remove_written(stale, owned_in(stale))  # left by a killed writer
            if left:
                _left_alone(stale, left, "a staging folder left by an earlier writer")
        stage = Path(tempfile.mkdtemp(prefix=f".{folder.name}.staging-", dir=parent))
        token = None
        try:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(stage, 0o777 & ~umask)
            with open(stage / WRITTEN_LIST, "x", encoding="utf-8") as fh:
                fh.write(_WRITTEN_HEADER)
            token = _STAGES.set({**(_STAGES.get() or {}), stage.resolve(): stage / WRITTEN_LIST})
            yield stage
            _STAGES.reset(token)
            token = None
            mine = check_foreign()  # again: files may have appeared while the block ran
            _fsync_dir(stage)
            if folder.exists() and _exchange(stage, folder):
                old = stage  # now the old folder
            elif folder.exists():
                old = Path(tempfile.mkdtemp(prefix=f".{folder.name}.staging-old-",
                                            dir=parent))
                os.replace(folder, old)  # an empty directory is replaced
                os.rename(stage, folder)
            else:
                old = None
                os.rename(stage, folder)
            _fsync_dir(parent)
            if old is not None:
                left = _remove_written(old, mine)
                if left:  # appeared between the check and the swap
                    _left_alone(old, left, f"the folder {given} held before it was replaced")
        except BaseException:
            if token is not None:
                _STAGES.reset(token)
            if stage.exists():
                left = _remove_written(stage, ())
                if left:
                    _left_alone(stage, left, "the staging folder of a writer that failed")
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
