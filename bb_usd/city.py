"""`bb-usd city`: many buildings at once, laid out on a street grid in one `city.usda`.

Folder layout:

    city.usda                    an assembly: one prim per building, referencing its building.usda
    buildings/B_0000/ ...        each building a complete bb-usd output folder

Each building is written by the pipeline's atomic publish (a temporary sibling folder, renamed
when complete), so a building folder that exists is whole. A rerun skips those, removes the
temporary folders a killed run left behind, and builds the rest; `city.usda` is written last,
by rename (`city_stage.py`), over every finished building. Each building comes in as a payload (or, on
request, a reference), and payloads stay per component inside each building: `city.usda` opened
with payloads unloaded reads no building layer at all, and a loaded building still reads no
geometry until its components are loaded.

Workers load the layout model and the text encoder once, not per building: the default executor
is a local process pool (loading in its initializer), `ray` runs the same jobs on Ray actors
(loading in their constructor). Each executor takes the jobs still to do and yields a result per
building as it finishes; resume, the summary and city.usda don't depend on which one ran.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import os
import secrets
import shutil
import socket
import statistics
import tempfile
import time
import traceback
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from multiprocessing import get_context
from pathlib import Path
from types import ModuleType
from typing import TypedDict

from tqdm import tqdm

from bb_usd.city_stage import ARCS, BUILDINGS_DIR, CITY_FILE, write_city_stage
from bb_usd.errors import BBError, InputError, one_line

MAX_PROMPT_CHARS = 2000
EXECUTORS = ("local", "ray")
RAY_INSTALL = "pip install 'bb-usd[ray]'"
RAY_CONNECT_TIMEOUT_S = 5.0

Result = tuple[str, float, str | None]  # building name, seconds, one-line error or None

DEFAULT_MIX = (
    "a three-storey red brick townhouse with a gable roof and two balconies",
    "a modern glass office tower with metal window frames",
    "a two-storey Victorian house with a porch, a chimney and a slate hip roof",
    "a small stucco cottage with a clay tile roof",
    "a five-storey concrete apartment block with balconies and a flat roof",
    "a single-storey corner shop with a fabric awning and a sign",
    "an industrial warehouse with a roller door and a shed roof",
    "a classical stone town hall with columns, steps and a dome",
    "a timber-framed rural house with a steep gable roof",
    "a four-storey office building with a curtain wall and rooftop units",
)


@dataclass(frozen=True)
class BuildingJob:
    index: int
    prompt: str
    seed: int

    @property
    def name(self) -> str:
        return f"B_{self.index:04d}"


@dataclass
class CitySummary:
    root: Path
    built: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)  # finished by an earlier run
    failed: dict[str, str] = field(default_factory=dict)  # name -> one-line reason
    seconds: dict[str, float] = field(default_factory=dict)  # name -> wall time of its build

    def lines(self) -> list[str]:
        done = len(self.built) + len(self.skipped)
        per = (
            f"{statistics.median(self.seconds.values()):.2f} s per building (median of {len(self.seconds)})"
            if self.seconds
            else "no building built in this run"
        )
        out = [
            f"city: {done} buildings done ({len(self.built)} built now, {len(self.skipped)} already there), "
            f"{len(self.failed)} failed; {per}; {self.root}"
        ]
        out += [f"failed {name}: {reason}" for name, reason in sorted(self.failed.items())]
        return out


def read_prompts(path: Path) -> list[str]:
    """One prompt per non-empty line; a line is at most MAX_PROMPT_CHARS characters."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"--prompts: cannot read {path}: {exc.__class__.__name__}") from None
    prompts = [line.strip() for line in text.splitlines() if line.strip()]
    if not prompts:
        raise InputError(f"--prompts: {path} holds no prompt")
    for number, prompt in enumerate(prompts, 1):
        if len(prompt) > MAX_PROMPT_CHARS:
            raise InputError(f"--prompts: {path} prompt {number} is longer than {MAX_PROMPT_CHARS} characters")
    return prompts


def city_jobs(count: int, prompts: list[str] | tuple[str, ...], seed: int) -> list[BuildingJob]:
    """Prompts are used in turn; building i gets seed `seed + i`, so the city is reproducible."""
    if count < 1:
        raise InputError(f"N: must be a positive number of buildings, got {count}")
    return [BuildingJob(i, prompts[i % len(prompts)], seed + i) for i in range(count)]


# --- the workers ---------------------------------------------------------------------------------


def _load_models(layout_source: str, threads: int) -> None:
    """Worker initializer: load what every building needs once per process, and share the CPU
    (torch's default of one thread per core in every worker oversubscribes it)."""
    import torch

    from bb_usd.assets.library import load_library
    from bb_usd.layout_sources import shipped_model
    from bb_usd.model.text import text_encoder

    torch.set_num_threads(threads)
    load_library()
    text_encoder()
    if layout_source == "model":
        shipped_model()


def _build_one(job: BuildingJob, buildings: Path, layout_source: str, bake_all: bool) -> Result:
    from bb_usd.options import BuildOptions
    from bb_usd.pipeline import generate

    start = time.perf_counter()
    try:
        generate(
            job.prompt,
            buildings / job.name,
            seed=job.seed,
            layout_source=layout_source,
            options=BuildOptions(bake_all=bake_all),
        )
    except BBError as exc:
        return job.name, time.perf_counter() - start, str(exc)
    except Exception as exc:  # a bug in one building must not take the city down: report it
        where = traceback.extract_tb(exc.__traceback__)[-1]
        return (
            job.name,
            time.perf_counter() - start,
            f"internal error: {type(exc).__name__}: {exc} ({Path(where.filename).name}:{where.lineno})",
        )
    return job.name, time.perf_counter() - start, None


# --- the run ----------------------------------------------------------------------------------


def _finished(folder: Path) -> bool:
    return (folder / "building.usda").is_file() and (folder / "layout.json").is_file()


def _remove_leftovers(buildings: Path) -> None:
    """Temporary folders of a run that was killed before it could publish or clean them."""
    for leftover in buildings.glob(".B_*"):
        if leftover.is_dir() and (".tmp-" in leftover.name or ".old-" in leftover.name):
            shutil.rmtree(leftover, ignore_errors=True)


@dataclass(frozen=True)
class BuildSettings:
    """What every building of one run shares; `buildings` is absolute, since a Ray worker's
    working directory is not ours."""

    buildings: Path
    layout_source: str
    bake_all: bool


def _run_local(todo: list[BuildingJob], workers: int | None, settings: BuildSettings) -> Iterator[Result]:
    cpus = os.cpu_count() or 1
    workers = min(workers or cpus, len(todo))
    # spawn, not fork: a forked worker would inherit this process's torch and pxr state
    with ProcessPoolExecutor(
        max_workers=workers,
        mp_context=get_context("spawn"),
        initializer=_load_models,
        initargs=(settings.layout_source, max(1, cpus // workers)),
    ) as pool:
        futures = [
            pool.submit(_build_one, job, settings.buildings, settings.layout_source, settings.bake_all) for job in todo
        ]
        for future in as_completed(futures):
            yield future.result()


class _RayBuilder:
    """A Ray actor's body: the models loaded once, then one building per `build` call."""

    def __init__(self, layout_source: str, threads: int):
        _load_models(layout_source, threads)

    def ready(self) -> None:
        """Returns once the models are loaded (or raises what stopped them loading)."""

    def build(self, job: BuildingJob, settings: BuildSettings) -> Result:
        return _build_one(job, settings.buildings, settings.layout_source, settings.bake_all)


def require_ray() -> None:
    if importlib.util.find_spec("ray") is None:
        raise InputError(f"--executor ray: ray is not installed; {RAY_INSTALL}")


def _host_port(address: str) -> tuple[str, str]:
    host, _, port = address.rpartition("://")[2].rpartition(":")
    return host.strip("[]"), port


def _probe_cluster(address: str) -> None:
    """Fail fast on a cluster that isn't there: Ray itself retries an unreachable address for minutes."""
    host, port = _host_port(address)
    if not port.isdigit():
        return  # not host:port (e.g. "auto"): Ray resolves it and reports its own error
    try:
        socket.create_connection((host, int(port)), timeout=RAY_CONNECT_TIMEOUT_S).close()
    except OSError as exc:
        raise BBError(f"--ray-address: cannot reach a Ray cluster at {address}: {exc}") from None


class _RayInit(TypedDict, total=False):
    """The keywords ray_session passes to ray.init, typed so that call is checked."""

    address: str | None
    include_dashboard: bool
    _temp_dir: str


@contextlib.contextmanager
def ray_session(address: str | None) -> Iterator[ModuleType]:
    """Connect to the cluster at `address`, or start a throwaway one on 127.0.0.1 whose files all
    go in one new folder under $RAY_TMPDIR (else $TMPDIR, else /tmp), removed afterwards."""
    if address is not None:
        _probe_cluster(address)
    if address is None or _host_port(address)[0] in ("127.0.0.1", "localhost", "::1"):
        # On Linux Ray binds every server to all interfaces and swaps 127.0.0.1 for the machine's
        # address; its single-machine mode (the default on macOS and Windows) keeps to loopback.
        # Ray reads this when it is imported.
        os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
    import ray

    import bb_usd

    scratch = None
    options: _RayInit = {"address": address}
    if address is None:
        scratch = tempfile.mkdtemp(prefix="bb-usd-ray-", dir=os.environ.get("RAY_TMPDIR"))
        options = {"address": "local", "include_dashboard": False, "_temp_dir": scratch}
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        # Given a token, Ray writes none to ~/.ray/auth_token; one per process, as Ray caches it.
        os.environ.setdefault("RAY_AUTH_TOKEN", secrets.token_hex(32))
    try:
        try:
            # Ray puts the driver's working directory first on every worker's sys.path; run from the
            # source tree, that would import its bb_usd (no model inside) instead of the installed one.
            with contextlib.chdir(Path(bb_usd.__file__).parent.parent):
                ray.init(logging_level=logging.WARNING, **options)
        except (ConnectionError, ValueError) as exc:
            what = "start a local cluster" if address is None else f"connect to {address}"
            raise BBError(f"ray: cannot {what}: {one_line(exc)}") from None
        yield ray
    finally:
        ray.shutdown()
        if scratch:
            shutil.rmtree(scratch, ignore_errors=True)


def _last_line(exc: BaseException) -> str:
    return next((line for line in reversed(str(exc).splitlines()) if line.strip()), type(exc).__name__)


def _run_ray(
    todo: list[BuildingJob], workers: int | None, settings: BuildSettings, address: str | None
) -> Iterator[Result]:
    with ray_session(address) as ray:
        cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        count = min(workers or cpus, len(todo))
        builder = ray.remote(num_cpus=1)(_RayBuilder)
        actors = [builder.remote(settings.layout_source, max(1, cpus // count)) for _ in range(count)]
        # An actor gets a building only once its models are loaded, so one the cluster has no CPU
        # for (more --workers than CPUs) holds no building back: the others do them all.
        calls = {actor.ready.remote(): actor for actor in actors}
        waiting = iter(todo)
        left = len(todo)
        while left:
            [done], _ = ray.wait(list(calls))
            actor = calls.pop(done)
            try:
                result = ray.get(done)
            except ray.exceptions.RayError as exc:  # models that failed to load, a worker killed
                raise BBError(f"ray: a worker failed: {_last_line(exc)}") from None
            if result is not None:  # None: the actor's `ready`
                left -= 1
                yield result
            job = next(waiting, None)
            if job is not None:
                calls[actor.build.remote(job, settings)] = actor


def generate_city(
    count: int,
    out_dir: Path,
    *,
    prompts: list[str] | tuple[str, ...] = DEFAULT_MIX,
    seed: int = 0,
    workers: int | None = None,
    layout_source: str = "model",
    bake_all: bool = True,
    executor: str = "local",
    ray_address: str | None = None,
    arc: str = "payload",
    progress: bool = False,
) -> CitySummary:
    """Generate `count` buildings into `out_dir` (resuming an earlier run there) and write
    city.usda over every finished one. Failures are collected, not raised. `executor="ray"`
    runs them on the Ray cluster at `ray_address`, or on a local one started for this call."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"--out: {out_dir} is a file, expected a folder")
    if workers is not None and workers < 1:
        raise InputError(f"--workers: must be a positive integer, got {workers}")
    if arc not in ARCS:
        raise InputError(f"--arcs: {arc!r} is not one of {', '.join(ARCS)}")
    if executor not in EXECUTORS:
        raise InputError(f"--executor: one of {', '.join(EXECUTORS)}, got {executor!r}")
    if executor == "ray":
        require_ray()
    jobs = city_jobs(count, prompts, seed)
    buildings = out_dir / BUILDINGS_DIR
    buildings.mkdir(parents=True, exist_ok=True)
    _remove_leftovers(buildings)
    summary = CitySummary(root=out_dir / CITY_FILE)
    todo = []
    for job in jobs:
        if _finished(buildings / job.name):
            summary.skipped.append(job.name)
        else:
            todo.append(job)
    if todo:
        settings = BuildSettings(buildings.absolute(), layout_source, bake_all)
        results = (
            _run_local(todo, workers, settings)
            if executor == "local"
            else _run_ray(todo, workers, settings, ray_address)
        )
        for name, seconds, error in tqdm(results, total=len(todo), desc="city", unit="building", disable=not progress):
            summary.seconds[name] = seconds
            if error is None:
                summary.built.append(name)
            else:
                summary.failed[name] = " ".join(error.split())
    finished = [job.name for job in jobs if _finished(buildings / job.name)]
    if finished:
        write_city_stage(out_dir, finished, arc)
    return summary
