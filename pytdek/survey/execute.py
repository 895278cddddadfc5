"""The Dask side of a survey: the cluster, one task per run, progress and Ctrl-C.

Each task runs the ordinary pipeline (``python -m pytdek run BASE --set ...``, what
``./tdek BASE`` runs) in a subprocess with its own ``OMP_NUM_THREADS``, so a survey run is
the run a user would type by hand. Clusters: an embedded ``LocalCluster`` (worker threads
in this process: a task only waits on its subprocess; workers x OpenMP threads per run =
the machine's cores), a running scheduler by address, or a dask-jobqueue ``SLURMCluster``
/ ``PBSCluster`` from ``[cluster]``. State stays on disk (pytdek.survey.index), so the
scheduler can be lost at any time.

Stopping: the client writes ``output_dir/.survey_stop``; each task polls it, sends
SIGTERM to its run's process group (the engine writes a checkpoint and exits 143) and
records the run as interrupted. Each run holds ``.survey_run.lock`` (fcntl.flock), also
in its subprocess, so a run left going by a killed survey is waited for, never doubled.
The subprocess also gets SIGTERM if the survey process dies (``TDEK_DIE_WITH_PARENT``).
"""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from . import index

#: how often a task looks at its subprocess and the stop file
POLL_S = 0.5
#: how long a stopped run may take to write its checkpoint before it is killed
STOP_GRACE_S = 300.0
#: how long the client waits for the runs to stop after Ctrl-C
STOP_WAIT_S = STOP_GRACE_S + 30.0
#: variables of the client's environment that the runs need as they are
PASSED_ENV = ("TDEK_ENGINE", "TDEK_STAR_CACHE", "OMP_WAIT_POLICY")
DIE_WITH_PARENT_ENV = "TDEK_DIE_WITH_PARENT"


def machine_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def sizing(n_runs: int, workers: int | None, threads: int | None,
           cores: int | None = None) -> tuple[int, int]:
    """(workers, OpenMP threads per run) with workers x threads = cores unless both given.
    Neither given: as many workers as runs (at most the cores), the cores shared out."""
    cores = machine_cores() if cores is None else cores
    if workers and threads:
        return workers, threads
    if threads:
        return max(1, cores // threads), threads
    if workers:
        return workers, max(1, cores // workers)
    workers = max(1, min(n_runs, cores))
    return workers, max(1, cores // workers)


def run_env(threads: int) -> dict:
    env = {key: os.environ[key] for key in PASSED_ENV if key in os.environ}
    env.setdefault("OMP_WAIT_POLICY", "passive")
    env["OMP_NUM_THREADS"] = str(threads)
    return env


def local_cluster(workers: int):
    from distributed import LocalCluster
    # ':0': the dashboard (if bokeh is installed) on a free port, never a clash with another
    return LocalCluster(n_workers=workers, threads_per_worker=1, processes=False,
                        dashboard_address=":0")


def jobqueue_cluster(cfg: dict, threads_per_run: int):
    """A dask-jobqueue cluster for ``[cluster]``: each batch job books ``cores`` cores and
    ``memory`` for ``walltime`` and runs one Dask worker with cores // threads_per_run
    task slots (one run each)."""
    from dask.utils import parse_bytes
    from dask_jobqueue import PBSCluster, SLURMCluster
    cores = cfg["cores"]
    slots = max(1, cores // min(threads_per_run, cores))
    common = {"cores": slots, "processes": 1, "memory": cfg["memory"], "walltime": cfg["walltime"],
              "job_name": "tdek-survey", "python": sys.executable,
              "job_extra_directives": list(cfg.get("job_extra_directives", [])),
              "job_script_prologue": [f"export OMP_NUM_THREADS={threads_per_run}"]}
    for key in ("queue", "account", "log_directory", "local_directory"):
        if key in cfg:
            common[key] = cfg[key]
    if cfg["kind"] == "slurm":
        return SLURMCluster(job_cpu=cores, **common)
    mem_mb = parse_bytes(cfg["memory"]) // 2**20
    return PBSCluster(resource_spec=f"select=1:ncpus={cores}:mem={mem_mb}mb", **common)


def _signal_group(pid: int, sig: int) -> None:
    try:
        os.killpg(pid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def _supervise(cmd, env, cwd, stdout_path: Path, stderr_path: Path | None, stop: Path,
               keep_fds=(), header: str = "") -> tuple[int, bool]:
    """Run ``cmd`` in its own process group until it exits; on the stop file, SIGTERM it
    (SIGKILL after STOP_GRACE_S). Returns (exit status, stopped)."""
    full_env = {**os.environ, **env, DIE_WITH_PARENT_ENV: str(os.getpid())}
    with open(stdout_path, "a") as out, \
            (open(stderr_path, "w") if stderr_path else open(os.devnull, "w")) as err:
        out.write(header)
        out.flush()
        proc = subprocess.Popen(cmd, cwd=cwd, env=full_env, stdin=subprocess.DEVNULL, stdout=out,
                                stderr=err if stderr_path else subprocess.STDOUT,
                                start_new_session=True, pass_fds=tuple(keep_fds))
        stopped, deadline = False, None
        while True:
            try:
                rc = proc.wait(timeout=POLL_S)
                break
            except subprocess.TimeoutExpired:
                pass
            if not stopped and stop.exists():
                stopped, deadline = True, time.monotonic() + STOP_GRACE_S
                _signal_group(proc.pid, signal.SIGTERM)
            elif stopped and time.monotonic() > deadline:
                _signal_group(proc.pid, signal.SIGKILL)
        if stopped:
            _signal_group(proc.pid, signal.SIGKILL)  # nothing of the run outlives it
    return rc, stopped


def star_task(job: dict) -> dict:
    """Find or relax one star in the shared cache (``python -m pytdek prepare-star``)."""
    log = Path(job["log"])
    log.parent.mkdir(parents=True, exist_ok=True)
    stop = Path(job["stop_file"])
    if stop.exists():
        return {"star": job["label"], "returncode": None}
    cmd = [sys.executable, "-m", "pytdek", "prepare-star", job["base"], *job["set_args"]]
    t0 = time.monotonic()
    rc, _ = _supervise(cmd, job["env"], job["cwd"], log, None, stop,
                       header=f"=== star {job['label']} for run {job['for_run']}\n")
    return {"star": job["label"], "returncode": rc, "wall_s": time.monotonic() - t0}


def run_task(job: dict, star=None) -> dict:
    """One run, retried up to ``job['retries']`` times; returns its final record.
    ``star`` is the result of the star task it waits for (or None)."""
    run_dir = Path(job["run_dir"])
    stop = Path(job["stop_file"])
    record = dict(job["record"])
    run_dir.mkdir(parents=True, exist_ok=True)
    with open(run_dir / index.RUN_LOCK_FILE, "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # a run left going by a killed survey ends first
        restart = job["restart"]
        attempts_left = 1 + job["retries"]
        while attempts_left > 0 and not stop.exists():
            attempts_left -= 1
            use_restart = restart and (run_dir / index.CHECKPOINT_MARK).exists()
            if not use_restart:
                record["wall_s"] = 0.0
            record.update(status="running", attempts=record.get("attempts", 0) + 1,
                          restarted=use_restart)
            index.write_record(run_dir, record)
            cmd = [sys.executable, "-m", "pytdek", "run", job["base"],
                   *(job["set_restart"] if use_restart else job["set_fresh"])]
            header = (f"=== attempt {record['attempts']} "
                      f"({'restart from checkpoint' if use_restart else 'fresh'})\n")
            t0 = time.monotonic()
            rc, stopped = _supervise(cmd, job["env"], job["cwd"], run_dir / index.STDOUT_LOG,
                                     run_dir / index.STDERR_LOG, stop, (lock.fileno(),), header)
            record["wall_s"] += time.monotonic() - t0
            record["returncode"] = rc
            if rc == 0 and index._outputs_present(run_dir, record["params"]):
                record.update(status="completed", error=None, stderr_tail=[])
                break
            if stopped:
                record["status"] = "interrupted"
                break
            tail = index.stderr_tail(run_dir)
            record.update(status="failed", stderr_tail=tail,
                          error=tail[-1] if tail else f"exit status {rc}")
            restart = False  # a retry starts afresh
        index.write_record(run_dir, record)
    return record


def run_all(client, star_jobs: list, run_jobs: list, progress, stop_file: Path) -> bool:
    """Submit the star tasks, then the runs (each after its star); report every finished
    run to ``progress``. Returns False when stopped by Ctrl-C (SIGINT) or SIGTERM (cli.py)."""
    stars = {}
    for job in star_jobs:
        stars[job["label"]] = client.submit(star_task, job, key=f"star-{job['label']}", pure=False)
    futures = {}
    for job in run_jobs:
        dep = stars.get(job.get("star"))
        futures[job["name"]] = client.submit(run_task, job, dep, key=f"run-{job['name']}",
                                             pure=False)
    pending = dict(futures)
    try:
        while pending:
            time.sleep(POLL_S)
            for name, fut in list(pending.items()):
                if fut.done():
                    del pending[name]
                    progress.finished(name, _result(fut, name))
            progress.tick(pending)
        return True
    except KeyboardInterrupt:
        stop_file.touch()
        progress.note("stopping: running runs write a checkpoint and stop "
                      "(Ctrl-C again to leave at once); re-run the command to resume")
        deadline = time.monotonic() + STOP_WAIT_S
        try:
            while pending and time.monotonic() < deadline:
                time.sleep(POLL_S)
                for name, fut in list(pending.items()):
                    if fut.done():
                        del pending[name]
        except KeyboardInterrupt:
            pass
        return False


def _result(fut, name: str) -> dict | None:
    try:
        return fut.result()
    except Exception as err:  # the task itself broke: the run's record says what it knew
        return {"name": name, "status": "failed", "error": f"survey task error: {err!r}"}


def die_with_parent() -> None:
    """Called at the start of ``python -m pytdek``: when a survey task started this
    process, ask Linux to send it SIGTERM if the task's process dies (then the engine
    writes its checkpoint), and do it now if that already happened."""
    parent = os.environ.pop(DIE_WITH_PARENT_ENV, None)  # for this process only
    if not parent or not sys.platform.startswith("linux"):
        return
    try:
        import ctypes
        pr_set_pdeathsig = 1
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGTERM)
    except (OSError, AttributeError):
        return
    if os.getppid() != int(parent):
        os.kill(os.getpid(), signal.SIGTERM)
