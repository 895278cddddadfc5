"""`./tdek survey FILE.toml` and `python -m pytdek survey-report DIR`.

survey: validate the file and every run (``tdek --check``; exit 2 for an invalid file,
nothing run), decide per run what to do (skip / restart / fresh, pytdek.survey.index),
relax the missing stars first (one task per star, in parallel), run the rest on Dask,
then write survey_index.json, survey.csv and the plots. Exit 0 when every run completed,
1 when some failed, 130 when stopped by Ctrl-C or SIGTERM (re-run the command to resume).
survey-report: redraw the plots from survey.csv (and the run directories for Mdot).
"""

from __future__ import annotations

import os
import signal
import sys
import time
from pathlib import Path

from ..engine import EngineError
from . import execute, index, report, spec

EXIT_OK, EXIT_FAILED, EXIT_INVALID, EXIT_STOPPED = 0, 1, 2, 130


def _error(text: str) -> None:
    print(f"tdek: error: {text}", file=sys.stderr)


class Progress:
    """A tqdm bar of finished runs (done / running / failed, ETA) on a terminal; plain
    lines otherwise (one per finished run)."""

    def __init__(self, total: int, done: int, failed: int, records_dir: Path):
        self.total, self.done, self.failed = total, done, failed
        self.records_dir = records_dir
        self.t0 = time.monotonic()
        self.finished_here = 0
        self.records: dict = {}
        self.bar = None
        self.running = 0
        if sys.stdout.isatty():
            import shutil
            from tqdm import tqdm
            # a terminal that reports no size (0 x 0) gets shutil's 80 x 24, not a hidden bar
            size = shutil.get_terminal_size()
            self.bar = tqdm(total=total, initial=done + failed, unit="run", file=sys.stdout,
                            ncols=size.columns, nrows=size.lines)
            self._postfix(0)

    def _postfix(self, running: int) -> None:
        self.running = running
        if self.bar is not None:
            self.bar.set_postfix_str(f"done {self.done}, running {running}, failed {self.failed}")

    def note(self, text: str) -> None:
        if self.bar is not None:
            self.bar.write(f"survey: {text}")
        else:
            print(f"survey: {text}", flush=True)

    def tick(self, pending: dict) -> None:
        if self.bar is None:
            return
        running = 0
        for name in pending:
            rec = index.read_record(self.records_dir / name)
            running += bool(rec and rec.get("status") == "running")
        self._postfix(running)
        self.bar.refresh()

    def finished(self, name: str, record: dict | None) -> None:
        record = record or {"status": "failed", "error": "no result"}
        self.records[name] = record
        self.finished_here += 1
        ok = record["status"] == "completed"
        self.done += ok
        self.failed += record["status"] == "failed"
        left = self.total - self.done - self.failed
        elapsed = time.monotonic() - self.t0
        if self.bar is not None:
            self._postfix(max(0, self.running - 1))
            self.bar.update(1)
            if not ok:
                self.bar.write(f"survey: {name}: {record['status']}: {record.get('error') or ''}")
            return
        eta = elapsed / self.finished_here * left
        what = (f"completed in {record.get('wall_s', 0):.1f} s" if ok
                else f"{record['status']}: {record.get('error') or ''}")
        print(f"survey: [{self.done + self.failed}/{self.total}] {name} {what} "
              f"(done {self.done}, failed {self.failed}, left {left}, ETA {eta:.0f} s)",
              flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _resolve_all(survey) -> tuple[dict, dict]:
    """{name: resolved params} of the runs the engine accepts, {name: message} of the rest."""
    params, errors = {}, {}
    for run in survey.runs:
        try:
            params[run.name] = spec.resolve_run(survey, run)
        except EngineError as err:
            errors[run.name] = str(err).strip().splitlines()[-1] if str(err).strip() \
                else f"tdek --check exited with {err.status}"
    return params, errors


def _star_jobs(survey, todo: list, params: dict, base_job: dict) -> tuple[list, dict]:
    """One star task per distinct star missing from the cache; {run name: star label}."""
    from .. import star_cache
    from ..pipeline import cached_star_key
    jobs, star_of = {}, {}
    for run in todo:
        p = params[run.name]
        if p["run"]["scene"] != "tde" or p["star"]["ic_file"]:
            continue
        key = cached_star_key(p)
        label = f"N{key['n_particles']}_gamma{key['gamma']:g}"
        if star_cache.lookup(**key) is not None:
            continue
        star_of[run.name] = label
        if label not in jobs:
            jobs[label] = {**base_job, "label": label, "for_run": run.name,
                           "set_args": spec.set_arguments(run, restart=False),
                           "log": str(survey.output_dir / "stars" / f"star_{label}.log")}
    return list(jobs.values()), star_of


def _client(survey, scheduler: str | None, n_runs: int):
    """(client, cluster or None, threads per run)."""
    from distributed import Client
    if scheduler:  # the running cluster has its own workers; each run gets threads_per_run
        return Client(scheduler), None, survey.threads_per_run or 1
    if survey.cluster:
        threads = survey.threads_per_run or 1
        cluster = execute.jobqueue_cluster(survey.cluster, threads)
        cluster.scale(jobs=survey.cluster.get("jobs", 1))
        return Client(cluster), cluster, threads
    workers, threads = execute.sizing(n_runs, survey.workers, survey.threads_per_run)
    cluster = execute.local_cluster(workers)
    return Client(cluster), cluster, threads


def _stop_on_term(signum, frame):
    raise KeyboardInterrupt


def survey(path: str, scheduler: str | None = None, job_script: bool = False, collect: bool = False) -> int:
    """The `survey` command; a Ctrl-C outside the runs (checking, plotting) also exits 130,
    the state on disk being whole at every moment (atomic records). SIGTERM (``kill PID``)
    stops it the same way: a survey started in the background by a script has SIGINT
    ignored, and a batch system ends a job with SIGTERM."""
    previous = signal.signal(signal.SIGTERM, _stop_on_term)
    try:
        return _survey(path, scheduler, job_script, collect)
    except KeyboardInterrupt:
        print("survey: stopped; run the same command again to resume", flush=True)
        return EXIT_STOPPED
    finally:
        signal.signal(signal.SIGTERM, previous)


def _survey(path: str, scheduler: str | None, job_script: bool, collect: bool = False) -> int:
    try:
        sv = spec.load(path)
    except spec.SpecError as err:
        _error(str(err))
        return EXIT_INVALID
    if job_script:
        if not sv.cluster:
            _error("--job-script: the survey file has no [cluster] section")
            return EXIT_INVALID
        cluster = execute.jobqueue_cluster(sv.cluster, sv.threads_per_run or 1)
        print(cluster.job_script())
        cluster.close()
        return EXIT_OK
    params, errors = _resolve_all(sv)
    if collect:  # the records as they are on disk; nothing runs, no record changes
        records = {run.name: index.read_record(run.run_dir)
                   or index.new_record(run, params.get(run.name), error=errors.get(run.name)) for run in sv.runs}
        return _write_results(sv, records, stopped=False)
    sv.output_dir.mkdir(parents=True, exist_ok=True)
    stop_file = sv.output_dir / index.STOP_FILE
    stop_file.unlink(missing_ok=True)

    records, todo, restart = {}, [], set()
    for run in sv.runs:
        if run.name in errors:
            records[run.name] = index.new_record(run, None, error=errors[run.name])
            index.write_record(run.run_dir, records[run.name])
            continue
        action, record = index.plan(run, params[run.name])
        records[run.name] = record
        if action == "skip":
            continue
        todo.append(run)
        if action == "restart":
            restart.add(run.name)
        index.write_record(run.run_dir, record)
    n_skip = sum(r["status"] == "completed" for r in records.values())
    print(f"survey: {sv.title}: {len(sv.runs)} runs: {n_skip} already completed, "
          f"{len(errors)} refused by tdek --check, {len(restart)} to continue from a checkpoint, "
          f"{len(todo) - len(restart)} to run", flush=True)
    for name, message in errors.items():
        print(f"survey: {name}: failed: {message}", flush=True)

    stopped = False
    if todo:
        client, cluster, threads = _client(sv, scheduler, len(todo))
        try:
            n_workers = len(client.scheduler_info().get("workers", {}))
            print(f"survey: Dask scheduler {client.scheduler.address}, {n_workers} workers, "
                  f"OMP_NUM_THREADS={threads} per run" + (f", dashboard {client.dashboard_link}"
                                                         if cluster is None or sv.cluster else ""),
                  flush=True)
            base_job = {"base": str(sv.base), "cwd": os.getcwd(), "env": execute.run_env(threads),
                        "stop_file": str(stop_file)}
            star_jobs, star_of = _star_jobs(sv, todo, params, base_job)
            if star_jobs:
                print(f"survey: relaxing {len(star_jobs)} star(s) first: "
                      f"{', '.join(j['label'] for j in star_jobs)}", flush=True)
            run_jobs = [{**base_job, "name": run.name, "run_dir": str(run.run_dir),
                         "record": records[run.name], "restart": run.name in restart,
                         "retries": sv.retries, "star": star_of.get(run.name),
                         "set_fresh": spec.set_arguments(run, restart=False),
                         "set_restart": spec.set_arguments(run, restart=True)} for run in todo]
            progress = Progress(len(sv.runs), n_skip, len(errors), sv.output_dir)
            try:
                stopped = not execute.run_all(client, star_jobs, run_jobs, progress, stop_file)
            finally:
                progress.close()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
        for run in todo:
            records[run.name] = index.read_record(run.run_dir) or records[run.name]
    stop_file.unlink(missing_ok=True)
    return _write_results(sv, records, stopped)


def _write_results(sv, records: dict, stopped: bool) -> int:
    """survey_index.json, survey.csv and the plots from the records; the exit status"""
    sv.output_dir.mkdir(parents=True, exist_ok=True)
    index.write_index(sv, records)
    ordered = [records[run.name] for run in sv.runs]
    columns, rows = report.csv_rows(sv.varying_keys, ordered)
    csv_path = report.write_csv(sv.output_dir / index.CSV_FILE, columns, rows)
    made = report.draw(sv.output_dir, report.read_csv(csv_path), sv.plots, sv.title)
    counts = {s: sum(r["status"] == s for r in ordered) for s in index.STATUSES}
    print(f"survey: {counts['completed']} completed, {counts['failed']} failed, "
          f"{counts['interrupted'] + counts['pending'] + counts['running']} not finished; "
          f"{csv_path}", flush=True)
    for name, p in made.items():
        print(f"survey: plot {name:<11} {p}", flush=True)
    if stopped:
        print("survey: stopped; run the same command again to resume", flush=True)
        return EXIT_STOPPED
    return EXIT_OK if counts["completed"] == len(ordered) else EXIT_FAILED


def report_command(output_dir: str) -> int:
    out = Path(output_dir)
    csv_path = out / index.CSV_FILE
    if not csv_path.is_file():
        _error(f"{csv_path}: no survey.csv (run ./tdek survey FILE.toml first)")
        return EXIT_INVALID
    meta = index.read_index(out) or {}
    made = report.draw(out, report.read_csv(csv_path), meta.get("plots"), meta.get("title", ""))
    for name, p in made.items():
        print(f"survey-report: plot {name:<11} {p}")
    return EXIT_OK
