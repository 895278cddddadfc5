"""Surveys (./tdek survey FILE.toml) through an embedded Dask LocalCluster with tiny tde
runs (200 particles, 1 hour around pericentre): rows and plots, resuming, Ctrl-C, failures,
one relaxation per star, strict validation, the dask-jobqueue job script, the n(beta) fit."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pytdek import analysis
from pytdek.survey import execute, index, report, spec

# four output intervals: a Ctrl-C after the first checkpoint leaves a run at least two more
TINY_NML = """&run scene = 'tde' output_dir = 'unused' t_end = 0.5 t_unit = 'hr'
     dt_output = 0.125 dt_checkpoint = 0.125 /
&blackhole mass_msun = 1.0e6 spin = 0.0 coords = 'KS' /
&star mass_msun = 1.0 radius_rsun = 1.0 n_particles = 200 /
&orbit beta = 1.0 r0_rt = 1.5 /
&relax damping = 2.0 /
"""
GRID = '"orbit.beta" = [1.0, 2.0]\n"blackhole.spin" = [0.0, 0.5]\n'
#: columns that depend on the machine or the directory, not on the physics
NON_PHYSICS = {"output_dir", "wall_s", "attempts", "name"}


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    d = tmp_path_factory.mktemp("survey")
    (d / "tiny.nml").write_text(TINY_NML)
    environ = {**os.environ, "TDEK_STAR_CACHE": str(d / "stars"), "OMP_NUM_THREADS": "1"}
    return d, environ


def write_survey(d: Path, name: str, body: str, output_dir: str | None = None) -> Path:
    path = d / f"{name}.toml"
    path.write_text(f'[survey]\nbase = "tiny.nml"\noutput_dir = "{output_dir or d / name}"\n{body}')
    return path


def run_survey(environ, *args, cwd=None):
    """`python -m pytdek ARGS` in this process (as the command line does), with the
    test's environment; returns (exit status, stdout, stderr) like a subprocess."""
    from pytdek.__main__ import main
    out, err = io.StringIO(), io.StringIO()
    with pytest.MonkeyPatch.context() as mp:
        for key in ("TDEK_STAR_CACHE", "OMP_NUM_THREADS"):
            mp.setenv(key, environ[key])
        if cwd is not None:
            mp.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            status = main(list(args))
    return subprocess.CompletedProcess(args, status, out.getvalue(), err.getvalue())


def read_rows(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def grid_survey(env):
    d, environ = env
    path = write_survey(d, "grid", f"[grid]\n{GRID}")
    result = run_survey(environ, "survey", str(path), cwd=d)
    return d / "grid", path, result


def test_grid_survey_gives_a_row_per_run_and_the_plots(grid_survey):
    out, _, result = grid_survey
    assert result.returncode == 0, result.stdout + result.stderr
    rows = read_rows(out / "survey.csv")
    assert len(rows) == 4
    assert {(float(r["orbit.beta"]), float(r["blackhole.spin"])) for r in rows} == \
        {(1.0, 0.0), (1.0, 0.5), (2.0, 0.0), (2.0, 0.5)}
    for row in rows:
        assert row["status"] == "completed" and int(row["N"]) == 200
        run_dir = Path(row["output_dir"])
        assert run_dir.parent == out
        summary = json.loads((run_dir / "summary.json").read_text())
        timing = json.loads((run_dir / "timing.json").read_text())
        assert int(row["updates"]) == timing["particle_updates"] > 0
        for key, value in summary.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                assert float(row[key]) == value, key
        # the run is the one asked for, and its Delta E / E_ref is recomputed independently
        assert float(row["beta"]) == float(row["orbit.beta"])
        assert float(row["spin"]) == float(row["blackhole.spin"])
        last = analysis.snapshot_paths(run_dir)[-1]
        assert analysis.energy_spread(last) == pytest.approx(float(row["delta_E_over_E_ref"]),
                                                             rel=1e-12)
    for name in ("delta_e_beta.png", "mdot.png", "self_bound_spin.png", "n_beta_fit.json"):
        assert (out / name).stat().st_size > 0, name
    fits = json.loads((out / "n_beta_fit.json").read_text())
    assert fits == {}  # two betas per series: too few points for the piecewise fit


def test_runs_needing_one_star_relax_it_once(grid_survey, env):
    out, _, _ = grid_survey
    d, _ = env
    logs = [p.read_text() for p in out.rglob("*.log")]
    assert sum(text.count("relaxing a star of 200 particles") for text in logs) == 1
    assert len(list((d / "stars").glob("star_*.h5"))) == 1
    for run_dir in (p for p in out.iterdir() if (p / index.RECORD_FILE).exists()):
        assert "star cache: hit" in (run_dir / index.STDOUT_LOG).read_text()


def test_second_invocation_skips_every_run(grid_survey, env):
    out, path, _ = grid_survey
    _, environ = env
    before = {p: p.stat().st_mtime_ns for p in out.glob("*/snap_*.h5")}
    result = run_survey(environ, "survey", str(path), cwd=path.parent)
    assert result.returncode == 0, result.stderr
    assert "4 already completed" in result.stdout and "0 to run" in result.stdout
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/snap_*.h5")} == before
    records = json.loads((out / index.INDEX_FILE).read_text())["runs"]
    assert [r["attempts"] for r in records] == [1, 1, 1, 1]


def test_collect_writes_the_csv_from_the_runs_on_disk(grid_survey, env):
    """--collect runs nothing and changes no record: the CSV it writes is the survey's"""
    out, path, _ = grid_survey
    _, environ = env
    csv_before = (out / "survey.csv").read_text()
    records_before = {p: p.read_text() for p in out.glob(f"*/{index.RECORD_FILE}")}
    (out / "survey.csv").unlink()
    result = run_survey(environ, "survey", str(path), "--collect", cwd=path.parent)
    assert result.returncode == 0, result.stdout + result.stderr
    assert (out / "survey.csv").read_text() == csv_before
    assert {p: p.read_text() for p in out.glob(f"*/{index.RECORD_FILE}")} == records_before
    assert "Dask" not in result.stdout


def test_survey_report_redraws_from_the_csv(grid_survey, env):
    out, _, _ = grid_survey
    _, environ = env
    for name in report.PLOT_FILES.values():
        (out / name).unlink(missing_ok=True)
    result = run_survey(environ, "survey-report", str(out))
    assert result.returncode == 0, result.stderr
    for name in ("delta_e_beta.png", "mdot.png", "self_bound_spin.png"):
        assert (out / name).is_file()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL], ids=["SIGINT", "SIGTERM", "SIGKILL"])
def test_interrupted_survey_resumes_to_the_uninterrupted_csv(grid_survey, env, sig):
    """Stop the survey while its first run is going (one worker: the other has not
    started) by Ctrl-C or SIGTERM, or kill it outright; then the same command: the CSV
    equals the uninterrupted survey's rows in every physics column."""
    reference_dir, _, _ = grid_survey
    d, environ = env
    name = f"stopped_{sig.name}"
    out = d / name
    clean = sig in (signal.SIGINT, signal.SIGTERM)
    spins = "[0.0, 0.5]" if clean else "[0.5]"  # one run suffices for a kill
    path = write_survey(d, name, 'workers = 1\n[grid]\n"orbit.beta" = [1.0]\n'
                        f'"blackhole.spin" = {spins}\n')
    # as from a terminal: SIGINT at its default even when the tests themselves run in the
    # background (a shell's background job inherits SIGINT ignored, and Python then installs
    # no KeyboardInterrupt handler: the Ctrl-C would never arrive)
    proc = subprocess.Popen([sys.executable, "-m", "pytdek", "survey", str(path)], env=environ,
                            cwd=d, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        going = [p.parent for p in out.glob(f"*/{index.CHECKPOINT_MARK}")
                 if (index.read_record(p.parent) or {}).get("status") == "running"]
        if going:
            break
        time.sleep(0.05)
    assert going, "no run reached its first checkpoint"
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=120)
    if clean:  # a clean stop: the run checkpointed and is recorded so
        assert proc.returncode == 130, stdout + stderr
        records = json.loads((out / index.INDEX_FILE).read_text())["runs"]
        assert {r["name"]: r["status"] for r in records}[going[0].name] == "interrupted"
        assert not (out / index.STOP_FILE).exists()
    else:  # killed: the run's process is told by the kernel (PR_SET_PDEATHSIG) and stops
        assert proc.returncode == -signal.SIGKILL
        with open(going[0] / index.RUN_LOCK_FILE) as lock:  # free once the run has ended
            import fcntl
            fcntl.flock(lock, fcntl.LOCK_EX)
        assert "stopped by signal 15" in (going[0] / index.STDERR_LOG).read_text()

    result = run_survey(environ, "survey", str(path), cwd=d)
    assert result.returncode == 0, result.stdout + result.stderr
    log = (going[0] / index.STDOUT_LOG).read_text()
    assert "restart from checkpoint" in log and "tdek: restarting from t =" in log
    resumed = {r["name"]: r for r in read_rows(out / "survey.csv")}
    reference = {r["name"]: r for r in read_rows(reference_dir / "survey.csv")}
    assert len(resumed) == (2 if clean else 1)
    for run_name, row in resumed.items():
        ref = reference[run_name]
        physics = [k for k in row if k not in NON_PHYSICS and k != "orbit.beta"]
        assert [row[k] for k in physics] == [ref[k] for k in physics], run_name


def test_a_failed_run_is_recorded_and_the_others_complete(env, tmp_path):
    """Through --scheduler: a running Dask cluster of its own (worker processes, so the
    tasks travel pickled as they would to a remote cluster). Two stars, neither cached:
    both relaxed first, once each, before the runs that need them."""
    from distributed import LocalCluster
    d, environ = env
    environ = {**environ, "TDEK_STAR_CACHE": str(tmp_path / "stars")}
    garbage = d / "garbage.h5"
    garbage.write_text("not an HDF5 file")   # passes --check (it exists), fails when read
    path = write_survey(d, "failing", 'retries = 1\nplots = []\n[set]\n"run.t_end" = 0.25\n'
                        '[[run]]\n"orbit.beta" = 1.0\n'
                        '[[run]]\nname = "N300"\n"star.n_particles" = 300\n'
                        f'[[run]]\nname = "garbage-star"\n"star.ic_file" = "{garbage}"\n'
                        '[[run]]\n"orbit.beta" = 30.0\n'         # pericentre inside the horizon
                        '[[run]]\nname = "bad-spin"\n"blackhole.spin" = 1.2\n')  # refused by --check
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=True,
                      dashboard_address=":0") as cluster:
        result = run_survey(environ, "survey", str(path), "--scheduler",
                            cluster.scheduler_address, cwd=d)
    assert result.returncode == 1, result.stdout + result.stderr
    assert f"Dask scheduler {cluster.scheduler_address}" in result.stdout
    rows = {r["name"]: r for r in read_rows(d / "failing" / "survey.csv")}
    assert rows["orbit.beta=1.0"]["status"] == "completed"
    assert rows["orbit.beta=1.0"]["blackhole.spin"] == "0.0"  # not varied there: the base's
    assert float(rows["orbit.beta=1.0"]["t_days_since_pericentre"]) == pytest.approx(0.25 / 24)
    broken = rows["garbage-star"]
    assert broken["status"] == "failed" and broken["attempts"] == "2"  # tried, retried once
    assert "star.ic_file" in broken["error"] and broken["delta_E_over_E_ref"] == ""
    record = index.read_record(d / "failing" / "garbage-star")
    assert record["stderr_tail"] and record["stderr_tail"][-1] == broken["error"]
    deep = rows["orbit.beta=30.0"]
    assert deep["status"] == "failed" and deep["attempts"] == "0"  # --check sets the orbit up and refuses it
    assert "orbit.beta" in deep["error"]
    bad = rows["bad-spin"]
    assert bad["status"] == "failed" and bad["attempts"] == "0"  # never started
    assert "blackhole.spin" in bad["error"]
    assert rows["N300"]["status"] == "completed" and rows["N300"]["N"] == "300"
    assert "relaxing 2 star(s) first" in result.stdout
    star_logs = sorted((d / "failing" / "stars").glob("*.log"))
    assert [p.name for p in star_logs] == ["star_N200_gamma1.66667.log", "star_N300_gamma1.66667.log"]
    runs_logs = [d / "failing" / name / index.STDOUT_LOG for name in ("orbit.beta=1.0", "N300")]
    relaxations = [log.read_text().count("relaxing a star of") for log in star_logs + runs_logs]
    assert relaxations == [1, 1, 0, 0]
    assert len(list((tmp_path / "stars").glob("star_*.h5"))) == 2


@pytest.mark.parametrize("body, names", [
    ('[grid]\n"orbit.bta" = [1.0]\n', "orbit.bta"),
    ('[grid]\n"orbit.beta" = ["one"]\n', "orbit.beta"),
    ('[grid]\n"orbit.beta" = []\n', "orbit.beta"),
    ('[grid]\n"run.output_dir" = ["x"]\n', "run.output_dir"),
    ('[grids]\n"orbit.beta" = [1.0]\n', "grids"),
    ('wrkers = 2\n[grid]\n"orbit.beta" = [1.0]\n', "survey.wrkers"),
    ('[set]\n"orbit.beta" = 1.0\n[grid]\n"orbit.beta" = [1.0]\n', "orbit.beta"),
    ('[grid]\n"orbit.beta" = [1.0]\n[cluster]\nkind = "lsf"\ncores = 4\nmemory = "4GB"\n'
     'walltime = "01:00:00"\n', "cluster.kind"),
    ('[grid]\n"orbit.beta" = [1.0]\n[cluster]\nkind = "slurm"\ncores = 4\nmemory = "lots"\n'
     'walltime = "01:00:00"\n', "cluster.memory"),
])
def test_invalid_survey_file_exits_2_and_runs_nothing(env, tmp_path, body, names):
    _, environ = env
    (tmp_path / "tiny.nml").write_text(TINY_NML)
    out = tmp_path / "never"
    path = write_survey(tmp_path, "bad", body, output_dir=str(out))
    result = run_survey(environ, "survey", str(path), cwd=tmp_path)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and names in lines[0] and lines[0].startswith("tdek: error:")
    assert not out.exists()


def test_run_directories_are_named_by_their_parameters(env):
    d, _ = env
    sv = spec.load(write_survey(d, "names", '[grid]\n"orbit.beta" = [1.0, 2.5]\n'
                                '"blackhole.coords" = ["KS", "newtonian"]\n'
                                '[[run]]\nname = "wd"\n"star.radius_rsun" = 0.014\n'
                                '[[run]]\n"blackhole.spin" = [0.5, -0.5]\n"orbit.beta" = 3.0\n'),
                   cwd=d)
    assert [r.name for r in sv.runs] == [
        "orbit.beta=1.0__blackhole.coords=KS", "orbit.beta=1.0__blackhole.coords=newtonian",
        "orbit.beta=2.5__blackhole.coords=KS", "orbit.beta=2.5__blackhole.coords=newtonian", "wd",
        "blackhole.spin=0.5__orbit.beta=3.0", "blackhole.spin=-0.5__orbit.beta=3.0"]
    assert sv.varying_keys == ["orbit.beta", "blackhole.coords", "star.radius_rsun", "blackhole.spin"]
    assert sv.runs[-1].overrides == {"blackhole.spin": -0.5, "orbit.beta": 3.0}
    assert spec.set_arguments(sv.runs[1], restart=True)[:4] == [
        "--set", "orbit.beta=1.0", "--set", "blackhole.coords='newtonian'"]


def test_slurm_and_pbs_job_scripts_have_the_requested_resources(env):
    d, _ = env
    cluster = ('[cluster]\nkind = "{kind}"\nqueue = "compute"\naccount = "tde"\n'
               'walltime = "02:30:00"\ncores = 16\nmemory = "32GiB"\njobs = 3\n')
    body = 'threads_per_run = 4\n[grid]\n"orbit.beta" = [1.0]\n'
    sv = spec.load(write_survey(d, "slurm", body + cluster.format(kind="slurm")), cwd=d)
    jq = execute.jobqueue_cluster(sv.cluster, sv.threads_per_run)
    try:
        script = jq.job_script()
    finally:
        jq.close()
    for line in ("#SBATCH -p compute", "#SBATCH -A tde", "#SBATCH --cpus-per-task=16",
                 "#SBATCH --mem=32G", "#SBATCH -t 02:30:00", "export OMP_NUM_THREADS=4"):
        assert line in script.splitlines(), (line, script)
    assert "--nthreads 4" in script  # 16 cores / 4 threads per run = 4 runs per job
    sv = spec.load(write_survey(d, "pbs", body + cluster.format(kind="pbs")), cwd=d)
    jq = execute.jobqueue_cluster(sv.cluster, sv.threads_per_run)
    try:
        script = jq.job_script()
    finally:
        jq.close()
    for line in ("#PBS -q compute", "#PBS -l select=1:ncpus=16:mem=32768mb",
                 "#PBS -l walltime=02:30:00"):
        assert line in script.splitlines(), (line, script)


@pytest.mark.parametrize("n_runs, workers, threads, cores, expected", [
    (20, None, None, 16, (16, 1)), (10, None, None, 16, (10, 1)), (2, None, None, 16, (2, 8)), (10, None, 4, 16, (4, 4)),
    (10, 2, None, 16, (2, 8)), (1, None, None, 2, (1, 2)), (5, 3, 3, 2, (3, 3))])
def test_local_cluster_sizing_shares_out_the_cores(n_runs, workers, threads, cores, expected):
    assert execute.sizing(n_runs, workers, threads, cores) == expected


def test_piecewise_fit_recovers_a_known_law():
    """Data from Delta E = 2.1 beta^0.1 (beta <= 3.5), continuous beta^1.8 beyond, with 1 %
    noise: the fit finds the exponents and break within a few standard errors."""
    rng = np.random.default_rng(3)
    beta = np.array([0.5, 1, 1.5, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11])
    truth = np.where(beta <= 3.5, 2.1 * beta ** 0.1, 2.1 * 3.5 ** 0.1 * (beta / 3.5) ** 1.8)
    noisy = truth * np.exp(rng.normal(0, 0.01, beta.size))
    fit = report.fit_n_beta(beta, noisy)
    assert fit["beta_break_fitted"] and fit["n_points"] == 12 and fit["dof"] == 8
    for key, true in (("n_low", 0.1), ("n_high", 1.8), ("beta_break", 3.5), ("k", 2.1)):
        assert abs(fit[key] - true) < 4 * fit[f"{key}_err"], (key, fit[key], fit[f"{key}_err"])
        assert fit[f"{key}_err"] < 0.1 * max(true, 1.0)
    few = report.fit_n_beta([1, 2, 4, 8], [2.0, 2.0 * 2 ** 0.05, 2.0 * 4 ** 0.05, 2.0 * 4 ** 0.05 * 4])
    assert not few["beta_break_fitted"] and few["beta_break"] == report.PAPER_BREAK_BETA
    assert few["n_low"] == pytest.approx(0.05) and few["n_high"] == pytest.approx(2.0)
    assert math.isclose(few["k"], 2.0)


def test_readme_survey_example_is_a_valid_survey(tmp_path):
    """The complete example in the README's Surveys section loads as it is printed."""
    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    section = readme.split("## Surveys")[1].split("\n## ")[0]
    example = next(block for block in section.split("```toml\n")[1:]).split("```")[0]
    base = Path(__file__).resolve().parent.parent / "inputs" / "paper" / "solar_star.nml"
    path = tmp_path / "example.toml"
    path.write_text(example.replace('base = "solar_star.nml"', f'base = "{base}"'))
    sv = spec.load(path, cwd=tmp_path)
    assert len(sv.runs) == 3 * 3 + 1 + 2
    assert sv.runs[9].name == "newtonian-beta1" and sv.cluster["kind"] == "slurm"
    assert sv.output_dir == tmp_path / "out" / "my_survey"
