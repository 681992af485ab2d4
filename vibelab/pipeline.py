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
   ``fig/`` and the HTML report (:mod:`vibelab.report`).

A run that cannot be analysed (a damaged file, a missing parameter, an analysis that
raises) is one ``"failed"`` entry with a one-line error; the others complete. Nothing
is printed here: the command line prints the outcome (:mod:`vibelab.commands.identify`).

The cache (``OUT/.cache``) holds one entry per run, keyed by the SHA-256 of the run
file's bytes, the experiment, system and manifest parameters, the rig file's content,
the vibelab version and the analysing function. A rerun analyses only the runs whose key
changed; touching a file without changing its bytes keeps its entry.

Every file is written by :mod:`vibelab.io.output` (temporary file, fsync, rename), with
the campaign's inputs protected, and ``OUT`` is locked against a second writer.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import io
import json
import math
import os
import re
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from . import __version__
from .errors import ConfigError, ParameterError, VibelabError
from .io.manifests import load_rig, load_runs
from .io.output import protecting, write_bytes, write_text
from .rig import EXPERIMENTS, Campaign, Rig

__all__ = [
    "CampaignIdentification",
    "RunOutcome",
    "identify_campaign",
    "cache_key",
    "default_jobs",
    "RESULTS_FILE",
    "DETAILS_FILE",
    "REPORT_FILE",
    "FIGURE_DIR",
    "CACHE_DIR",
]

RESULTS_FILE = "results.json"
DETAILS_FILE = "details.json"
REPORT_FILE = "report.html"
FIGURE_DIR = "fig"
CACHE_DIR = ".cache"
LOCK_FILE = ".lock"
#: Keys of a system in ``results.json``, in order (a contract, as the issue spells it).
SYSTEM_KEYS = ("stall_velocity_rad_s", "practical_max_velocity_rad_s", "max_jump_curve",
               "acceleration_rad_s2", "dead_zone", "avoid_bands_rad_s", "best_controller",
               "ppf_file")
#: Bumped when the layout of a cache entry changes (old entries are then misses).
_CACHE_FORMAT = 1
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


def jsonable(value):
    """``value`` as plain JSON types: numpy scalars/arrays to Python, NaN and inf to None.

    Mappings keep their (string) keys, tuples and arrays become lists; anything else
    that JSON cannot hold becomes its ``str``.
    """
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [jsonable(v) for v in value]
    tolist = getattr(value, "tolist", None)  # numpy scalars and arrays
    if callable(tolist):
        return jsonable(tolist())
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return str(value)


def _dumps(doc) -> str:
    return json.dumps(doc, indent=2, allow_nan=False, ensure_ascii=False) + "\n"


def _sha256_file(path: Path) -> tuple[str, int]:
    h = hashlib.sha256()
    n = 0
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
            n += len(block)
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
           "system": system, "params": jsonable(dict(params)), "rig_sha256": rig_sha256,
           "analyser": analyser, "vibelab_version": version}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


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
            doc = jsonable(analysis.to_dict())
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

    with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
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


def _worker_lost(message: str) -> dict:
    return {"status": "failed", "error": _one_line(message), "bug": True, "result": {},
            "evidence": {}, "warnings": [], "figure_png": None, "elapsed_s": 0.0}


def _check_scheduler(address: str) -> None:
    if address == "local" or re.fullmatch(r"(tcp|tls|inproc|ucx)://\S+", address):
        return
    raise ParameterError(
        f"--scheduler {address!r} is not a Dask scheduler address",
        hint="give tcp://HOST:PORT of a running dask scheduler, or 'local' to start one",
    )


@contextmanager
def _dask_client(address: str, jobs: int):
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
        cluster = distributed.LocalCluster(n_workers=jobs, threads_per_worker=1,
                                           processes=True, dashboard_address=None,
                                           silence_logs=logging.ERROR)
        try:
            with distributed.Client(cluster) as client:
                yield client
        finally:
            cluster.close()
        return
    try:
        client = distributed.Client(address, timeout=f"{SCHEDULER_TIMEOUT_S}s")
    except (OSError, TimeoutError) as exc:
        raise ParameterError(
            f"cannot reach the Dask scheduler at {address} ({_one_line(exc)})",
            hint="start it (dask scheduler) or check the address",
        ) from None
    with client:
        yield client


def _run_dask(tasks, address, jobs, on_done):
    import distributed

    with _dask_client(address, jobs) as client:
        futures = client.map(analyse_task, list(tasks), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        for fut in distributed.as_completed(futures):
            try:
                res = fut.result()
            except Exception as exc:  # a worker lost (KilledWorker ...): recorded
                res = _worker_lost(f"the Dask task failed ({type(exc).__name__}: {exc})")
            on_done(index[fut.key], res)


# --------------------------------------------------------------------------- the campaign
def _resolve_inputs(directory, rig) -> tuple[Campaign, Rig]:
    directory = Path(directory)
    if not directory.exists():
        raise ConfigError("campaign folder not found", path=directory,
                          hint="give the folder that holds runs.toml")
    campaign = load_runs(directory)
    if rig is None:
        if campaign.rig is None:
            raise ConfigError(
                "the manifest names no rig", path=campaign.path,
                hint="add rig = \"rig.toml\" to runs.toml or pass --rig",
            )
        rig = campaign.rig
    return campaign, load_rig(rig)


def _check_out(out: Path, inputs: Sequence[Path], systems: Sequence[str]) -> None:
    if out.exists() and not out.is_dir():
        raise ParameterError("is a file, not a folder", path=out,
                             hint="give a folder for the results (created if missing)")
    out_r = out.resolve()
    names = [RESULTS_FILE, DETAILS_FILE, REPORT_FILE, LOCK_FILE]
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
    """Hold an exclusive lock on ``OUT/.lock`` (refused at once if another holds it)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX: no lock
        yield
        return
    fd = os.open(out / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ParameterError(
                "another vibelab identify is writing into this folder", path=out,
                hint="wait for it to finish, or write to another --out",
            ) from None
        yield
    finally:
        os.close(fd)


def _safe_name(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("._") or "run"


def _read_cache(path: Path) -> dict | None:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None  # absent or damaged: a miss
    return doc if isinstance(doc, dict) and doc.get("format") == _CACHE_FORMAT else None


def identify_campaign(directory, out, *, rig=None, jobs: int | None = None,
                      scheduler: str | None = None, force: bool = False,
                      analyse: Callable | None = None, summarise: Callable | None = None,
                      write_ppf: Callable | None = None,
                      progress: Callable[[int, int, str], None] | None = None,
                      report: bool = True) -> CampaignIdentification:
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

    Returns
    -------
    CampaignIdentification

    Raises
    ------
    ConfigError
        No manifest, a bad manifest, no rig or a bad rig (nothing is analysed).
    ParameterError
        ``jobs`` < 1, a bad scheduler address or one that cannot be reached, an output
        folder that is a file or would overwrite an input, or one another run is
        writing into.
    """
    t_wall = time.perf_counter()
    if jobs is not None and (isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1):
        raise ParameterError(f"jobs must be a whole number >= 1, got {jobs!r}",
                             hint="give the number of worker processes, e.g. --jobs 2")
    if scheduler is not None:
        _check_scheduler(scheduler)
    jobs = default_jobs() if jobs is None else jobs
    campaign, rig = _resolve_inputs(directory, rig)
    out = Path(out)
    inputs = [Path(campaign.path).resolve()] + [Path(r.path).resolve() for r in campaign]
    if rig.path is not None:
        inputs.append(Path(rig.path).resolve())
    systems = list(dict.fromkeys(r.system for r in campaign))
    _check_out(out, inputs, systems)
    out.mkdir(parents=True, exist_ok=True)
    analyser_name = _callable_name(analyse) if analyse is not None else \
        "vibelab.identify.analyse_file"
    rig_sha = _rig_fingerprint(rig)
    created = datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z")
    with _locked(out), protecting(inputs):
        cache_dir = out / CACHE_DIR
        fig_dir = out / FIGURE_DIR
        cache_dir.mkdir(exist_ok=True)
        fig_dir.mkdir(exist_ok=True)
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
        rig_payload = _rig_payload(rig)
        for spec in campaign:
            i = spec.index
            try:
                sha, size = _sha256_file(Path(spec.path))
            except FileNotFoundError:
                slots[i] = ("read", "run file not found (check its name in runs.toml)")
                tick(i)
                continue
            except OSError as exc:
                slots[i] = ("read", f"cannot read the run file ({exc.strerror or exc})")
                tick(i)
                continue
            hashes[i] = (sha, size)
            key = cache_key(sha, spec.experiment, spec.system, spec.params, rig_sha,
                            analyser_name, file_name=str(spec.file))
            entry = None if force else _read_cache(cache_dir / f"{key}.json")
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
                "vibelab_version": __version__, "run": jsonable(res),
                "figure": png is not None}
            if png is not None:
                write_bytes(cache_dir / f"{key}.png", png)
            if not res.get("bug"):  # a bug may be fixed without a version change
                write_text(cache_dir / f"{key}.json", _dumps(entry))
            slots[i] = ("new", entry, key)  # the figure is read back from the cache:
            # holding every run's PNG until the end would grow memory with the campaign
            tick(i)

        tasks = [t for _, t, _ in todo]
        if scheduler is not None:
            _run_dask(tasks, scheduler, jobs, on_done)
        elif jobs == 1 or len(tasks) <= 1:
            _run_serial(tasks, on_done)
        else:
            _run_pool(tasks, min(jobs, len(tasks)), on_done)

        outcomes = []
        hits = 0
        for spec in campaign:
            outcomes.append(_outcome(spec, slots[spec.index], hashes[spec.index], cache_dir,
                                     fig_dir, out, analyser_name, written))
            hits += outcomes[-1].cached
        summaries, system_errors = _summarise(campaign, systems, outcomes, rig, out,
                                              summarise, write_ppf, created, rig_sha,
                                              written, force)
        results = {
            "vibelab_version": __version__,
            "created": created,
            "rig": {"name": rig.name, "path": rig.path, "sha256": rig_sha},
            "runs": [o.to_results() for o in outcomes],
            "systems": {s: summaries[s]["results"] for s in systems},
        }
        details = _details(campaign, rig, rig_sha, outcomes, summaries, system_errors,
                           hits, analyser_name, scheduler, jobs, created)
        written.append(write_text(out / RESULTS_FILE, _dumps(results)))
        written.append(write_text(out / DETAILS_FILE, _dumps(details)))
        if report:
            from .report import write_report

            written.append(write_report(out))
    return CampaignIdentification(
        out=out, results=results, details=details, runs=tuple(outcomes), cache_hits=hits,
        analysed=n - hits, system_errors=system_errors, written=tuple(written),
        elapsed_s=time.perf_counter() - t_wall)


def _outcome(spec, slot, hashed, cache_dir, fig_dir, out, analyser_name, written):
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
    figure = None
    if entry.get("figure"):
        png = _read_bytes(cache_dir / f"{key}.png")
        if png is not None:
            target = fig_dir / f"run{spec.index:03d}_{_safe_name(Path(spec.file).stem)}.png"
            written.append(_write_if_changed(target, png))
            figure = target.relative_to(out).as_posix()
    history = [
        f"read {spec.file} ({size} bytes, sha256 {sha})",
        f"analysed by {analyser_name} as {spec.experiment} ({spec.system}) with "
        f"parameters {json.dumps(jsonable(dict(spec.params)), sort_keys=True)}, vibelab "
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
        if path.stat().st_size == len(data) and path.read_bytes() == data:
            return path
    except OSError:
        pass
    return write_bytes(path, data)


def _read_bytes(path: Path) -> bytes | None:
    try:
        return path.read_bytes()
    except OSError:
        return None


def _default_summarise(system, run_dicts, *, rig=None):
    from .identify import summarise_system

    return summarise_system(system, run_dicts, rig=rig)


def _default_write_ppf(config, toml_path, header_path=None, *, provenance=None):
    from .identify import write_ppf

    return write_ppf(config, toml_path, header_path, provenance=provenance)


def _summarise(campaign, systems, outcomes, rig, out, summarise, write_ppf, created,
               rig_sha, written, force=False):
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
        dicts = json.loads(_dumps(jsonable(dicts)))
        entry = {"results": {k: None for k in SYSTEM_KEYS}, "summary": None, "figures": {},
                 "ppf": None, "error": None, "runs_used": [o.file for o in ok],
                 "cached": False}
        summaries[system] = entry
        key = hashlib.sha256(json.dumps(
            {"format": _CACHE_FORMAT, "system": system, "runs": dicts, "rig_sha256": rig_sha,
             "summariser": summariser, "vibelab_version": __version__},
            sort_keys=True).encode()).hexdigest()
        index = out / CACHE_DIR / f"summary-{key}.json"
        hit = None if force else _read_cache(index)
        if hit is not None and _restore_summary(hit, system, out, entry, written):
            continue
        stored = _summarise_system(system, dicts, rig, out, summarise, write_ppf, created,
                                   rig_sha, campaign, entry, written)
        if entry["error"] is not None:
            errors[system] = entry["error"]
        elif stored is not None:
            write_text(index, _dumps({"format": _CACHE_FORMAT, **stored}))
    return summaries, errors


def _restore_summary(hit: dict, system: str, out: Path, entry: dict, written: list) -> bool:
    """Write a cached summary's files again; False when one of them is gone (a miss).

    A system whose runs' results are unchanged has the same summary, PPF files and
    figures, so a cached rerun needs neither the identification nor matplotlib.
    """
    files = {rel: out / CACHE_DIR / name for rel, name in hit.get("files", {}).items()}
    if not all(p.is_file() for p in files.values()):
        return False
    for rel, src in files.items():
        written.append(_write_if_changed(out / rel, src.read_bytes()))
    entry.update(summary=hit["summary"], results=hit["results"], ppf=hit.get("ppf"),
                 figures=hit.get("figures", {}), cached=True)
    return True


def _summarise_system(system, dicts, rig, out, summarise, write_ppf, created, rig_sha,
                      campaign, entry, written) -> dict | None:
    """Summarise one system and write its PPF files and figures; what the cache keeps."""
    summarise = summarise or _default_summarise
    write_ppf = write_ppf or _default_write_ppf
    try:
        summary = summarise(system, dicts, rig=rig)
        full = jsonable(summary.to_dict())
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
    config = _check_on_twin(system, config, full, rig, rig_sha, entry)
    if config is not None:
        toml_path, header = out / f"ppf_{system}.toml", out / f"ppf_{system}.h"
        provenance = {"vibelab_version": __version__, "created": created,
                      "rig": rig.path or rig.name, "rig_sha256": rig_sha,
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
        name = f"summary-{hashlib.sha256(rel.encode()).hexdigest()[:12]}-" \
               f"{hashlib.sha256((out / rel).read_bytes()).hexdigest()}"
        write_bytes(out / CACHE_DIR / name, (out / rel).read_bytes())
        files[rel] = name
    return {"summary": full, "results": entry["results"], "ppf": entry["ppf"],
            "figures": entry["figures"], "files": files}


def _check_on_twin(system, config, full, rig, rig_sha, entry):
    """The proposed PPF checked (and adjusted) on the rig's simulated twin before it is
    written (:func:`vibelab.twin.verify_ppf`): ``systems.<s>.ppf_check`` in
    ``results.json`` (the full evidence in ``details.json``), and the configuration to
    write, which says in its provenance whether it was verified and on which rig."""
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
    full_check = jsonable(check.to_dict())
    slim = {k: full_check.get(k) for k in ("verified", "motions", "limits", "twin")}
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
    full["ppf"] = jsonable({
        "system": config.system, "omega_max_rad_s": config.omega_max_rad_s,
        "k_ppf": config.gain, "alpha_rate": config.alpha_rate,
        "ramp_period_s": config.ramp_period_s, "dead_zone": config.dead_zone,
        "full_scale": config.full_scale,
        "practical_max_velocity_rad_s": config.practical_max_velocity_rad_s,
        "acceleration_rad_s_per_step": config.acceleration_rad_s_per_step,
        "acceleration_rad_s2": config.acceleration_rad_s2,
        "avoid_bands_rad_s": [list(b) for b in config.avoid_bands_rad_s]})
    return config


def _details(campaign, rig, rig_sha, outcomes, summaries, system_errors, hits,
             analyser_name, scheduler, jobs, created) -> dict:
    import platform

    import numpy
    import scipy

    manifest_sha = _sha256_file(Path(campaign.path))[0]
    return {
        "created": created,
        "cache": {"hits": hits, "analysed": len(outcomes) - hits},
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
