"""``taskc campaign``: many seeded trials of plan -> compile -> run, each with and without VS.

Trial ``i`` of a campaign seeded ``s`` has the seed ``s + i``: its plan is made with that seed
(cached in ``DIR/bundles/seed-<n>/``, so a resumed trial does not plan again), its faults are
drawn from the ranges with ``default_rng([s, i])`` (:mod:`taskc.run.fault_ranges`), and the
bundle is run twice on the same draw, closed loop (visual servoing) and ``--no-vs``, each with
run seed ``s + i``. A trial is a pure function of (spec, ranges, seed, index, vision, grasp):
the executor (local process pool or Ray) only decides where it runs.

``DIR`` holds:

* ``campaign.json``, the settings that define the campaign (spec and its sha256, ranges, seed,
  vision, grasp) and the code that runs it (``taskc``: the package version and a sha256 of its
  sources, :func:`code_fingerprint`). Rerunning into ``DIR`` with other settings, or with
  other code (a trial is a function of the code too), is refused.
* ``results.jsonl``, one JSON line per finished trial (:func:`run_trial`'s record), appended
  and flushed as each finishes; trials already in it are skipped on a rerun, and a last line
  cut short by a crash is dropped. Everything in a line but ``timing`` is deterministic.
* ``trials/<i>/faults.yaml`` (the drawn faults, a faults file) and
  ``trials/<i>/{vs,no_vs}/report.json`` (the run reports).
* ``summary.json``, ``summary.md`` and the plots, written by :mod:`taskc.run.campaign_summary`.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass
from pathlib import Path

from taskc.errors import TaskcError
from taskc.plan.artifact import file_sha256, rounded
from taskc.run.fault_ranges import DEFAULT_RANGES, DrawTargets, FaultRangesFile, draw_faults

CAMPAIGN_JSON = "campaign.json"
RESULTS_JSONL = "results.jsonl"
FORMAT = "taskc-campaign"


class CampaignError(TaskcError):
    """A campaign cannot start or go on: its directory, settings or executor do not fit."""


@dataclass(frozen=True)
class CampaignSettings:
    """What defines a campaign's trials (stored in ``campaign.json``; the trial count, the
    executor and the worker count are not part of it: they change no trial)."""

    spec: str  # absolute path
    spec_sha256: str
    ranges: dict  # FaultRangesFile, as JSON
    seed: int
    vision: str
    grasp: str
    recover: bool = False  # a third run per trial: closed loop with recovery (issue 14's column)

    def document(self) -> dict:
        fields = asdict(self)
        if not self.recover:  # campaigns made before the option existed stay resumable
            del fields["recover"]
        return {"format": FORMAT, "version": 1, **fields}

    def modes(self) -> list[tuple[str, bool, bool]]:
        """``(results key, no_vs, recover)`` of each run a trial makes on its draw."""
        return [("vs", False, False), ("no_vs", True, False)] + ([("vs_recover", False, True)] if self.recover
                                                                  else [])

    def ranges_file(self) -> FaultRangesFile:
        return FaultRangesFile.model_validate(self.ranges)


def campaign_settings(spec: str | Path, ranges: FaultRangesFile | None, seed: int,
                      vision: str, grasp: str = "friction", recover: bool = False) -> CampaignSettings:
    spec = Path(spec).resolve()
    if not spec.is_file():
        raise CampaignError(f"{spec}: no such spec file")
    ranges = ranges or DEFAULT_RANGES
    return CampaignSettings(str(spec), file_sha256(spec), ranges.model_dump(mode="json"), seed,
                            vision, grasp, recover)


@functools.cache
def code_fingerprint() -> dict:
    """``{"version", "code_sha256"}`` of the running taskc: the sha256 of its Python sources and
    controller templates (relative path and bytes of each, in path order), which decide a trial.

    Computed once per process, the first time it is needed: the code this process runs with,
    not whatever the files hold later."""
    import taskc

    root = Path(taskc.__file__).resolve().parent
    files = sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts)
    files += sorted((root / "data" / "templates").glob("*.yaml"))
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return {"version": taskc.__version__, "code_sha256": digest.hexdigest()}


def _check_code(path: Path, stored: dict, running: dict) -> None:
    made = stored.get("taskc")
    if made == running:
        return
    if made is None:
        made_by = "a taskc that did not record its code (before campaign.json held it)"
    else:
        made_by = f"taskc {made.get('version')} (code {str(made.get('code_sha256'))[:12]})"
    raise CampaignError(f"{path}: the campaign was made by {made_by}; this is taskc {running['version']} (code "
                        f"{running['code_sha256'][:12]}): resuming would mix trials of two versions. Rerun with "
                        "the code that made it, or into a fresh -o")


def open_campaign(directory: Path, settings: CampaignSettings) -> None:
    """Create ``directory`` for the campaign, or check that it holds this same campaign, made by
    this same code (:func:`code_fingerprint`)."""
    path = directory / CAMPAIGN_JSON
    running = code_fingerprint()
    wanted = {**settings.document(), "taskc": running}
    if path.is_file():
        try:
            stored = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError) as error:
            raise CampaignError(f"{path}: unreadable ({error}); remove {directory} or use another -o") from None
        wanted.pop("taskc")
        code = stored.pop("taskc", None)
        differ = sorted(k for k in set(wanted) | set(stored) if stored.get(k) != wanted.get(k))
        if differ:
            raise CampaignError(
                f"{directory} holds another campaign ({', '.join(differ)} "
                f"{'differs' if len(differ) == 1 else 'differ'}, see {path}): "
                "rerun it with the same spec, faults ranges, seed and vision to resume it, "
                "or pick another -o")
        _check_code(path, {"taskc": code} if code is not None else {}, running)
        return
    if directory.exists() and any(directory.iterdir()):
        raise CampaignError(f"{directory} is not empty and holds no {CAMPAIGN_JSON}: pick another -o")
    directory.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(wanted, indent=2) + "\n", encoding="utf-8")


def read_results(directory: Path) -> dict[int, dict]:
    """The finished trials in ``directory/results.jsonl`` by index. A last line cut short (a
    crash while writing) is dropped from the file."""
    path = directory / RESULTS_JSONL
    if not path.is_file():
        return {}
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    results: dict[int, dict] = {}
    for number, line in enumerate(lines):
        try:
            record = json.loads(line)
        except ValueError:
            if number == len(lines) - 1:
                path.write_text("".join(lines[:-1]), encoding="utf-8")
                break
            raise CampaignError(f"{path}:{number + 1}: not a JSON line; the file is corrupted") from None
        results[int(record["trial"])] = record
    return results


def append_result(directory: Path, record: dict) -> None:
    """Append one trial's line to ``results.jsonl``, flushed to disk (a line cut short by a
    crash was dropped by :func:`read_results` when the campaign started)."""
    with open(directory / RESULTS_JSONL, "a", encoding="utf-8") as stream:
        stream.write(json.dumps(record, sort_keys=True) + "\n")
        stream.flush()
        os.fsync(stream.fileno())


# --------------------------------------------------------------------------- one trial


@dataclass(frozen=True)
class TrialJob:
    """Everything a worker needs for one trial (picklable)."""

    settings: CampaignSettings
    directory: str
    index: int

    @property
    def seed(self) -> int:
        return self.settings.seed + self.index


def _bundle(job: TrialJob) -> tuple[Path | None, str | None]:
    """The trial's bundle (planned with the trial seed, cached in DIR/bundles/seed-N), or None
    and the planner's message. Planning builds its own world and graph, as ``taskc plan`` does."""
    from taskc.control import compile_bundle, write_bundle
    from taskc.graph import build_graph
    from taskc.plan.artifact import write_plan
    from taskc.plan.planner import plan_world
    from taskc.world import build_world

    cache = Path(job.directory) / "bundles" / f"seed-{job.seed}"
    if (cache / "bundle").is_dir():
        return cache / "bundle", None
    if (cache / "no_plan.txt").is_file():
        return None, (cache / "no_plan.txt").read_text(encoding="utf-8")
    cache.parent.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=f".seed-{job.seed}.", dir=cache.parent))
    world = build_world(job.settings.spec)
    graph = build_graph(world)
    outcome = plan_world(world, graph, job.settings.spec, work / "plan.json", job.seed)
    if outcome.success:
        write_plan(work / "plan.json", outcome.plan, outcome.timing)
        write_bundle(compile_bundle(outcome.plan, graph, world=world), work / "bundle")
    else:
        (work / "no_plan.txt").write_text(outcome.result.message, encoding="utf-8")
    shutil.rmtree(cache, ignore_errors=True)
    os.replace(work, cache)
    return _bundle(job)


def _targets(world, bundle_dir: Path) -> DrawTargets:
    from taskc.control.bundle import load_bundle
    from taskc.run.faults import FaultNames

    names = FaultNames.of(world)
    joints = tuple(n for n, kind in names.joint_types.items() if kind in ("revolute", "continuous"))
    grasps = [s.roles.object for s in load_bundle(bundle_dir).segments if s.kind == "grasp"]
    return DrawTargets(tuple(o.name for o in world.spec.objects), joints, grasps[0] if grasps else None)


def _outcome(report, bundle_kinds: list[str]) -> dict:
    """One run's line entry: success, failure (cause, segment and its kind), worst final error."""
    errors = [o for o in report.objects if o.position_error_m is not None]
    failure = report.failure
    segment = None if failure is None else failure.segment
    return {
        "success": report.success,
        "cause": None if failure is None else failure.cause.value,
        "segment": segment,
        "segment_kind": None if segment is None else bundle_kinds[segment],
        "position_error_m": max((o.position_error_m for o in errors), default=None),
        "angle_error_rad": max((o.angle_error_rad or 0.0 for o in errors), default=None),
        "visual_servoing_segments": [s.index for s in report.segments if s.visual_servoing],
    }


def _no_plan(message: str) -> dict:
    return {"success": False, "cause": "planning_failed", "segment": None, "segment_kind": None,
            "position_error_m": None, "angle_error_rad": None, "visual_servoing_segments": [],
            "message": message}


def run_trial(job: TrialJob) -> dict:
    """Plan (or reuse the cached plan), draw the faults, run VS and no-VS; the results line."""
    from taskc.control.bundle import load_bundle
    from taskc.run.report import write_report
    from taskc.run.runner import RunOptions, run_bundle, run_scene

    started = time.perf_counter()
    bundle_dir, message = _bundle(job)
    record: dict = {"trial": job.index, "seed": job.seed, "planned": bundle_dir is not None}
    timing = {"plan_s": time.perf_counter() - started}
    if bundle_dir is None:
        record.update(faults=[], fault_sizes={}, fault_size=0.0,
                      **{key: _no_plan(message) for key, _, _ in job.settings.modes()})
        return rounded({**record, "timing": timing})
    world, _ = run_scene(Path(job.settings.spec), job.settings.spec_sha256)
    draw = draw_faults(job.settings.ranges_file(), _targets(world, bundle_dir), job.settings.seed, job.index)
    trial_dir = Path(job.directory) / "trials" / f"{job.index:05d}"
    trial_dir.mkdir(parents=True, exist_ok=True)
    faults_file = trial_dir / "faults.yaml"
    faults_file.write_text(json.dumps({"version": 1, "faults": draw.faults}, indent=1) + "\n", encoding="utf-8")
    kinds = [s.kind for s in load_bundle(bundle_dir).segments]
    record.update(faults=draw.faults, fault_sizes=draw.sizes, fault_size=draw.size)
    for key, no_vs, recover in job.settings.modes():
        begun = time.perf_counter()
        options = RunOptions(seed=job.seed, vision=job.settings.vision, no_vs=no_vs, recover=recover,
                             grasp_mode=job.settings.grasp, faults_file=faults_file)
        report = run_bundle(bundle_dir, options).report
        write_report(trial_dir / key, report)
        record[key] = _outcome(report, kinds)
        timing[f"{key}_s"] = time.perf_counter() - begun
    timing["total_s"] = time.perf_counter() - started
    return rounded({**record, "timing": timing})


# --------------------------------------------------------------------------- executors

#: Called with each finished trial's record.
OnResult = Callable[[dict], None]


@contextlib.contextmanager
def _one_blas_thread() -> Iterator[None]:
    """Workers inherit one BLAS/OpenMP thread each (the pool already fills every core)."""
    names = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    before = {name: os.environ.get(name) for name in names}
    for name in names:
        os.environ.setdefault(name, "1")
    try:
        yield
    finally:
        for name, value in before.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _worker_ignores_ctrl_c() -> None:
    """Pool initializer: Ctrl-C is the parent's to handle (it stops the workers itself)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_local(jobs: list[TrialJob], workers: int, on_result: OnResult) -> None:
    """The jobs on a process pool of ``workers`` spawned processes; each result handed to
    ``on_result`` as it finishes. On Ctrl-C (or any error) the trials not finished are
    abandoned and the workers stopped at once; the finished ones have been handed over."""
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    if not jobs:
        return
    if workers == 1:
        for job in jobs:
            on_result(run_trial(job))
        return
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_worker_ignores_ctrl_c)
    try:
        with _one_blas_thread():  # the workers are spawned by submit, and inherit it
            pending = {pool.submit(run_trial, job) for job in jobs}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                on_result(future.result())
    except BaseException:
        # Python < 3.14 has no ProcessPoolExecutor.terminate_workers(): stop the running trials
        # through the pool's processes, or shutdown would wait for them to finish.
        for process in list(getattr(pool, "_processes", {}).values()):
            process.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def run_ray(jobs: list[TrialJob], address: str | None, on_result: OnResult) -> None:
    """The jobs as Ray tasks (one CPU each) on the Ray instance at ``address`` (None: the one
    already initialised in this process, else a new local one)."""
    if address is None:  # a local instance needs no token (Ray reads this when it is imported)
        os.environ.setdefault("RAY_AUTH_MODE", "disabled")
    try:
        import ray
    except ImportError:
        raise CampaignError("the Ray executor needs ray: pip install 'taskc[campaign]' "
                            "(or use --executor local)") from None
    if not jobs:
        return
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    remote = ray.remote(num_cpus=1)(run_trial)
    pending = [remote.remote(job) for job in jobs]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                on_result(ray.get(ref))
    finally:
        for ref in pending:
            ray.cancel(ref)


@dataclass(frozen=True)
class CampaignRun:
    """What :func:`run_campaign` did."""

    directory: Path
    ran: int
    skipped: int
    results: dict[int, dict]
    summary: dict


def run_campaign(directory: str | Path, settings: CampaignSettings, trials: int, executor: str = "local",
                 workers: int | None = None, ray_address: str | None = None,
                 on_result: OnResult | None = None) -> CampaignRun:
    """Run trials ``0 .. trials-1`` not yet in ``directory`` (resuming), then write the summary."""
    from taskc.run.campaign_summary import write_summary

    directory = Path(directory)
    open_campaign(directory, settings)
    results = read_results(directory)
    jobs = [TrialJob(settings, str(directory), i) for i in range(trials) if i not in results]

    def finished(record: dict) -> None:
        append_result(directory, record)
        results[int(record["trial"])] = record
        if on_result is not None:
            on_result(record)

    if executor == "local":
        run_local(jobs, workers or os.cpu_count() or 1, finished)
    elif executor == "ray":
        run_ray(jobs, ray_address, finished)
    else:
        raise CampaignError(f"unknown executor `{executor}` (executors: local, ray)")
    chosen = {i: results[i] for i in sorted(results) if i < trials}
    summary = write_summary(directory, settings, chosen)
    return CampaignRun(directory, len(jobs), trials - len(jobs), chosen, summary)
