"""Identify a whole campaign: every run of a ``runs.toml``, then each system's limits.

:func:`identify_campaign` is what ``vibelab identify DIR --out OUT`` runs:

1. read ``DIR/runs.toml`` and the rig it names (or the one given);
2. analyse every run by its experiment (by default :func:`vibelab.identify.analyse_file`)
   in a process pool, on a Dask cluster, or in this process, skipping the runs whose
   analysis is cached;
3. aggregate the runs of each system (:func:`vibelab.identify.summarise_system`) and
   write its PPF configuration (``ppf_<system>.toml`` and ``.h``);
4. write ``results.json`` (the stable contract), ``details.json`` (evidence, warnings,
   processing history, full per-system summaries, provenance), the figures under
   ``fig/`` and the HTML report (:mod:`vibelab.report`);
5. write ``next_runs.toml``, the runs to record next to tighten what is uncertain
   (:func:`vibelab.identify.next_runs.next_runs`), also in ``results.json`` as
   ``next_runs``.

A run that cannot be analysed (a damaged file, a missing parameter, an analysis that
raises) is one ``"failed"`` entry with a one-line error; the others complete. Nothing
is printed here: the command line prints the outcome (:mod:`vibelab.commands.identify`).

The cache (``OUT/.cache``) holds one entry per run, keyed by the SHA-256 of the run
file's bytes, the experiment, system and manifest parameters, the rig file's content,
the vibelab version and the analysing function. A rerun analyses only the runs whose key
changed; touching a file without changing its bytes keeps its entry. Nothing read back
is trusted: each entry is signed with a key of this installation kept outside ``OUT``
(:class:`_Cache`), the figures and PPF files it names are checked against the SHA-256 it
records, and its structure is checked; anything else is a miss (one :class:`CacheWarning`).

Only regular files are read (a FIFO or a device is refused before it can block), and no
further than their size. Every file is written by :mod:`vibelab.io.output` (temporary
file, fsync, rename), with the campaign's inputs protected; ``OUT`` is locked against a
second writer, and pool workers die with the process that started them, so a killed run
leaves no lock behind. ``OUT/.outputs.json`` records what a run wrote, and the next run
removes what it did not write again (:func:`_replace_outputs`), so ``OUT`` never mixes
two runs' outputs.
"""

from __future__ import annotations

import contextlib
import dataclasses
import errno
import functools
import hashlib
import hmac
import io
import json
import math
import os
import re
import secrets
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from . import __version__
from ._json import json_safe
from .errors import ConfigError, ParameterError, VibelabError
from .identify.next_runs import NEXT_RUNS_FILE  # the runs to record next (one home)
from .io.manifests import load_rig, load_runs
from .io.output import create_private, protecting, write_bytes, write_text
from .io.safe_read import PNG_SIGNATURE, NotRegularFile, open_regular, read_regular
from .rig import EXPERIMENTS, SYSTEMS, Campaign, Rig

__all__ = [
    "CampaignIdentification",
    "RunOutcome",
    "identify_campaign",
    "cache_key",
    "default_jobs",
    "simulation_executor",
    "RESULTS_FILE",
    "DETAILS_FILE",
    "REPORT_FILE",
    "FIGURE_DIR",
    "CACHE_DIR",
    "CacheWarning",
    "SchedulerWarning",
    "cache_key_file",
]

RESULTS_FILE = "results.json"
DETAILS_FILE = "details.json"
REPORT_FILE = "report.html"
FIGURE_DIR = "fig"
CACHE_DIR = ".cache"
LOCK_FILE = ".lock"
#: The record of the files the last run wrote into OUT (signed like a cache entry).
OUTPUTS_FILE = ".outputs.json"
#: Keys of a system in ``results.json``, in order (a contract: users' scripts read them).
SYSTEM_KEYS = ("stall_velocity_rad_s", "practical_max_velocity_rad_s", "max_jump_curve",
               "acceleration_rad_s2", "dead_zone", "avoid_bands_rad_s", "best_controller",
               "ppf_file")
#: Bumped when the layout of a cache entry changes (old entries are then misses).
#: 2: entries signed (``hmac_sha256``), a run's entry records its figure's SHA-256;
#: 3: the analyses' verdicts changed (no pole slip over a hold, slipped step responses
#: are stalls) and a summary carries the twin check (``ppf_check``), so an older entry
#: would bring back a PPF that was never checked.
_CACHE_FORMAT = 3
#: How long to wait for a Dask scheduler to answer. [s]
SCHEDULER_TIMEOUT_S = 10.0
#: Resolution of the per-run evidence figures. [dots per inch]
FIGURE_DPI = 80


# --------------------------------------------------------------------------- helpers
def default_jobs() -> int:
    """The number of cores this process may run on (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def __getattr__(name):
    if name == "jsonable":  # deprecated: the one sanitiser under its old name
        import warnings

        warnings.warn("vibelab.pipeline.jsonable is deprecated and is removed in vibelab 0.2; "
                      "use vibelab._json.json_safe (the same function)", DeprecationWarning,
                      stacklevel=2)
        return json_safe
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _dumps(doc) -> str:
    return json.dumps(doc, indent=2, allow_nan=False, ensure_ascii=False) + "\n"


def _sha256_file(path: Path, *, follow: bool = True) -> tuple[str, int]:
    """SHA-256 and size [bytes] of a regular file, reading no more than its size at opening
    (a FIFO or a device is refused before any read, and a symbolic link with
    ``follow=False``: :class:`NotRegularFile`)."""
    fd, size = open_regular(path, follow=follow)
    h = hashlib.sha256()
    n = 0
    try:
        while n < size:
            block = os.read(fd, min(1 << 20, size - n))
            if not block:
                break
            h.update(block)
            n += len(block)
    finally:
        os.close(fd)
    return h.hexdigest(), n


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _callable_name(fn) -> str:
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', repr(fn))}"


def _rig_fingerprint(rig: Rig) -> str:
    """SHA-256 of the rig file's text, or of the parsed rig when it has no file."""
    if rig.path is not None:
        try:
            return _sha256_file(Path(rig.path))[0]
        except OSError:
            pass
    return hashlib.sha256(repr(dataclasses.replace(rig, path=None)).encode()).hexdigest()


def cache_key(file_sha256: str, experiment: str, system: str, params: Mapping,
              rig_sha256: str, analyser: str, version: str = __version__, *,
              file_name: str | None = None) -> str:
    """The cache key of one run: a SHA-256 over everything its analysis depends on.

    Parameters
    ----------
    file_sha256 : str
        SHA-256 of the run file's bytes.
    experiment, system : str
        As the manifest gives them.
    params : mapping
        The manifest's parameters of the run.
    rig_sha256 : str
        SHA-256 of the rig file's text.
    analyser : str
        Dotted name of the analysing function.
    version : str
        vibelab version.
    file_name : str, optional
        The run's file as the manifest names it. A result names its file (its evidence,
        its figure's title), so two copies of one file are two results, not one.

    Returns
    -------
    str
        64 hex digits.
    """
    doc = {"format": _CACHE_FORMAT, "file_sha256": file_sha256, "file_name": file_name,
           "experiment": experiment,
           "system": system, "params": json_safe(dict(params)), "rig_sha256": rig_sha256,
           "analyser": analyser, "vibelab_version": version}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


# --------------------------------------------------------------------------- bounded reads
#: Largest cache entry (JSON) read back. [bytes] Real entries are a few kB to a few MB.
CACHE_ENTRY_MAX_BYTES = 64 << 20
#: Largest cached figure or PPF file read back. [bytes]
CACHE_FILE_MAX_BYTES = 64 << 20


# --------------------------------------------------------------------------- cache integrity
#: Environment variable naming the file of this installation's cache key (default
#: ``$XDG_CACHE_HOME/vibelab/cache-key``, else ``~/.cache/vibelab/cache-key``).
CACHE_KEY_ENV = "VIBELAB_CACHE_KEY_FILE"
_KEY_BYTES = 32
_HMAC_FIELD = "hmac_sha256"


class CacheWarning(UserWarning):
    """Cache entries were refused (damaged, edited, or not written by this installation)
    and their runs analysed again; or the cache cannot be used at all."""


def cache_key_file() -> Path:
    """Where this installation's cache key is kept.

    Returns
    -------
    pathlib.Path
        ``$VIBELAB_CACHE_KEY_FILE`` if set, else ``cache-key`` in ``$XDG_CACHE_HOME/vibelab``
        (when ``XDG_CACHE_HOME`` is an absolute path) or in ``~/.cache/vibelab``.
    """
    given = os.environ.get(CACHE_KEY_ENV)
    if given:
        return Path(given).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if xdg and os.path.isabs(xdg) else Path.home() / ".cache"
    return base / "vibelab" / "cache-key"


def _load_or_make_key(path: Path) -> bytes:
    """The key in ``path``, made (random, mode 0600, written whole, never replaced) if absent.

    Raises OSError when it cannot be read or made, or is not a key.
    """
    try:
        data = read_regular(path, 4 * _KEY_BYTES, follow=False)
    except FileNotFoundError:
        data = None
    if data is None:
        create_private(path, secrets.token_hex(_KEY_BYTES).encode("ascii") + b"\n")
        data = read_regular(path, 4 * _KEY_BYTES, follow=False)
    text = data.decode("ascii", "replace").strip()
    if not re.fullmatch(r"[0-9a-f]{64}", text):
        raise OSError(errno.EINVAL, "is not a vibelab cache key (remove it: a new one is "
                      "made)", os.fspath(path))
    return bytes.fromhex(text)


def _canonical(doc) -> bytes:
    return json.dumps(doc, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False).encode("ascii")


class _CacheRefused(Exception):
    """A cache entry that exists but is not taken (the message says why)."""


class _Cache:
    """The entries of ``OUT/.cache``, each signed with this installation's key.

    Every entry is a JSON object with an ``hmac_sha256`` field: the HMAC-SHA256 of the
    entry's canonical JSON (sorted keys, no spaces) and of its own file name, keyed with a
    random key kept outside ``OUT`` (:func:`cache_key_file`). An entry that was edited,
    copied from another installation or renamed onto another key does not verify and is
    a miss; so is one whose content is not the structure vibelab writes. The files an entry
    names (its figure, a summary's PPF files) are checked against the SHA-256 it records.
    Without a key (it cannot be made or read) nothing is read from or written to the cache.
    """

    def __init__(self, out: Path, *, use: bool = True):
        self.out = out
        self.folder = out / CACHE_DIR
        self.refused: list[str] = []
        self.disabled: str | None = None
        self._key: bytes | None = None
        if use:
            where = cache_key_file()
            try:
                self._key = _load_or_make_key(where)
            except OSError as exc:
                self.disabled = _one_line(f"{where}: {exc.strerror or exc}")

    @property
    def enabled(self) -> bool:
        return self._key is not None

    def _mac(self, name: str, body) -> str:
        msg = b"vibelab cache entry\0" + name.encode("utf-8") + b"\0" + _canonical(body)
        return hmac.new(self._key, msg, hashlib.sha256).hexdigest()

    def write(self, name: str, body: dict, *, path: Path | None = None) -> None:
        """Sign ``body`` and write it as ``OUT/.cache/<name>`` (or ``path``)."""
        if not self.enabled:
            return
        body = json_safe(body)
        doc = {**body, _HMAC_FIELD: self._mac(name, body)}
        write_text(self.folder / name if path is None else path, _dumps(doc))

    def write_file(self, name: str, data: bytes) -> None:
        """Write ``data`` (a figure, a PPF file) as ``OUT/.cache/<name>``."""
        if self.enabled:
            write_bytes(self.folder / name, data)

    def read(self, name: str, validate: Callable[[dict], None], *,
             path: Path | None = None) -> dict | None:
        """The verified entry ``name`` (in ``OUT/.cache``, or at ``path``), or None
        (absent: silently; refused: recorded in :attr:`refused`)."""
        if not self.enabled:
            return None
        path = self.folder / name if path is None else path
        try:
            return self._read(name, path, validate)
        except FileNotFoundError:
            return None
        except _CacheRefused as exc:
            self.refused.append(f"{path.relative_to(self.out).as_posix()}: {exc}")
        except OSError as exc:
            self.refused.append(f"{path.relative_to(self.out).as_posix()}: "
                                f"{exc.strerror or exc}")
        return None

    def _read(self, name: str, path: Path, validate) -> dict:
        raw = read_regular(path, CACHE_ENTRY_MAX_BYTES)
        try:
            doc = json.loads(raw.decode("utf-8"))
        except RecursionError:  # 200,000 brackets deep: the parser's own limit
            raise _CacheRefused("nested too deep to be an entry") from None
        except ValueError as exc:
            raise _CacheRefused(f"not JSON ({_one_line(exc)})") from None
        if not isinstance(doc, dict):
            raise _CacheRefused("not a JSON object")
        digest = doc.pop(_HMAC_FIELD, None)
        if not isinstance(digest, str):
            raise _CacheRefused(f"no {_HMAC_FIELD}")
        try:
            expected = self._mac(name, doc)
        except (ValueError, TypeError, RecursionError) as exc:  # NaN, say
            raise _CacheRefused(f"not canonical JSON ({_one_line(exc)})") from None
        if not hmac.compare_digest(digest.encode("utf-8", "replace"),
                                   expected.encode("ascii")):
            raise _CacheRefused(f"{_HMAC_FIELD} does not match (edited, or written by "
                                "another installation)")
        try:
            validate(doc)
        except _BadEntry as exc:
            raise _CacheRefused(str(exc)) from None
        return doc

    def read_file(self, name: str, sha256: str, *, png: bool = False) -> bytes | None:
        """The bytes of ``OUT/.cache/<name>`` if they have the SHA-256 ``sha256``, else None
        (recorded as refused unless absent)."""
        if not self.enabled:
            return None
        try:
            data = read_regular(self.folder / name, CACHE_FILE_MAX_BYTES)
        except FileNotFoundError:
            return None
        except OSError as exc:
            self.refused.append(f"{CACHE_DIR}/{name}: {exc.strerror or exc}")
            return None
        if not hmac.compare_digest(hashlib.sha256(data).hexdigest(), sha256):
            self.refused.append(f"{CACHE_DIR}/{name}: its SHA-256 is not the one its "
                                "entry records")
            return None
        if png and not data.startswith(PNG_SIGNATURE):
            self.refused.append(f"{CACHE_DIR}/{name}: not a PNG")
            return None
        return data

    def warn(self) -> None:
        """One :class:`CacheWarning` for the whole run: the refused entries, or no key."""
        texts = []
        if self.disabled is not None:
            texts.append(f"the cache is not used: its key cannot be read or made "
                         f"({self.disabled}; set {CACHE_KEY_ENV} to a file you may write)")
        if self.refused:
            n = len(self.refused)
            texts.append(f"{n} cache entr{'y' if n == 1 else 'ies'} refused and analysed "
                         f"again (first: {self.refused[0]})")
        for text in texts:
            warning = CacheWarning(text)
            warning.path = os.fspath(self.out)  # the CLI names OUT, not the campaign
            warnings.warn(warning, stacklevel=3)



class _BadEntry(Exception):
    """A key of a cache entry that does not hold what vibelab writes (the message names it)."""


_HEX64 = re.compile(r"[0-9a-f]{64}")
_SUMMARY_FILE = re.compile(r"summary-[0-9a-f]{12}-[0-9a-f]{64}")
_FIGURE_REL = re.compile(rf"{FIGURE_DIR}/[A-Za-z0-9_][A-Za-z0-9_.-]*\.png")


def _field(doc: dict, key: str, kinds, where: str = ""):
    """``doc[key]`` if it is of one of ``kinds`` (``bool`` is not a number here)."""
    name = f"{where}{key}"
    if key not in doc:
        raise _BadEntry(f"`{name}` is missing")
    value = doc[key]
    kinds = kinds if isinstance(kinds, tuple) else (kinds,)
    ok = any(isinstance(value, k) and not (isinstance(value, bool) and k in (int, float))
             for k in kinds)
    if not ok:
        want = " or ".join("null" if k is type(None) else k.__name__ for k in kinds)
        raise _BadEntry(f"`{name}` is {type(value).__name__}, expected {want}")
    return value


def _check_format(doc: dict) -> None:
    if _field(doc, "format", int) != _CACHE_FORMAT:
        raise _BadEntry(f"`format` is {doc['format']}, expected {_CACHE_FORMAT}")


def _validate_run_entry(doc: dict) -> None:
    """Raise :class:`_BadEntry` naming the first key of a run's entry that is wrong."""
    _check_format(doc)
    for key in ("analysed_at", "analyser", "vibelab_version"):
        _field(doc, key, str)
    figure = _field(doc, "figure", bool)
    sha = _field(doc, "figure_sha256", (str, type(None)))
    if figure and (sha is None or not _HEX64.fullmatch(sha)):
        raise _BadEntry("`figure_sha256` is not the SHA-256 of a figure (64 hex digits)")
    run = _field(doc, "run", dict)
    if _field(run, "status", str, "run.") not in ("ok", "failed"):
        raise _BadEntry(f"`run.status` is {run['status']!r}, expected 'ok' or 'failed'")
    _field(run, "error", (str, type(None)), "run.")
    _field(run, "bug", bool, "run.")
    _field(run, "result", dict, "run.")
    evidence = _field(run, "evidence", dict, "run.")
    if "history" in evidence:
        _field(evidence, "history", list, "run.evidence.")
    for i, w in enumerate(_field(run, "warnings", list, "run.")):
        if not isinstance(w, str):
            raise _BadEntry(f"`run.warnings[{i}]` is {type(w).__name__}, expected str")
    elapsed = _field(run, "elapsed_s", (int, float), "run.")
    if not (math.isfinite(elapsed) and elapsed >= 0):
        raise _BadEntry(f"`run.elapsed_s` is {elapsed}, expected a duration >= 0")


def _summary_validator(system: str) -> Callable[[dict], None]:
    """The check of a summary's entry for ``system`` (its file names depend on it)."""
    ppf_names = {"toml": f"ppf_{system}.toml", "header": f"ppf_{system}.h"}

    def validate(doc: dict) -> None:
        _check_format(doc)
        _field(doc, "summary", dict)
        results = _field(doc, "results", dict)
        # ``ppf_check`` is there when the proposed PPF was checked on the twin
        if set(results) - {"ppf_check"} != set(SYSTEM_KEYS):
            raise _BadEntry(f"`results` has the keys {sorted(results)}, expected "
                            f"{list(SYSTEM_KEYS)} (and `ppf_check`)")
        if "ppf_check" in results:
            _field(results, "ppf_check", dict, "results.")
        ppf = _field(doc, "ppf", (dict, type(None)))
        for k, name in ppf_names.items() if ppf is not None else ():
            if ppf.get(k) != name:
                raise _BadEntry(f"`ppf.{k}` is {ppf.get(k)!r}, expected {name!r}")
        figures = _field(doc, "figures", dict)
        for name, rel in figures.items():
            if not isinstance(rel, str) or not _FIGURE_REL.fullmatch(rel):
                raise _BadEntry(f"`figures.{name}` is {rel!r}, expected {FIGURE_DIR}/NAME.png")
        allowed = set(figures.values()) | (set(ppf_names.values()) if ppf else set())
        files = _field(doc, "files", dict)
        for rel, name in files.items():
            if rel not in allowed:
                raise _BadEntry(f"`files` names {rel!r}, not one of the summary's files")
            if not isinstance(name, str) or not _SUMMARY_FILE.fullmatch(name):
                raise _BadEntry(f"`files.{rel}` is {name!r}, expected summary-HASH-SHA256")
        if set(files) != allowed:
            raise _BadEntry(f"`files` lacks {sorted(allowed - set(files))}")

    return validate


# --------------------------------------------------------------------------- one run
def _default_analyse(path, **kwargs):
    from .identify import analyse_file

    return analyse_file(path, **kwargs)


def analyse_task(task: Mapping) -> dict:
    """Analyse one run; never raises for the run's own problems (a worker's task).

    Parameters
    ----------
    task : mapping
        ``path``, ``experiment``, ``system``, ``params``, ``rig`` (a :class:`Rig`),
        ``analyse`` (the analysing function, or None for
        :func:`vibelab.identify.analyse_file`) and ``figure`` (bool: draw the evidence).

    Returns
    -------
    dict
        ``status`` ("ok" | "failed"), ``error`` (one line or None), ``bug`` (True when
        the analysis raised something other than a :class:`VibelabError`), ``result``,
        ``evidence``, ``warnings``, ``elapsed_s`` [s], ``figure_png`` (bytes or None).
    """
    analyse = task.get("analyse") or _default_analyse
    t0 = time.perf_counter()
    rig = _worker_rig(task["rig"])
    out = {"status": "ok", "error": None, "bug": False, "result": {}, "evidence": {},
           "warnings": [], "figure_png": None}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            analysis = analyse(task["path"], experiment=task["experiment"],
                               system=task["system"], params=dict(task["params"]),
                               rig=rig)
            doc = json_safe(analysis.to_dict())
            out["result"] = doc.get("result") or {}
            out["evidence"] = doc.get("evidence") or {}
            out["warnings"] = [_one_line(w) for w in doc.get("warnings") or []]
        except VibelabError as exc:
            out.update(status="failed", error=_one_line(str(exc)))
            analysis = None
        except Exception as exc:  # a bug in the analysis: recorded, the campaign goes on
            out.update(status="failed", bug=True,
                       error=_one_line(f"internal error {type(exc).__name__}: {exc}"))
            analysis = None
        if analysis is not None and task.get("figure", True) and hasattr(analysis, "plot"):
            out["figure_png"] = _plot_png(analysis, out["warnings"])
    seen = set(out["warnings"])
    for w in caught:
        text = _one_line(f"{w.category.__name__}: {w.message}")
        if text not in seen:
            out["warnings"].append(text)
            seen.add(text)
    out["elapsed_s"] = time.perf_counter() - t0
    return out


def _rig_payload(rig: Rig):
    """What a worker needs to rebuild the rig (a Rig itself does not pickle)."""
    if rig.path is not None:
        return ("path", rig.path)
    fields = {f.name: getattr(rig, f.name) for f in dataclasses.fields(rig)}
    return ("fields", {k: (dict(v) if isinstance(v, Mapping) else v)
                       for k, v in fields.items()})


@functools.lru_cache(maxsize=8)
def _rig_from_path(path: str) -> Rig:
    return load_rig(path)


def _worker_rig(payload) -> Rig:
    if isinstance(payload, Rig):
        return payload
    kind, value = payload
    return _rig_from_path(value) if kind == "path" else Rig(**value)


def _plot_png(analysis, warn: list) -> bytes | None:
    from matplotlib.figure import Figure

    # no layout engine: constrained layout doubled the drawing time of a run's figure
    fig = Figure(figsize=(6.4, 3.4))
    fig.subplots_adjust(left=0.11, right=0.97, bottom=0.15, top=0.9)
    try:
        analysis.plot(ax=fig.add_subplot())
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=FIGURE_DPI)
        return buf.getvalue()
    except Exception as exc:  # the numbers stand without their figure
        warn.append(_one_line(f"no evidence figure: {type(exc).__name__}: {exc}"))
        return None


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class RunOutcome:
    """What became of one run of the campaign.

    Attributes
    ----------
    index : int
        Position in the manifest (0-based).
    file, experiment, system : str
        As the manifest gives them.
    path : str
        The file's path.
    status : {"ok", "failed"}
    error : str or None
        One line when failed.
    result, evidence : dict
        The analysis (JSON-safe).
    warnings : list of str
    elapsed_s : float
        Wall time of the analysis (of the original one for a cached run). [s]
    sha256 : str or None
        Of the file's bytes (None when it could not be read).
    size_bytes : int or None
    cached : bool
        Taken from the cache.
    bug : bool
        The analysis raised something other than a :class:`VibelabError`.
    figure : str or None
        The evidence figure, relative to the output folder.
    history : list of str
        How the result was made, step by step.
    """

    index: int
    file: str
    experiment: str
    system: str
    path: str
    status: str
    error: str | None
    result: dict
    evidence: dict
    warnings: list
    elapsed_s: float
    sha256: str | None
    size_bytes: int | None
    cached: bool
    bug: bool
    figure: str | None
    history: list = field(default_factory=list)

    def to_results(self) -> dict:
        """The run's entry of ``results.json``."""
        return {"file": self.file, "experiment": self.experiment, "system": self.system,
                "status": self.status, "error": self.error, "result": self.result,
                "elapsed_s": self.elapsed_s}


@dataclass(frozen=True)
class CampaignIdentification:
    """What :func:`identify_campaign` did.

    Attributes
    ----------
    out : Path
        The output folder.
    results : dict
        The document written to ``results.json``.
    details : dict
        The document written to ``details.json``.
    runs : tuple of RunOutcome
        In manifest order.
    cache_hits : int
        Runs taken from the cache.
    analysed : int
        Runs analysed now (including those that failed to read).
    system_errors : dict
        ``{system: one line}`` for systems whose summary could not be made.
    written : tuple of Path
        Every file written.
    elapsed_s : float
        Wall time. [s]
    """

    out: Path
    results: dict
    details: dict
    runs: tuple
    cache_hits: int
    analysed: int
    system_errors: dict
    written: tuple
    elapsed_s: float

    @property
    def failed(self) -> tuple:
        """The runs that failed."""
        return tuple(r for r in self.runs if r.status != "ok")

    @property
    def exit_code(self) -> int:
        """0 when every run and system is fine, 3 when some failed."""
        return 3 if (self.failed or self.system_errors) else 0


# --------------------------------------------------------------------------- runners
def _run_serial(tasks, on_done):
    for i, task in enumerate(tasks):
        on_done(i, analyse_task(task))


def _run_pool(tasks, jobs, on_done):
    import multiprocessing as mp
    from concurrent.futures.process import BrokenProcessPool

    # fork where there is one (Linux, macOS): workers start in milliseconds with the
    # modules already imported, and a caller's script needs no `if __name__ == ...` guard
    methods = mp.get_all_start_methods()
    ctx = mp.get_context("fork" if "fork" in methods else None)
    if ctx.get_start_method() == "fork":
        # import what every task needs once, here: forked workers inherit it (importing
        # the identification and matplotlib in each worker took seconds per worker)
        import matplotlib.figure  # noqa: F401

        if all(t.get("analyse") is None for t in tasks):
            from . import identify  # noqa: F401

    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_worker_init,
                             initargs=(os.getpid(),)) as pool:
        futures = {pool.submit(analyse_task, t): i for i, t in enumerate(tasks)}
        for fut in as_completed(futures):
            i = futures[fut]
            try:
                res = fut.result()
            except BrokenProcessPool as exc:
                res = _worker_lost(f"the worker process died ({exc})")
            except Exception as exc:  # unpicklable task or result: a bug, recorded
                res = _worker_lost(f"internal error {type(exc).__name__}: {exc}")
            on_done(i, res)


#: Descriptors of the locks this process holds (``OUT/.lock``), closed in forked workers.
_LOCK_FDS: set[int] = set()
#: How often a worker without a parent-death signal looks for its parent. [s]
PARENT_POLL_S = 0.5


def _worker_init(parent_pid: int) -> None:
    """Set up a pool worker: drop the parent's locks, and die with the parent.

    A forked worker shares the parent's open ``OUT/.lock``, so it would hold the lock for
    as long as it lives: it closes it. It then asks the kernel for SIGKILL when its parent
    dies (Linux ``prctl(PR_SET_PDEATHSIG)``), and also watches the parent's pid from a
    thread (every :data:`PARENT_POLL_S`), which covers the systems without ``prctl`` and a
    parent that died before the request was made.
    """
    for fd in list(_LOCK_FDS):
        try:
            os.close(fd)
        except OSError:
            pass
    _LOCK_FDS.clear()
    _request_parent_death_signal()
    _watch_parent(parent_pid)


def _request_parent_death_signal() -> bool:
    """Linux: have the kernel SIGKILL this process when its parent exits; False elsewhere."""
    import sys

    if not sys.platform.startswith("linux"):
        return False
    import ctypes
    import signal

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        return libc.prctl(pr_set_pdeathsig, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int) -> None:
    """Exit this process as soon as ``parent_pid`` is no longer its parent (checked now,
    then every :data:`PARENT_POLL_S` from a daemon thread)."""
    import threading

    if os.getppid() != parent_pid:
        os._exit(1)

    def watch():
        while True:
            time.sleep(PARENT_POLL_S)
            if os.getppid() != parent_pid:
                os._exit(1)

    threading.Thread(target=watch, name="vibelab-parent-watch", daemon=True).start()


def _worker_lost(message: str) -> dict:
    return {"status": "failed", "error": _one_line(message), "bug": True, "result": {},
            "evidence": {}, "warnings": [], "figure_png": None, "elapsed_s": 0.0}


class SchedulerWarning(UserWarning):
    """A Dask scheduler is used: it and its workers are trusted with the data and the code."""


_SCHEDULER_HINT = "give tcp://HOST:PORT or tls://HOST:PORT of a running dask scheduler, " \
    "or 'local' to start one"


def _check_scheduler(address) -> None:
    """Refuse a ``--scheduler`` that is not ``local``, ``tcp://HOST:PORT`` or
    ``tls://HOST:PORT``, before anything is done."""
    if address == "local":
        return
    if not isinstance(address, str) or not address:
        raise ParameterError(f"--scheduler {address!r} is not a Dask scheduler address",
                             hint=_SCHEDULER_HINT)
    scheme, sep, rest = address.partition("://")
    if sep and scheme in ("inproc", "ucx"):
        why = ("exists only inside the Python process that made it" if scheme == "inproc"
               else "needs the UCX transport (ucx-py), which vibelab does not use")
        raise ParameterError(f"--scheduler {address!r}: an {scheme}:// address {why}",
                             hint=_SCHEDULER_HINT)
    m = re.fullmatch(r"(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})", rest)
    if not sep or scheme not in ("tcp", "tls") or m is None or \
            not 1 <= int(m.group(2)) <= 65535:
        raise ParameterError(f"--scheduler {address!r} is not a Dask scheduler address",
                             hint=_SCHEDULER_HINT)


@contextmanager
def _dask_client(address: str, jobs: int):
    """A Dask client of the scheduler at ``address`` (or of a new LocalCluster), connected.

    Only the address given is ever contacted (never one from the Dask configuration). A
    remote scheduler gets one :class:`SchedulerWarning`: Dask's protocol unpickles what the
    scheduler and its workers send, so they run code in this process and see the data.
    """
    _check_scheduler(address)
    try:
        import distributed
    except ImportError:
        raise ParameterError(
            "--scheduler needs the Dask 'distributed' package, which is not installed",
            hint="pip install 'vibelab[distributed]'",
        ) from None
    import logging

    if address == "local":
        import dask

        # quiet workers: no statistical profiler (it samples the task's stack every 10 ms
        # under the GIL: ~20 % of a calibration task's CPU time here, and nobody reads it
        # without a dashboard), and the event loop's health tick, memory and system
        # monitors at 1-5 s instead of 20-500 ms: each wake-up takes the GIL from the
        # task, and on a loaded machine waits for a core while the task waits for it
        with dask.config.set({"distributed.worker.profile.enabled": False,
                              "distributed.admin.tick.interval": "1s",
                              "distributed.worker.memory.monitor-interval": "1s",
                              "distributed.admin.system-monitor.interval": "5s"}):
            cluster = distributed.LocalCluster(n_workers=jobs, threads_per_worker=1,
                                               processes=True, dashboard_address=None,
                                               silence_logs=logging.ERROR)
        try:
            with distributed.Client(cluster) as client:
                yield client
        finally:
            cluster.close()
        return
    security = distributed.Security()  # TLS certificates from the Dask configuration
    if address.startswith("tls://") and \
            security.get_connection_args("client").get("ssl_context") is None:
        raise ParameterError(
            f"--scheduler {address}: tls:// needs this client's certificates, and the Dask "
            "configuration gives none", hint="set distributed.comm.tls.ca-file, "
            "distributed.comm.tls.client.cert and distributed.comm.tls.client.key; docs/cli.md, "
            "Scheduler trust")
    warning = SchedulerWarning(
        "the scheduler and its workers are trusted with the run files and with code run "
        "in this process (Dask's protocol unpickles what they send); use only a cluster "
        "you control, over tls:// on a network you do not")
    warning.path = address
    warnings.warn(warning, stacklevel=3)
    try:
        client = distributed.Client(address, timeout=f"{SCHEDULER_TIMEOUT_S}s",
                                    security=security)
    except Exception as exc:  # OSError, TimeoutError, and the TLS/comm layers' own
        raise ParameterError(
            f"cannot reach the Dask scheduler at {address} ({type(exc).__name__}: "
            f"{_one_line(exc)})", hint="start it (dask scheduler) or check the address",
        ) from None
    with client:
        yield client


@contextmanager
def simulation_executor(jobs: int | None = None, scheduler: str | None = None):
    """The workers ``identify`` uses, for :func:`vibelab.drive.simulate_batch`'s ``executor``.

    Parameters
    ----------
    jobs : int, optional
        Worker processes (default: the cores this process may use); 1 yields None (the
        runs stay in this process). With ``scheduler="local"``, the Dask workers.
    scheduler : str, optional
        ``"tcp://HOST:PORT"``/``"tls://HOST:PORT"`` of a running Dask scheduler, or
        ``"local"`` for a new :class:`distributed.LocalCluster`; None: a process pool.

    Yields
    ------
    concurrent.futures.ProcessPoolExecutor or distributed.Client or None
        The pool (forked workers that die with this process, as ``identify``'s), the
        connected Dask client, or None for ``jobs == 1`` without a scheduler.

    Raises
    ------
    ParameterError
        ``jobs`` < 1, or a scheduler address that is bad or cannot be reached.
    """
    import multiprocessing as mp

    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise ParameterError(f"jobs must be a whole number >= 1, got {jobs!r}",
                             hint="give the number of worker processes, e.g. --jobs 2")
    jobs = default_jobs() if jobs is None else jobs
    if scheduler is not None:
        with _dask_client(scheduler, jobs) as client:
            # each Dask worker is a fresh process: it imports the simulator and loads its
            # compiled kernel here, all at once, not in its first task of the first round
            try:
                client.run(_warm_simulator)
            except Exception:  # noqa: BLE001 - a worker that cannot simulate fails its
                pass  # first task with the real error; warming is only a head start
            yield client
        return
    if jobs == 1:
        yield None
        return
    methods = mp.get_all_start_methods()
    ctx = mp.get_context("fork" if "fork" in methods else None)
    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_worker_init,
                             initargs=(os.getpid(),)) as pool:
        yield pool


def _warm_simulator() -> None:
    """Import the simulator and load its compiled kernel in this process (a Dask worker:
    ``client.run``), with a 2 ms run of the thesis rig's motor; import what the twin's
    measurements use (the calibration, the ring-down fit's scipy: seconds per worker)."""
    import scipy.optimize  # noqa: F401
    import scipy.signal  # noqa: F401

    from . import twin  # noqa: F401
    from .drive import DriveParams, StepSchedule, simulate
    from .io.manifests import thesis_rig

    simulate(DriveParams.from_rig(thesis_rig(), "motor"), StepSchedule([0.0005]), 0.002)


def _run_dask(tasks, client, on_done):
    import distributed

    if not tasks:
        return
    futures = client.map(analyse_task, list(tasks), pure=False)
    index = {f.key: i for i, f in enumerate(futures)}
    for fut in distributed.as_completed(futures):
        try:
            res = fut.result()
        except Exception as exc:  # a worker lost (KilledWorker ...): recorded
            res = _worker_lost(f"the Dask task failed ({type(exc).__name__}: {exc})")
        on_done(index[fut.key], res)


# --------------------------------------------------------------------------- the campaign
def _resolve_inputs(directory, rig, allow_outside=False) -> tuple[Campaign, Rig]:
    directory = Path(directory)
    if not directory.exists():
        raise ConfigError("campaign folder not found", path=directory,
                          hint="give the folder that holds runs.toml")
    campaign = load_runs(directory, allow_outside=allow_outside)
    if rig is None:
        if campaign.rig is None:
            raise ConfigError(
                "the manifest names no rig", path=campaign.path,
                hint="add rig = \"rig.toml\" to runs.toml or pass --rig",
            )
        rig = campaign.rig
    return campaign, load_rig(rig)


@dataclass(frozen=True)
class _TwinRig:
    """The rig whose simulated twin checks the PPF: the campaign's or a ``--twin`` file.

    ``file`` is the path as the user gave it (None: the campaign's rig), ``sha256`` the
    rig's fingerprint (:func:`_rig_fingerprint`)."""

    rig: Rig
    file: str | None
    sha256: str | None = None

    @property
    def source(self) -> str:
        """``"campaign rig"`` or ``"calibrated file"`` (the words results and report use)."""
        return "campaign rig" if self.file is None else "calibrated file"

    def to_results(self) -> dict:
        """``details.json``'s ``provenance.twin``: ``source``, ``file``, ``name``, ``path``,
        ``sha256``."""
        return {"source": self.source, "file": self.file, "name": self.rig.name,
                "path": self.rig.path, "sha256": self.sha256}


def _twin_rig(twin, rig: Rig, systems: Sequence[str]) -> _TwinRig:
    """The twin's rig, loaded and checked for every system of the campaign (``--twin``)."""
    if twin is None:
        return _TwinRig(rig, None)
    if isinstance(twin, Rig):
        given = twin.path if twin.path is not None else twin.name
        loaded = twin
    else:
        given = os.fspath(twin)
        try:
            loaded = load_rig(twin)
        except ConfigError as exc:
            raise ConfigError(f"--twin: {exc.message}", path=exc.path,
                              hint=exc.hint or "give the rig.toml of the calibrated twin, "
                              "e.g. the --out of vibelab calibrate") from None
    for system in systems:
        if system not in SYSTEMS:
            continue  # a system the twin does not simulate is not checked on any twin
        if loaded.motor is None:
            raise ParameterError(
                f"--twin has no [motor]: it cannot simulate the {system} system",
                path=given, hint="give a calibrated rig with the motor's values")
        if system == "drive" and loaded.screw is None:
            raise ParameterError(
                "--twin has no [screw]: it cannot simulate the drive system the campaign "
                "has", path=given, hint="give a calibrated rig of the motor and its screw")
    return _TwinRig(loaded, given)


def _check_out(out: Path, inputs: Sequence[Path], systems: Sequence[str]) -> None:
    if out.exists() and not out.is_dir():
        raise ParameterError("is a file, not a folder", path=out,
                             hint="give a folder for the results (created if missing)")
    out_r = out.resolve()
    names = [RESULTS_FILE, DETAILS_FILE, REPORT_FILE, LOCK_FILE, NEXT_RUNS_FILE]
    names += [f"ppf_{s}.{ext}" for s in systems for ext in ("toml", "h")]
    targets = {(out_r / n) for n in names}
    owned = [out_r / FIGURE_DIR, out_r / CACHE_DIR]
    for p in inputs:
        if p in targets or any(p == d or d in p.parents for d in owned):
            raise ParameterError(
                f"the output folder would overwrite the input {p}", path=out,
                hint="write the results to another folder; inputs are never modified",
            )


@contextmanager
def _locked(out: Path):
    """Hold an exclusive lock on ``OUT/.lock`` (refused at once if another holds it).

    The lock is :func:`fcntl.flock` on an open file, so it lasts while any process holds
    that file open: the descriptor is registered in :data:`_LOCK_FDS`, which forked pool
    workers close first thing (:func:`_worker_init`); otherwise a worker outliving a
    killed ``identify`` would keep ``OUT`` locked.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    try:
        fd = os.open(out / LOCK_FILE, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0)
                     | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_NONBLOCK", 0), 0o644)
    except OSError as exc:
        raise ParameterError(f"cannot create {LOCK_FILE} in the output folder "
                             f"({exc.strerror or exc})", path=out,
                             hint="give an --out you may write") from None
    _LOCK_FDS.add(fd)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ParameterError(
                "another vibelab identify is writing into this folder", path=out,
                hint="wait for it to finish, or write to another --out",
            ) from None
        except OSError as exc:  # not a file that can be locked
            raise ParameterError(f"cannot lock {LOCK_FILE} in the output folder "
                                 f"({exc.strerror or exc})", path=out,
                                 hint="remove it, or give another --out") from None
        yield
    finally:
        _LOCK_FDS.discard(fd)
        os.close(fd)


def _safe_name(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("._") or "run"


@contextmanager
def _session(out: Path, inputs: Sequence[Path], scheduler: str | None, jobs: int):
    """Reach the scheduler, then create and lock ``OUT``; yields the Dask client or None.

    Nothing is created in ``OUT`` before the scheduler has answered and ``OUT`` is known
    to be a folder that can be made and written; a folder that cannot is a
    :class:`ParameterError` naming it (not a traceback).
    """
    _check_writable(out)
    with contextlib.ExitStack() as stack:
        client = None if scheduler is None else stack.enter_context(
            _dask_client(scheduler, jobs))
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ParameterError(f"cannot create the output folder ({exc.strerror or exc})",
                                 path=out, hint="give an --out you may write") from None
        stack.enter_context(_locked(out))
        stack.enter_context(protecting(inputs))
        for name in (CACHE_DIR, FIGURE_DIR):
            try:
                (out / name).mkdir(exist_ok=True)
            except OSError as exc:
                raise ParameterError(f"cannot create {name}/ in the output folder "
                                     f"({exc.strerror or exc})", path=out,
                                     hint="give an --out you may write") from None
        yield client


def _check_writable(out: Path) -> None:
    """Refuse an ``OUT`` that cannot be made or written, before creating anything."""
    probe = Path(os.path.abspath(out))
    while not os.path.lexists(probe) and probe != probe.parent:
        probe = probe.parent
    if not probe.is_dir():
        raise ParameterError(f"cannot create the output folder: {probe} is not a folder",
                             path=out, hint="give an --out you may write")
    if not os.access(probe, os.W_OK | os.X_OK):
        what = "the output folder" if probe == Path(os.path.abspath(out)) else \
            f"the output folder in {probe}"
        raise ParameterError(f"cannot write into {what} (permission denied)", path=out,
                             hint="give an --out you may write")


def identify_campaign(directory, out, *, rig=None, jobs: int | None = None,
                      scheduler: str | None = None, force: bool = False,
                      analyse: Callable | None = None, summarise: Callable | None = None,
                      write_ppf: Callable | None = None,
                      progress: Callable[[int, int, str], None] | None = None,
                      report: bool = True,
                      allow_outside: bool = False, twin=None) -> CampaignIdentification:
    """Analyse every run of a campaign, summarise each system and write the results.

    Parameters
    ----------
    directory : str or os.PathLike
        The campaign folder (holding ``runs.toml``), or the manifest itself.
    out : str or os.PathLike
        Output folder (created): ``results.json``, ``details.json``, ``ppf_<system>.toml``
        and ``.h``, ``report.html``, ``fig/``, ``.cache/``.
    rig : str, os.PathLike or Rig, optional
        The rig; default the one the manifest names.
    jobs : int, optional
        Worker processes (default: the cores this process may use); 1 analyses in this
        process. With ``scheduler="local"``, the number of Dask workers.
    scheduler : str, optional
        ``"tcp://HOST:PORT"`` of a running Dask scheduler, or ``"local"`` to start a
        :class:`distributed.LocalCluster`; None uses a process pool.
    force : bool
        Analyse every run, ignoring (and refreshing) the cache.
    analyse : callable, optional
        ``analyse(path, *, experiment, system, params, rig)`` returning an object with
        ``to_dict()`` (and ``plot(ax)``); default :func:`vibelab.identify.analyse_file`.
        Must be importable by name (a module-level function) for worker processes.
    summarise : callable, optional
        ``summarise(system, run_dicts, *, rig)`` returning an object with ``to_dict()``,
        ``ppf`` and ``figures()``; default :func:`vibelab.identify.summarise_system`.
    write_ppf : callable, optional
        ``write_ppf(config, toml_path, header_path, *, provenance)``; default
        :func:`vibelab.identify.write_ppf`.
    progress : callable, optional
        ``progress(done, total, file)`` after each run (cache hits included).
    report : bool
        Also write ``report.html``.
    allow_outside : bool
        Read run files that lead outside the campaign folder (refused by default).
    twin : str, os.PathLike or Rig, optional
        The rig whose simulated twin checks each proposed PPF (a calibrated rig, e.g.
        the ``--out`` of ``vibelab calibrate``); default the campaign's rig. The runs are
        identified with the campaign's rig either way. ``systems.<s>.ppf_check`` records
        its SHA-256 as ``twin`` and the path as given as ``twin_file`` (None: the
        campaign's rig).

    Returns
    -------
    CampaignIdentification

    Raises
    ------
    ConfigError
        No manifest, a bad manifest, no rig or a bad rig, a ``twin`` file that is
        missing or not a rig.toml (nothing is analysed).
    ParameterError
        ``jobs`` < 1, a bad scheduler address or one that cannot be reached, an output
        folder that is a file or would overwrite an input, or one another run is
        writing into; a ``twin`` without a system of the campaign (no ``[motor]``, or
        no ``[screw]`` for the drive).
    """
    t_wall = time.perf_counter()
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise ParameterError(f"jobs must be a whole number >= 1, got {jobs!r}",
                             hint="give the number of worker processes, e.g. --jobs 2")
    if scheduler is not None:
        _check_scheduler(scheduler)
    jobs = default_jobs() if jobs is None else jobs
    campaign, rig = _resolve_inputs(directory, rig, allow_outside)
    out = Path(out)
    inputs = [Path(campaign.path).resolve()] + [Path(r.path).resolve() for r in campaign]
    if rig.path is not None:
        inputs.append(Path(rig.path).resolve())
    systems = list(dict.fromkeys(r.system for r in campaign))
    twin_of = _twin_rig(twin, rig, systems)
    if twin_of.rig.path is not None:
        inputs.append(Path(twin_of.rig.path).resolve())
    _check_out(out, inputs, systems)
    analyser_name = _callable_name(analyse) if analyse is not None else \
        "vibelab.identify.analyse_file"
    rig_sha = _rig_fingerprint(rig)
    twin_of = dataclasses.replace(
        twin_of, sha256=rig_sha if twin_of.file is None else _rig_fingerprint(twin_of.rig))
    created = datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z")
    # the scheduler is reached, and OUT checked, before anything is created in OUT
    with _session(out, inputs, scheduler, jobs) as client:
        cache = _Cache(out)
        fig_dir = out / FIGURE_DIR
        written: list[Path] = []
        n = len(campaign)
        slots: list = [None] * n
        todo: list[tuple[int, dict, str | None]] = []  # (index, task, key)
        done = 0

        def tick(i):
            nonlocal done
            done += 1
            if progress is not None:
                progress(done, n, campaign.runs[i].file)

        hashes: list = [None] * n
        spec_of = {spec.index: spec for spec in campaign}
        rig_payload = _rig_payload(rig)
        for spec in campaign:
            i = spec.index
            try:
                sha, size = _sha256_file(Path(spec.path))
            except FileNotFoundError:
                slots[i] = ("read", "run file not found (check its name in runs.toml)")
                tick(i)
                continue
            except NotRegularFile as exc:  # a FIFO or a device would block or never end
                slots[i] = ("read", f"{exc.strerror} (copy the data into a regular file)")
                tick(i)
                continue
            except OSError as exc:
                slots[i] = ("read", f"cannot read the run file ({exc.strerror or exc})")
                tick(i)
                continue
            hashes[i] = (sha, size)
            key = cache_key(sha, spec.experiment, spec.system, spec.params, rig_sha,
                            analyser_name, file_name=str(spec.file))
            entry = None if force else cache.read(f"{key}.json", _validate_run_entry)
            if entry is not None and entry["figure"] and cache.read_file(
                    f"{key}.png", entry["figure_sha256"], png=True) is None:
                entry = None  # its figure is gone or not the one it names: a miss
            if entry is not None:
                slots[i] = ("cache", entry, key)
                tick(i)
                continue
            todo.append((i, {"path": spec.path, "experiment": spec.experiment,
                             "system": spec.system, "params": dict(spec.params),
                             "rig": rig_payload, "analyse": analyse, "figure": True},
                         key))

        def on_done(j, res):
            i, _, key = todo[j]
            png = res.pop("figure_png", None)
            entry = {"format": _CACHE_FORMAT, "analysed_at": datetime.now(UTC).isoformat(
                timespec="seconds").replace("+00:00", "Z"), "analyser": analyser_name,
                "vibelab_version": __version__, "run": json_safe(res),
                "figure": png is not None,
                "figure_sha256": None if png is None else hashlib.sha256(png).hexdigest()}
            figure = None
            if png is not None:  # written now: holding every run's PNG until the end
                # would grow memory with the campaign
                target = _figure_target(spec_of[i], fig_dir)
                written.append(_write_if_changed(target, png))
                figure = target.relative_to(out).as_posix()
            if not res.get("bug"):  # a bug may be fixed without a version change
                if png is not None:
                    cache.write_file(f"{key}.png", png)
                cache.write(f"{key}.json", entry)
            slots[i] = ("new", entry, key, figure)
            tick(i)

        tasks = [t for _, t, _ in todo]
        if client is not None:
            _run_dask(tasks, client, on_done)
        elif jobs == 1 or len(tasks) <= 1:
            _run_serial(tasks, on_done)
        else:
            _run_pool(tasks, min(jobs, len(tasks)), on_done)

        outcomes = []
        hits = 0
        for spec in campaign:
            outcomes.append(_outcome(spec, slots[spec.index], hashes[spec.index], cache,
                                     fig_dir, out, analyser_name, written))
            hits += outcomes[-1].cached
        summaries, system_errors = _summarise(campaign, systems, outcomes, rig, out,
                                              summarise, write_ppf, created, rig_sha,
                                              written, force, cache, twin_of)
        proposals = _next_runs(campaign, rig, summaries, systems)
        written.append(write_text(out / NEXT_RUNS_FILE, _next_runs_text(proposals)))
        results = {
            "vibelab_version": __version__,
            "created": created,
            "rig": {"name": rig.name, "path": rig.path, "sha256": rig_sha},
            "runs": [o.to_results() for o in outcomes],
            "systems": {s: summaries[s]["results"] for s in systems},
            "next_runs": proposals,
        }
        details = _details(campaign, rig, rig_sha, outcomes, summaries, system_errors,
                           hits, analyser_name, scheduler, jobs, created, cache)
        details["provenance"]["twin"] = twin_of.to_results()
        written.append(write_text(out / RESULTS_FILE, _dumps(results)))
        written.append(write_text(out / DETAILS_FILE, _dumps(details)))
        if report:
            from .report import write_report

            written.append(write_report(out))
        _replace_outputs(out, written, inputs, cache)
        cache.warn()
    return CampaignIdentification(
        out=out, results=results, details=details, runs=tuple(outcomes), cache_hits=hits,
        analysed=n - hits, system_errors=system_errors, written=tuple(written),
        elapsed_s=time.perf_counter() - t_wall)


def _next_runs_text(proposals) -> str:
    from .identify.next_runs import next_runs_toml

    return next_runs_toml(proposals)


def _next_runs(campaign, rig, summaries, systems) -> list[dict]:
    """What to record next (:func:`vibelab.identify.next_runs.next_runs`), from the summaries."""
    from .identify.next_runs import next_runs

    motor = getattr(rig, "motor", None)
    steps = int(getattr(motor, "steps_per_rev", 200) or 200)
    suffixes = [Path(spec.file).suffix.lower() for spec in campaign]
    suffix = ".csv" if suffixes and suffixes.count(".csv") > len(suffixes) / 2 else ".tdms"
    given = {s: summaries[s]["summary"] for s in systems
             if isinstance(summaries[s].get("summary"), dict)}
    return json_safe(next_runs(given, steps_per_rev=steps, suffix=suffix))


def _validate_outputs(doc: dict) -> None:
    """Raise :class:`_BadEntry` naming the first key of an outputs record that is wrong."""
    if _field(doc, "format", int) != 1:
        raise _BadEntry(f"`format` is {doc['format']}, expected 1")
    for rel, sha in _field(doc, "files", dict).items():
        parts = rel.split("/")
        if rel.startswith("/") or any(p in ("", ".", "..") for p in parts) or "\\" in rel:
            raise _BadEntry(f"`files` names {rel!r}, not a path inside the output folder")
        if not isinstance(sha, str) or not _HEX64.fullmatch(sha):
            raise _BadEntry(f"`files.{rel}` is {sha!r}, expected a SHA-256")


def _replace_outputs(out: Path, written: Sequence[Path], inputs: Sequence[Path],
                     cache: _Cache) -> list[str]:
    """Make this run's outputs replace the previous run's as a set.

    ``OUT/.outputs.json`` records each file a run wrote (relative path and SHA-256),
    signed with the cache key. A file the previous run recorded and this one did not
    write (``ppf_motor.h`` when ``ppf_file`` is now null, a figure of a run no longer in
    the manifest) is removed, but only while it is still a regular file with the recorded
    content: a file vibelab did not write, or one changed since, is never removed. Then
    this run's record replaces the old one. Without a cache key nothing is recorded or
    removed (:class:`CacheWarning` says the cache is not used).

    Returns
    -------
    list of str
        The files removed, relative to ``out``.
    """
    if not cache.enabled:
        return []
    out_abs = Path(os.path.abspath(out))
    now: dict[str, str] = {}
    for p in written:
        try:
            rel = Path(os.path.abspath(p)).relative_to(out_abs).as_posix()
            now[rel] = _sha256_file(out_abs / rel, follow=False)[0]
        except (ValueError, OSError):  # not under OUT, or gone: not recorded
            continue
    record = out / OUTPUTS_FILE
    previous = cache.read("/" + OUTPUTS_FILE, _validate_outputs, path=record)
    protected = {Path(p).resolve() for p in inputs}
    removed = []
    for rel, sha in (previous or {}).get("files", {}).items():
        target = out_abs / rel
        if rel in now or target.resolve() in protected:
            continue
        try:
            if not hmac.compare_digest(_sha256_file(target, follow=False)[0], sha):
                continue  # changed since vibelab wrote it: not vibelab's any more
            os.unlink(target)
            removed.append(rel)
        except OSError:  # gone already, or not a regular file: left alone
            continue
    cache.write("/" + OUTPUTS_FILE, {"format": 1, "files": now}, path=record)
    return removed


def _figure_target(spec, fig_dir: Path) -> Path:
    return fig_dir / f"run{spec.index:03d}_{_safe_name(Path(spec.file).stem)}.png"


def _outcome(spec, slot, hashed, cache, fig_dir, out, analyser_name, written):
    sha, size = hashed if hashed else (None, None)
    base = {"index": spec.index, "file": spec.file, "experiment": spec.experiment,
            "system": spec.system, "path": spec.path, "sha256": sha, "size_bytes": size}
    if slot[0] == "read":
        return RunOutcome(**base, status="failed", error=_one_line(f"{spec.path}: {slot[1]}"),
                          result={}, evidence={}, warnings=[], elapsed_s=0.0, cached=False,
                          bug=False, figure=None,
                          history=[f"read {spec.file}: failed ({slot[1]})"])
    cached = slot[0] == "cache"
    entry, key = slot[1], slot[2]
    run = entry["run"]
    figure = None if cached else slot[3]
    if cached and entry["figure"]:
        png = cache.read_file(f"{key}.png", entry["figure_sha256"], png=True)
        if png is not None:
            target = _figure_target(spec, fig_dir)
            written.append(_write_if_changed(target, png))
            figure = target.relative_to(out).as_posix()
    history = [
        f"read {spec.file} ({size} bytes, sha256 {sha})",
        f"analysed by {analyser_name} as {spec.experiment} ({spec.system}) with "
        f"parameters {json.dumps(json_safe(dict(spec.params)), sort_keys=True)}, vibelab "
        f"{entry.get('vibelab_version')}, at {entry.get('analysed_at')} in "
        f"{run.get('elapsed_s', 0.0):.3f} s",
    ]
    history += [f"analysis step: {_one_line(h)}" for h in
                (run.get("evidence") or {}).get("history", []) or [] if isinstance(h, str)]
    history.append(f"taken from the cache (key {key[:16]})" if cached
                   else f"stored in the cache (key {key[:16]})" if not run.get("bug")
                   else "not cached (internal error)")
    return RunOutcome(**base, status=run["status"], error=run.get("error"),
                      result=run.get("result") or {}, evidence=run.get("evidence") or {},
                      warnings=list(run.get("warnings") or []),
                      elapsed_s=float(run.get("elapsed_s", 0.0)), cached=cached,
                      bug=bool(run.get("bug")), figure=figure, history=history)


def _write_if_changed(path: Path, data: bytes) -> Path:
    """Write ``data`` atomically unless ``path`` holds exactly these bytes already.

    A cached rerun rewrites every figure; comparing first saves one fsync per file,
    most of such a rerun's time.
    """
    try:
        if read_regular(path, len(data), follow=False) == data:
            return path
    except OSError:  # absent, larger, or not a regular file: replaced
        pass
    path.parent.mkdir(exist_ok=True)
    return write_bytes(path, data)


def _default_summarise(system, run_dicts, *, rig=None):
    from .identify import summarise_system

    return summarise_system(system, run_dicts, rig=rig)


def _default_write_ppf(config, toml_path, header_path=None, *, provenance=None):
    from .identify import write_ppf

    return write_ppf(config, toml_path, header_path, provenance=provenance)


def _summarise(campaign, systems, outcomes, rig, out, summarise, write_ppf, created,
               rig_sha, written, force, cache, twin_of=None):
    summariser = _callable_name(summarise) if summarise is not None else \
        "vibelab.identify.summarise_system"
    summaries: dict = {}
    errors: dict = {}
    for system in systems:
        ok = [o for o in outcomes if o.system == system and o.status == "ok"]
        dicts = [{"file": o.file, "experiment": o.experiment, "system": o.system,
                  "result": o.result, "evidence": o.evidence, "warnings": o.warnings}
                 for o in ok]
        # as the cache stores them (JSON, NaN as null): a fresh run and a cached rerun of
        # the same results must give the same summary key
        dicts = json.loads(_dumps(json_safe(dicts)))
        entry = {"results": {k: None for k in SYSTEM_KEYS}, "summary": None, "figures": {},
                 "ppf": None, "error": None, "runs_used": [o.file for o in ok],
                 "cached": False}
        summaries[system] = entry
        twin_of = twin_of or _TwinRig(rig, None, rig_sha)
        # the twin check is part of a summary: another twin (by content, or the same
        # content named by another path, which results.json records) is another entry
        key = hashlib.sha256(json.dumps(
            {"format": _CACHE_FORMAT, "system": system, "runs": dicts, "rig_sha256": rig_sha,
             "twin_sha256": twin_of.sha256, "twin_file": twin_of.file,
             "summariser": summariser, "vibelab_version": __version__},
            sort_keys=True).encode()).hexdigest()
        index = f"summary-{key}.json"
        hit = None if force else cache.read(index, _summary_validator(system))
        if hit is not None and _restore_summary(hit, system, out, entry, written, cache):
            continue
        stored = _summarise_system(system, dicts, rig, out, summarise, write_ppf, created,
                                   rig_sha, campaign, entry, written, cache, twin_of)
        if entry["error"] is not None:
            errors[system] = entry["error"]
        elif stored is not None:
            cache.write(index, {"format": _CACHE_FORMAT, **stored})
    return summaries, errors


def _restore_summary(hit: dict, system: str, out: Path, entry: dict, written: list,
                     cache) -> bool:
    """Write a cached summary's files again; False when one of them is gone or is not the
    file its entry records (a miss).

    A system whose runs' results are unchanged has the same summary, PPF files and
    figures, so a cached rerun needs neither the identification nor matplotlib.
    """
    files = {}
    for rel, name in hit["files"].items():  # names checked by _summary_validator
        data = cache.read_file(name, name[-64:], png=rel.endswith(".png"))
        if data is None:
            return False
        files[rel] = data
    for rel, data in files.items():
        written.append(_write_if_changed(out / rel, data))
    entry.update(summary=hit["summary"], results=hit["results"], ppf=hit.get("ppf"),
                 figures=hit.get("figures", {}), cached=True)
    return True


def _summarise_system(system, dicts, rig, out, summarise, write_ppf, created, rig_sha,
                      campaign, entry, written, cache, twin_of) -> dict | None:
    """Summarise one system and write its PPF files and figures; what the cache keeps."""
    summarise = summarise or _default_summarise
    write_ppf = write_ppf or _default_write_ppf
    try:
        summary = summarise(system, dicts, rig=rig)
        full = json_safe(summary.to_dict())
    except VibelabError as exc:
        entry["error"] = _one_line(str(exc))
        return None
    except Exception as exc:  # a bug in the summary: recorded, the rest is written
        entry["error"] = _one_line(f"internal error {type(exc).__name__}: {exc}")
        return None
    entry["summary"] = full
    entry["results"] = {k: full.get(k) for k in SYSTEM_KEYS if k != "ppf_file"}
    entry["results"]["ppf_file"] = None
    produced: list[str] = []
    config = getattr(summary, "ppf", None)
    config = _check_on_twin(system, config, full, twin_of.rig, twin_of.sha256, entry,
                            twin_file=twin_of.file)
    if config is not None:
        toml_path, header = out / f"ppf_{system}.toml", out / f"ppf_{system}.h"
        provenance = {"vibelab_version": __version__, "created": created,
                      "rig": rig.path or rig.name, "rig_sha256": rig_sha,
                      "twin": twin_of.source, "twin_file": twin_of.file,
                      "twin_sha256": twin_of.sha256,
                      "manifest": campaign.path, "runs": entry["runs_used"]}
        try:
            write_ppf(config, toml_path, header, provenance=provenance)
        except VibelabError as exc:
            entry["error"] = _one_line(str(exc))
            return None
        written += [toml_path, header]
        produced += [toml_path.name, header.name]
        entry["results"]["ppf_file"] = toml_path.name
        entry["ppf"] = {"toml": toml_path.name, "header": header.name}
    try:
        figures = summary.figures() if hasattr(summary, "figures") else {}
    except Exception as exc:  # the numbers stand without their figures
        figures = {}
        entry["figure_error"] = _one_line(f"{type(exc).__name__}: {exc}")
    for name, fig in figures.items():
        target = out / FIGURE_DIR / f"{system}_{_safe_name(name)}.png"
        try:
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=FIGURE_DPI)
        finally:
            if getattr(fig.canvas, "manager", None) is not None:  # a pyplot figure
                import matplotlib.pyplot as plt

                plt.close(fig)
        written.append(write_bytes(target, buf.getvalue()))
        entry["figures"][name] = target.relative_to(out).as_posix()
        produced.append(entry["figures"][name])
    files = {}
    for rel in produced:
        data = read_regular(out / rel, CACHE_FILE_MAX_BYTES)
        name = f"summary-{hashlib.sha256(rel.encode()).hexdigest()[:12]}-" \
               f"{hashlib.sha256(data).hexdigest()}"
        cache.write_file(name, data)
        files[rel] = name
    return {"summary": full, "results": entry["results"], "ppf": entry["ppf"],
            "figures": entry["figures"], "files": files}


def _check_on_twin(system, config, full, rig, rig_sha, entry, twin_file=None):
    """The proposed PPF checked (and adjusted) on the rig's simulated twin before it is
    written (:func:`vibelab.twin.verify_ppf`): ``systems.<s>.ppf_check`` in
    ``results.json`` (the full evidence in ``details.json``), and the configuration to
    write, which says in its provenance whether it was verified and on which rig.
    ``rig`` is the twin's rig (the campaign's, or ``--twin``), ``rig_sha`` its
    fingerprint, ``twin_file`` the ``--twin`` path as given (None: the campaign's)."""
    from .identify import PpfConfig

    if not isinstance(config, PpfConfig):
        return config
    from .twin import verify_ppf

    rotor = full.get("rotor") if isinstance(full.get("rotor"), dict) else {}
    try:
        check = verify_ppf(config, rig, system, controller=full.get("best_controller"),
                           natural_frequency_hz=rotor.get("natural_frequency_hz"),
                           rig_sha256=rig_sha)
    except VibelabError as exc:  # the rig's parameters cannot be simulated
        from .twin import PpfCheck

        check = PpfCheck(False, None, twin=rig_sha, reason=_one_line(str(exc)))
    if check.config is None:  # not verifiable: written as proposed, and saying so
        prov = {**dict(config.provenance),
                "ppf_check": {"verified": False, "twin": rig_sha, "reason": check.reason}}
        config = dataclasses.replace(config, provenance=prov)
    else:
        config = check.config
    full_check = json_safe(check.to_dict())
    full_check["twin_file"] = twin_file
    slim = {k: full_check.get(k) for k in ("verified", "motions", "limits", "twin",
                                           "twin_file")}
    slim["motions"] = [{k: m.get(k) for k in ("name", "held", "min_margin_steps")}
                       for m in slim["motions"] or []]
    if not check.verified:
        slim["reason"] = check.reason
    slim["summary"] = check.summary()
    entry["results"]["ppf_check"] = slim
    if check.config is not None:  # the system's values are those of the PPF written
        res = entry["results"]
        res["acceleration_rad_s2"] = full["acceleration_rad_s2"] = config.acceleration_rad_s2
        res["avoid_bands_rad_s"] = full["avoid_bands_rad_s"] = [
            list(b) for b in config.avoid_bands_rad_s]
        if isinstance(res.get("dead_zone"), dict):
            res["dead_zone"] = full["dead_zone"] = {**res["dead_zone"],
                                                    "counts": config.dead_zone}
    full["ppf_check"] = full_check
    full["ppf"] = json_safe({
        "system": config.system, "omega_max_rad_s": config.omega_max_rad_s,
        "k_ppf": config.k_ppf, "alpha_rate": config.alpha_rate,
        "ramp_period_s": config.ramp_period_s, "dead_zone": config.dead_zone,
        "full_scale": config.full_scale,
        "practical_max_velocity_rad_s": config.practical_max_velocity_rad_s,
        "acceleration_rad_s_per_step": config.acceleration_rad_s_per_step,
        "acceleration_rad_s2": config.acceleration_rad_s2,
        "avoid_bands_rad_s": [list(b) for b in config.avoid_bands_rad_s]})
    return config


def _details(campaign, rig, rig_sha, outcomes, summaries, system_errors, hits,
             analyser_name, scheduler, jobs, created, cache) -> dict:
    import platform

    import numpy
    import scipy

    manifest_sha = _sha256_file(Path(campaign.path))[0]
    return {
        "created": created,
        "cache": {"hits": hits, "analysed": len(outcomes) - hits,
                  "refused": len(cache.refused)},
        "execution": {"scheduler": scheduler or ("serial" if jobs == 1 else "process pool"),
                      "jobs": jobs, "analyser": analyser_name},
        "experiments": list(EXPERIMENTS),
        "runs": [{"file": o.file, "experiment": o.experiment, "system": o.system,
                  "status": o.status, "error": o.error, "bug": o.bug,
                  "sha256": o.sha256, "size_bytes": o.size_bytes, "cached": o.cached,
                  "evidence": o.evidence, "warnings": o.warnings, "figure": o.figure,
                  "history": o.history} for o in outcomes],
        "systems": {s: {k: v for k, v in e.items() if k != "results"}
                    for s, e in summaries.items()},
        "system_errors": system_errors,
        "provenance": {
            "vibelab_version": __version__,
            "python": platform.python_version(),
            "numpy": numpy.__version__,
            "scipy": scipy.__version__,
            "manifest": {"path": campaign.path, "sha256": manifest_sha},
            "rig": {"name": rig.name, "path": rig.path, "sha256": rig_sha},
            "files": [{"file": o.file, "sha256": o.sha256, "size_bytes": o.size_bytes}
                      for o in outcomes],
        },
    }
