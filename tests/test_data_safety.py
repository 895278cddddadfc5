"""Data safety (issue 12): a run's output directory is locked, the namelist reader
refuses what is not a namelist, a signal stop is not reported as an error, and the
code version is recorded."""

import os
import signal
import subprocess
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from conftest import namelist, run_engine_nml, write_test_particles
from pytdek.engine import engine_path


def slow_geodesic(tmp_path, out="out", **run):
    """a geodesic run that takes minutes: 64 particles on r = 8-12 orbits for 1e7 M"""
    r = np.linspace(8.0, 12.0, 64)
    pos = np.column_stack([r, np.zeros_like(r), np.zeros_like(r)])
    vel = np.column_stack([np.zeros_like(r), 1.0 / np.sqrt(r), np.zeros_like(r)])
    write_test_particles(tmp_path / "tp.h5", pos, vel)
    keys = {"scene": "geodesic", "output_dir": str(tmp_path / out), "t_end": 1.0e7, "t_unit": "M",
            "dt_output": 1.0e6, "dt_checkpoint": 1.0e6}
    keys.update(run)
    text = namelist(run=keys, blackhole={"spin": 0.5, "coords": "KS"}, particles={"ic_file": str(tmp_path / "tp.h5")})
    (tmp_path / "run.nml").write_text(text)
    return tmp_path / "run.nml"


def wait_for(path, seconds=30.0):
    deadline = time.monotonic() + seconds
    while not path.exists():
        assert time.monotonic() < deadline, f"{path} did not appear"
        time.sleep(0.05)


def test_a_second_run_on_a_directory_in_use_is_refused_and_names_the_holder(tmp_path):
    nml = slow_geodesic(tmp_path)
    first = subprocess.Popen([str(engine_path()), str(nml)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        wait_for(tmp_path / "out" / "snap_0000.h5")
        for args in ([], ["--set", "run.overwrite=.true."], ["--set", "run.restart=.true."]):
            second = subprocess.run([str(engine_path()), str(nml), *args], capture_output=True, text=True)
            assert second.returncode == 2, second.stderr
            assert f"in use by another tdek run (pid {first.pid})" in second.stderr
        # --check only reads: allowed while the run holds the directory
        check = subprocess.run([str(engine_path()), "--check", str(nml)], capture_output=True, text=True)
        assert check.returncode == 0, check.stderr
    finally:
        first.kill()
        first.wait()
    # a killed run leaves no stale lock: the restart takes the directory
    again = subprocess.run([str(engine_path()), str(nml), "--set", "run.overwrite=.true.", "--set", "run.t_end=1.0"],
                           capture_output=True, text=True)
    assert again.returncode == 0, again.stderr


def test_sigterm_is_a_stop_not_an_error(tmp_path):
    nml = slow_geodesic(tmp_path, dt_output=1.0e3)
    run = subprocess.Popen([str(engine_path()), str(nml)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wait_for(tmp_path / "out" / "snap_0000.h5")
    run.send_signal(signal.SIGTERM)
    _, err = run.communicate(timeout=120)
    assert run.returncode == 128 + signal.SIGTERM
    assert "error" not in err and "tdek: stopped:" in err, err
    assert (tmp_path / "out" / "checkpoint_latest").exists()


def test_overwrite_removes_only_what_tdek_wrote(tmp_path):
    nml = slow_geodesic(tmp_path, t_end=2.0e3, dt_output=1.0e3)
    assert subprocess.run([str(engine_path()), str(nml)], capture_output=True).returncode == 0
    (tmp_path / "out" / "notes.txt").write_text("mine")
    (tmp_path / "out" / "snap_old.h5").write_text("not a tdek name")
    result = subprocess.run([str(engine_path()), str(nml), "--set", "run.overwrite=.true."],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert "notes.txt" in names and "snap_old.h5" in names and "snap_0002.h5" in names


@pytest.mark.parametrize("text,fragment", [
    ("&run scene = 'relax' /\n&run t_end = 2.0 /\n", "&run appears twice"),
    ("&blackhole coords = BL /\n", "strings must be quoted"),
    ("&run scene = 'relax'\n", "not closed"),
    ("scene = 'relax'\n", "not a namelist file"),
    ("&run t_end = 1.0 t_end = 2.0 /\n", "run.t_end: given twice"),
    ("&run t_end = Infinity /\n", "run.t_end"),
    ("&run t_end = 1.0.0 /\n", "a real number is expected"),
    ("&star n_particles = 1.5 /\n", "an integer is expected"),
    ("&run restart = yes /\n", "a logical is expected"),
])
def test_namelist_garbage_is_refused(tmp_path, text, fragment):
    result = run_engine_nml(tmp_path, text, check=True)
    assert result.returncode == 2, result.stdout
    assert fragment in result.stderr, result.stderr


def test_a_binary_file_is_not_a_namelist(tmp_path):
    path = tmp_path / "run.nml"
    path.write_bytes(bytes(range(256)) * 4)
    result = subprocess.run([str(engine_path()), "--check", str(path)], capture_output=True, text=True)
    assert result.returncode == 2 and "not a text file" in result.stderr, result.stderr


def test_end_terminators_and_comments_are_read(tmp_path):
    text = "! a comment\n&run scene = 'relax' ! why\n  t_end = 7.5\n&end\n&star n_particles = 123 /\n"
    result = run_engine_nml(tmp_path, text, check=True)
    assert result.returncode == 0, result.stderr
    assert "7.5000000E+00" in result.stdout and "n_particles" in result.stdout and "= 123" in result.stdout


def test_long_output_dir_is_used_as_given(tmp_path):
    deep = tmp_path / ("d" * 200) / ("e" * 200) / ("f" * 200)
    nml = slow_geodesic(tmp_path, output_dir=str(deep), t_end=1.0e3, dt_output=1.0e3)
    result = subprocess.run([str(engine_path()), str(nml)], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert (deep / "snap_0001.h5").exists()


def test_version_is_printed_and_recorded(tmp_path):
    result = subprocess.run([str(engine_path()), "--version"], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout.startswith("tdek ")
    nml = slow_geodesic(tmp_path, t_end=1.0e3, dt_output=1.0e3)
    assert subprocess.run([str(engine_path()), str(nml)], capture_output=True).returncode == 0
    assert result.stdout.split()[1] in (tmp_path / "out" / "run_parameters.txt").read_text().splitlines()[0]


def tde_groups(tmp_path, **orbit):
    (tmp_path / "star.h5").write_bytes(b"")   # --check only needs the file to exist
    return {"run": {"scene": "tde", "output_dir": str(tmp_path / "out")},
            "star": {"ic_file": str(tmp_path / "star.h5"), "n_particles": 1000},
            "orbit": {"beta": 1.0, **orbit}}


def test_check_refuses_a_pericentre_inside_the_horizon(tmp_path):
    result = run_engine_nml(tmp_path, namelist(**tde_groups(tmp_path, beta=1000.0)), check=True)
    assert result.returncode == 2 and "orbit.beta" in result.stderr and "accretion radius" in result.stderr
    assert run_engine_nml(tmp_path, namelist(**tde_groups(tmp_path)), check=True).returncode == 0


def test_check_refuses_millions_of_outputs(tmp_path):
    groups = tde_groups(tmp_path)
    groups["run"].update(t_end=2.5, dt_output=1e-6)
    result = run_engine_nml(tmp_path, namelist(**groups), check=True)
    assert result.returncode == 2 and "run.dt_output" in result.stderr and "snapshots" in result.stderr


def test_a_restart_that_ends_before_its_checkpoint_is_refused(tmp_path):
    nml = slow_geodesic(tmp_path, t_end=2.0e3, dt_output=1.0e3, dt_checkpoint=1.0e3)
    assert subprocess.run([str(engine_path()), str(nml)], capture_output=True).returncode == 0
    before = sorted(p.name for p in (tmp_path / "out").iterdir())
    result = subprocess.run([str(engine_path()), str(nml), "--set", "run.restart=.true.", "--set", "run.t_end=1.0e3"],
                            capture_output=True, text=True)
    assert result.returncode == 2 and "run.t_end" in result.stderr and "later" in result.stderr, result.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == before


def test_the_refusal_of_a_used_directory_names_both_ways_on(tmp_path):
    nml = slow_geodesic(tmp_path, t_end=1.0e3, dt_output=1.0e3)
    assert subprocess.run([str(engine_path()), str(nml)], capture_output=True).returncode == 0
    result = subprocess.run([str(engine_path()), str(nml)], capture_output=True, text=True)
    assert result.returncode == 2
    assert "--set run.restart=.true." in result.stderr and "--set run.overwrite=.true." in result.stderr


def evolution_times(path):
    return np.loadtxt(path, delimiter=",", skiprows=1, usecols=0, ndmin=1)


def test_each_synchronisation_time_has_exactly_one_row_across_a_restart(tmp_path):
    nml = slow_geodesic(tmp_path, t_end=4.0e3, dt_output=1.0e3, dt_checkpoint=2.0e3, rows_per_output=3)
    assert subprocess.run([str(engine_path()), str(nml), "--set", "run.t_end=2.0e3"], capture_output=True).returncode == 0
    result = subprocess.run([str(engine_path()), str(nml), "--set", "run.restart=.true."], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    t = evolution_times(tmp_path / "out" / "evolution.csv")
    expected = np.concatenate([[0.0], 1.0e3 * np.arange(1, 13) / 3.0])
    np.testing.assert_allclose(t, expected, rtol=1e-12)
    assert np.all(np.diff(t) > 0)


def test_a_restart_without_its_evolution_log_is_refused(tmp_path):
    nml = slow_geodesic(tmp_path, t_end=2.0e3, dt_output=1.0e3, dt_checkpoint=1.0e3)
    assert subprocess.run([str(engine_path()), str(nml)], capture_output=True).returncode == 0
    (tmp_path / "out" / "evolution.csv").unlink()
    result = subprocess.run([str(engine_path()), str(nml), "--set", "run.restart=.true.", "--set", "run.t_end=3.0e3"],
                            capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode != 0 and "evolution.csv" in result.stderr, result.stderr
    assert not list(tmp_path.glob("fort.*")), "no rows may go to a fort.N file"


def test_sigterm_to_the_pipeline_stops_the_engine_with_a_checkpoint(tmp_path):
    """`./tdek FILE.nml` runs the engine under Python: a SIGTERM to it reaches the engine"""
    import sys
    nml = slow_geodesic(tmp_path, dt_output=1.0e3)
    launcher = subprocess.Popen([sys.executable, "-m", "pytdek", "run", str(nml)],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wait_for(tmp_path / "out" / "snap_0000.h5")
    holder = int((tmp_path / "out" / ".tdek.lock").read_text())
    assert holder != launcher.pid   # the engine is the launcher's child
    launcher.send_signal(signal.SIGTERM)
    _, err = launcher.communicate(timeout=120)
    assert launcher.returncode == 128 + signal.SIGTERM, err
    assert (tmp_path / "out" / "checkpoint_latest").exists()
    with pytest.raises(ProcessLookupError):
        os.kill(holder, 0)


def test_analyse_of_a_run_without_a_star_says_so(tmp_path):
    import sys
    nml = slow_geodesic(tmp_path, t_end=1.0e3, dt_output=1.0e3)
    assert subprocess.run([str(engine_path()), str(nml)], capture_output=True).returncode == 0
    result = subprocess.run([sys.executable, "-m", "pytdek", "analyse", str(tmp_path / "out")],
                            capture_output=True, text=True)
    assert result.returncode == 2 and "scene 'geodesic'" in result.stderr and "Traceback" not in result.stderr


def run_tdek(nml, *sets, **kwargs):
    args = [str(engine_path()), str(nml)]
    for item in sets:
        args += ["--set", item]
    return subprocess.run(args, capture_output=True, text=True, **kwargs)


def test_a_restart_with_changed_physics_is_refused_and_lists_each_key(tmp_path):
    nml = slow_geodesic(tmp_path, t_end=2.0e3, dt_output=1.0e3, dt_checkpoint=1.0e3)
    assert run_tdek(nml).returncode == 0
    files = lambda: {p.name: p.read_bytes() for p in (tmp_path / "out").iterdir() if p.name != ".tdek.lock"}
    before = files()
    result = run_tdek(nml, "run.restart=.true.", "run.t_end=3.0e3", "blackhole.spin=0.3",
                      "blackhole.coords='BL'", "run.dt_output=500.0")
    assert result.returncode == 2, result.stderr
    line = result.stderr.strip()
    assert len(line.splitlines()) == 1
    for key in ("blackhole.spin (", "blackhole.coords ('KS' -> 'BL')", "run.dt_output ("):
        assert key in line, line
    assert "run.t_end" in line.split("only ")[1]   # named among what may change
    assert files() == before


def test_a_restart_may_change_t_end_and_the_checkpoint_cadence(tmp_path):
    nml = slow_geodesic(tmp_path, t_end=2.0e3, dt_output=1.0e3, dt_checkpoint=1.0e3)
    assert run_tdek(nml).returncode == 0
    result = run_tdek(nml, "run.restart=.true.", "run.t_end=3.0e3", "run.dt_checkpoint=2.0e3",
                      "run.keep_checkpoints=5")
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "out" / "snap_0003.h5").exists()


def reference_and_damaged(tmp_path):
    """an uninterrupted run to 4e3 M, and one stopped at 3e3 M whose newest checkpoint is then
    truncated"""
    ref = slow_geodesic(tmp_path, out="ref", t_end=4.0e3, dt_output=1.0e3, dt_checkpoint=1.0e3,
                        keep_checkpoints=3)
    assert run_tdek(ref).returncode == 0
    nml = slow_geodesic(tmp_path, t_end=3.0e3, dt_output=1.0e3, dt_checkpoint=1.0e3, keep_checkpoints=3)
    assert run_tdek(nml).returncode == 0
    return ref, nml


def same_snapshot(a, b):
    from conftest import read_snapshot_fields
    ha, fa = read_snapshot_fields(a)
    hb, fb = read_snapshot_fields(b)
    return ha["Time"] == hb["Time"] and all(np.array_equal(fa[k], fb[k]) for k in fa)


def test_a_damaged_newest_checkpoint_falls_back_to_the_one_before(tmp_path):
    ref, nml = reference_and_damaged(tmp_path)
    out = tmp_path / "out"
    newest = out / (out / "checkpoint_latest").read_text().strip()
    newest.write_bytes(newest.read_bytes()[:5000])
    result = run_tdek(nml, "run.restart=.true.", "run.t_end=4.0e3", "run.keep_checkpoints=3")
    assert result.returncode == 0, result.stderr
    assert newest.name in result.stdout and "restarting from checkpoint_" in result.stdout, result.stdout
    assert same_snapshot(out / "snap_0004.h5", tmp_path / "ref" / "snap_0004.h5")


def test_restart_from_an_older_checkpoint(tmp_path):
    ref, nml = reference_and_damaged(tmp_path)
    result = run_tdek(nml, "run.restart=.true.", "run.t_end=4.0e3", "run.restart_from='checkpoint_0001.h5'",
                      "run.keep_checkpoints=3")
    assert result.returncode == 0, result.stderr
    assert same_snapshot(tmp_path / "out" / "snap_0004.h5", tmp_path / "ref" / "snap_0004.h5")
    bad = run_tdek(nml, "run.restart=.true.", "run.t_end=5.0e3", "run.restart_from='checkpoint_0099.h5'")
    assert bad.returncode == 2 and "run.restart_from" in bad.stderr


def test_only_the_newest_checkpoints_are_kept(tmp_path):
    nml = slow_geodesic(tmp_path, t_end=4.0e3, dt_output=1.0e3, dt_checkpoint=1.0e3)
    assert run_tdek(nml).returncode == 0
    assert sorted(p.name for p in (tmp_path / "out").glob("checkpoint_*.h5")) == \
        ["checkpoint_0003.h5", "checkpoint_0004.h5"]


def test_a_file_size_limit_stops_the_run_cleanly(tmp_path):
    """a checkpoint that does not fit: exit 1, one line naming the file, no partial file,
    the older checkpoint intact (the restart takes it)"""
    import resource
    r = np.linspace(8.0, 12.0, 3000)
    write_test_particles(tmp_path / "tp.h5", np.column_stack([r, 0 * r, 0 * r]),
                         np.column_stack([0 * r, 1 / np.sqrt(r), 0 * r]))
    keys = {"scene": "geodesic", "output_dir": str(tmp_path / "out"), "t_end": 300.0, "t_unit": "M",
            "dt_output": 100.0, "dt_checkpoint": 100.0}
    (tmp_path / "run.nml").write_text(namelist(run=keys, blackhole={"spin": 0.5},
                                               particles={"ic_file": str(tmp_path / "tp.h5")}))
    limit = 250 * 1024   # snapshots (~220 kB) fit, checkpoints (~300 kB) do not

    def small_files():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    result = subprocess.run([str(engine_path()), str(tmp_path / "run.nml")], capture_output=True, text=True,
                            preexec_fn=small_files)
    assert result.returncode == 1, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "checkpoint_0001.h5" in lines[0] and "file-size limit" in lines[0], result.stderr
    names = [p.name for p in (tmp_path / "out").iterdir()]
    assert not [n for n in names if n.endswith((".tmp", ".part"))], names
    assert "checkpoint_0001.h5" not in names


_P = np.array([[10.0, 0, 0], [0, 12.0, 0]])
_V = np.array([[0, 0.3, 0], [-0.28, 0, 0]])


@pytest.mark.parametrize("name,datasets,fragment", [
    ("no velocities", {"Coordinates": _P}, "PartType0/Velocities missing"),
    ("short velocities", {"Coordinates": _P, "Velocities": _V[:1]}, "PartType0/Velocities: must be"),
    ("not (N, 3)", {"Coordinates": _P[:, :2], "Velocities": _V[:, :2]}, "PartType0/Coordinates: must be"),
    ("duplicate IDs", {"Coordinates": _P, "Velocities": _V, "ParticleIDs": np.array([1, 1])}, "appears twice"),
    ("real IDs", {"Coordinates": _P, "Velocities": _V, "ParticleIDs": np.array([1.5, 2.0])},
     "ParticleIDs: must be an integer array"),
    ("negative mass", {"Coordinates": _P, "Velocities": _V, "Masses": np.array([1.0, -1.0])},
     "Masses of particle ID 2"),
    ("NaN mass", {"Coordinates": _P, "Velocities": _V, "Masses": np.array([1.0, np.nan])}, "Masses of particle ID 2"),
    ("NaN position", {"Coordinates": np.array([[np.nan, 0, 0], [0, 12.0, 0]]), "Velocities": _V},
     "Coordinates of particle ID 1 (row 1) is not finite"),
    ("inside the horizon", {"Coordinates": np.array([[1.0, 0, 0], [0, 12.0, 0]]), "Velocities": _V},
     "particle ID 1 lies inside the accretion radius"),
])
def test_a_garbage_particle_file_is_refused_naming_the_dataset(tmp_path, name, datasets, fragment):
    import h5py
    with h5py.File(tmp_path / "tp.h5", "w") as f:
        group = f.create_group("PartType0")
        for key, value in datasets.items():
            group[key] = value
    text = namelist(run={"scene": "geodesic", "output_dir": str(tmp_path / "out"), "t_end": 10.0, "t_unit": "M",
                         "dt_output": 5.0}, particles={"ic_file": str(tmp_path / "tp.h5")})
    result = run_engine_nml(tmp_path, text)
    assert result.returncode == 2, result.stderr
    assert fragment in result.stderr and "particles.ic_file" in result.stderr, result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("change,fragment", [
    ("drop u", "PartType0/InternalEnergy missing"),
    ("negative u", "InternalEnergy of particle ID"),
])
def test_a_star_file_without_a_valid_internal_energy_is_refused(tmp_path, change, fragment):
    import h5py
    from pytdek import snapshot, star
    ic = star.polytrope_particles(200, gamma=5.0 / 3.0, mass=1.0, radius=1.0)
    fields = star.snapshot_fields(ic)
    if change == "drop u":
        fields.pop("InternalEnergy")
    else:
        fields["InternalEnergy"] = fields["InternalEnergy"].copy()
        fields["InternalEnergy"][3] = -1.0
    snapshot.write_snapshot(tmp_path / "star.h5", {"Scene": "placed"}, fields)
    text = namelist(run={"scene": "relax", "output_dir": str(tmp_path / "out"), "t_end": 1.0, "t_unit": "hr",
                         "dt_output": 0.5}, star={"ic_file": str(tmp_path / "star.h5"), "n_particles": 200})
    result = run_engine_nml(tmp_path, text)
    assert result.returncode == 2 and fragment in result.stderr and "star.ic_file" in result.stderr, result.stderr


def test_check_prints_the_memory_estimate_and_refuses_what_cannot_fit(tmp_path):
    groups = tde_groups(tmp_path)
    result = run_engine_nml(tmp_path, namelist(**groups), check=True)
    assert result.returncode == 0 and "(memory estimate)" in result.stdout
    line = next(l for l in result.stdout.splitlines() if "(memory estimate)" in l)
    per_particle = int(line.split("(")[-1].split()[0])
    assert 300 < per_particle < 1000   # the stored fields plus the tree and scratch (test_memory.py: ~400 B)
    groups["star"]["n_particles"] = 10**9
    result = run_engine_nml(tmp_path, namelist(**groups), check=True)
    assert result.returncode == 2 and "star.n_particles = 1000000000: needs about" in result.stderr


def test_sigterm_stops_an_sph_run_within_seconds_even_far_from_an_output(tmp_path):
    """a relaxation whose only output is its end, about 15 s away on 2 idle cores (so more
    than the 5 s within which the interval would be finished): on SIGTERM the run stops at
    the next substep at which every particle closes its step, checkpoints there and stops;
    the restart completes. (With t_end = 12 hr an idle machine finished the whole run in
    5.4 s, and the stop rightly waited for the output.)"""
    from pytdek import snapshot, star
    ic = star.polytrope_particles(1000, gamma=5.0 / 3.0, mass=1.0, radius=1.0)
    snapshot.write_snapshot(tmp_path / "star.h5", {"Scene": "placed", "Gamma": 5.0 / 3.0}, star.snapshot_fields(ic))
    text = namelist(run={"scene": "relax", "output_dir": str(tmp_path / "out"), "t_end": 36.0, "t_unit": "hr",
                         "dt_output": 36.0, "dt_checkpoint": 36.0},
                    star={"ic_file": str(tmp_path / "star.h5"), "n_particles": 1000},
                    relax={"method": "damped", "damping": 0.0, "ekin_stop": 0.0})
    (tmp_path / "run.nml").write_text(text)
    run = subprocess.Popen([str(engine_path()), str(tmp_path / "run.nml")], stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True)
    wait_for(tmp_path / "out" / "snap_0000.h5")
    time.sleep(1.0)
    sent = time.monotonic()
    run.send_signal(signal.SIGTERM)
    _, err = run.communicate(timeout=120)
    assert time.monotonic() - sent < 10.0, "the stop must not wait for the next output"
    assert run.returncode == 128 + signal.SIGTERM, err
    assert (tmp_path / "out" / "checkpoint_latest").exists()
    t = evolution_times(tmp_path / "out" / "evolution.csv")
    assert 0.0 < t[-1] and not (tmp_path / "out" / "snap_0001.h5").exists()
    result = run_tdek(tmp_path / "run.nml", "run.restart=.true.")
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "out" / "relaxed_star.h5").exists() and (tmp_path / "out" / "snap_0001.h5").exists()
    assert np.all(np.diff(evolution_times(tmp_path / "out" / "evolution.csv")) > 0)


def test_a_stop_in_mid_interval_checkpoints_a_state_a_restart_can_start_from(tmp_path):
    """A stop request in mid-interval (placed on substep 30 by the engine's test hook
    TDEK_STOP_AFTER_SUBSTEPS, where the particles are on three levels). Up to 0.6.1 the
    engine synchronised there, cutting the steps of the particles in mid-step: they kept
    their step start's acceleration (8e-3 of the hole's pull here), and their velocities
    were off by about the hole's jerk times tau^2 / 2 (docs/decisions/stop-on-signal.md,
    session 9; the stripping of an intact beta = 0.5 star seen then had another cause, the
    levels carried into a longer interval: the test after this one). Now the run goes
    on to the first substep at which every particle closes its step. Checked: the
    checkpoint's acceleration is that of its own state (Newtonian hole: exactly the SPH
    force + self-gravity - x/r^3), and the restarted run conserves the energy as well as
    the uninterrupted one (test_hole_substeps.py's measure)."""
    from pytdek import snapshot, star
    from test_hole_substeps import energy_error
    ic = star.polytrope_particles(500, gamma=5.0 / 3.0, seed=11)
    snapshot.write_snapshot(tmp_path / "placed.h5", {"Scene": "placed"}, star.snapshot_fields(ic))

    def groups(out):
        return {"run": {"scene": "tde", "output_dir": str(tmp_path / out), "t_end": -1.0, "t_unit": "hr",
                        "dt_output": 10.0},
                "blackhole": {"mass_msun": 1e6, "spin": 0.0, "coords": "newtonian"},
                "star": {"ic_file": str(tmp_path / "placed.h5"), "n_particles": 500},
                "orbit": {"beta": 1.0, "r0_rt": 4.0}}

    whole = run_engine_nml(tmp_path, namelist(**groups("whole")), name="whole.nml")
    assert whole.returncode == 0, whole.stderr
    (tmp_path / "stopped.nml").write_text(namelist(**groups("stopped")))
    env = dict(os.environ, TDEK_STOP_AFTER_SUBSTEPS="30")
    stop = subprocess.run([str(engine_path()), str(tmp_path / "stopped.nml")], capture_output=True, text=True, env=env)
    assert stop.returncode == 128 + signal.SIGTERM, stop.stderr
    checkpoint = (tmp_path / "stopped" / "checkpoint_latest").read_text().strip()
    with h5py.File(tmp_path / "stopped" / checkpoint) as f:
        t_stop = f["Header"].attrs["Time"]
        x = f["PartType0/Coordinates"][:]
        acc = f["Checkpoint/Accelerations"][:]
        # a Newtonian scene stores SPH + self-gravity as one sum (particle_fields.f90 need_newtonian)
        assert "SPH_AccSPH" not in f["Checkpoint"] and "SPH_AccGrav" not in f["Checkpoint"]
        fluid = f["Checkpoint/SPH_AccForce"][:]
    hole = -x / np.linalg.norm(x, axis=1)[:, None] ** 3
    np.testing.assert_allclose(acc, fluid + hole, rtol=0, atol=1e-12 * np.abs(hole).max())
    snaps = sorted((tmp_path / "whole").glob("snap_[0-9]*.h5"))
    with h5py.File(snaps[-1]) as f:
        assert 0.0 < t_stop < f["Header"].attrs["Time"], "the stop must fall inside the run's one interval"
    env.pop("TDEK_STOP_AFTER_SUBSTEPS")
    again = subprocess.run([str(engine_path()), str(tmp_path / "stopped.nml"), "--set", "run.restart=.true."],
                           capture_output=True, text=True, env=env)
    assert again.returncode == 0, again.stderr
    uninterrupted = energy_error(snaps)
    restarted = energy_error(sorted((tmp_path / "stopped").glob("snap_[0-9]*.h5")))
    assert restarted < 2.0 * uninterrupted + 1e-3, (restarted, uninterrupted)


def test_the_stop_hook_refuses_garbage(tmp_path):
    nml = slow_geodesic(tmp_path)
    for value in ("0", "-3", "ten", "1.5"):
        env = dict(os.environ, TDEK_STOP_AFTER_SUBSTEPS=value)
        result = subprocess.run([str(engine_path()), str(nml)], capture_output=True, text=True, env=env)
        assert result.returncode == 2 and "TDEK_STOP_AFTER_SUBSTEPS must be a positive integer" in result.stderr, \
            (value, result.returncode, result.stderr)


def test_an_interval_of_another_length_keeps_the_step_lengths(tmp_path):
    """Levels halve the synchronisation interval they were set in. A run that ends with a
    short interval (t_end just after an output) and is then restarted with a later t_end
    goes on in a longer interval; up to 0.6.2 the levels were carried as they were, so
    every particle's first step there was longer by the ratio of the two intervals (9x
    here; 7.7x at pericentre in the stop of docs/decisions/stop-on-signal.md, session 10,
    which stripped an intact star). Since 0.6.3 each step keeps its length (rounded down
    to the new grid), recorded in the checkpoint as LevelInterval. Checked against the
    same run made in one go: the extended run conserves the energy as well (the measure of
    test_hole_substeps.py) and makes as many particle updates."""
    from pytdek import snapshot, star
    from test_hole_substeps import energy_error
    ic = star.polytrope_particles(500, gamma=5.0 / 3.0, seed=11)
    snapshot.write_snapshot(tmp_path / "placed.h5", {"Scene": "placed"}, star.snapshot_fields(ic))

    def groups(out, t_end):
        return {"run": {"scene": "tde", "output_dir": str(tmp_path / out), "t_end": t_end, "t_unit": "hr",
                        "dt_output": 0.5},
                "blackhole": {"mass_msun": 1e6, "spin": 0.0, "coords": "newtonian"},
                "star": {"ic_file": str(tmp_path / "placed.h5"), "n_particles": 500},
                "orbit": {"beta": 1.0, "r0_rt": 4.0}}

    def counters(out):
        name = (tmp_path / out / "checkpoint_latest").read_text().strip()
        with h5py.File(tmp_path / out / name) as f:
            return f["Header"].attrs["Time"], f["Checkpoint"].attrs["Counters"]

    whole = run_engine_nml(tmp_path, namelist(**groups("whole", -1.0)), name="whole.nml")
    assert whole.returncode == 0, whole.stderr
    short = run_engine_nml(tmp_path, namelist(**groups("short", -1.45)), name="short.nml")
    assert short.returncode == 0, short.stderr
    (tmp_path / "longer.nml").write_text(namelist(**groups("short", -1.0)))
    longer = subprocess.run([str(engine_path()), str(tmp_path / "longer.nml"), "--set", "run.restart=.true."],
                            capture_output=True, text=True)
    assert longer.returncode == 0, longer.stderr
    assert "engine before 0.6.3" not in longer.stdout
    t_whole, (_, updates_whole) = counters("whole")
    t_longer, (_, updates_longer) = counters("short")
    assert t_whole == pytest.approx(t_longer, rel=1e-12)
    snaps_whole = sorted((tmp_path / "whole").glob("snap_[0-9]*.h5"))
    snaps_longer = sorted((tmp_path / "short").glob("snap_[0-9]*.h5"))
    error_whole, error_longer = energy_error(snaps_whole), energy_error(snaps_longer)
    print("updates", updates_whole, updates_longer, "energy error", error_whole, error_longer)
    # the short interval costs a few more steps (it must end on time), never fewer
    assert 1.0 <= updates_longer / updates_whole < 1.2, (updates_longer, updates_whole)
    assert error_longer < 1.5 * error_whole + 1e-4, (error_longer, error_whole)


def test_a_checkpoint_level_interval_is_validated_and_may_be_absent(tmp_path):
    """LevelInterval (0.6.3) is checked like every checkpoint value: a NaN or negative one
    makes the checkpoint unreadable, and the restart refuses it; so does a non-finite
    Checkpoint/Time (accepted before 0.6.4, when the restart then failed on the end time's
    test, and trapped in debug_checks builds). A checkpoint written before 0.6.3 has no
    LevelInterval: it restarts, keeping its levels as they are for the first interval."""
    from pytdek import snapshot, star
    ic = star.polytrope_particles(200, gamma=5.0 / 3.0, seed=5)
    snapshot.write_snapshot(tmp_path / "placed.h5", {"Scene": "placed"}, star.snapshot_fields(ic))
    groups = {"run": {"scene": "tde", "output_dir": str(tmp_path / "out"), "t_end": -1.5, "t_unit": "hr",
                      "dt_output": 0.5},
              "blackhole": {"mass_msun": 1e6, "spin": 0.0, "coords": "newtonian"},
              "star": {"ic_file": str(tmp_path / "placed.h5"), "n_particles": 200},
              "orbit": {"beta": 1.0, "r0_rt": 4.0}}
    first = run_engine_nml(tmp_path, namelist(**groups), name="first.nml")
    assert first.returncode == 0, first.stderr
    out = tmp_path / "out"
    newest = out / (out / "checkpoint_latest").read_text().strip()
    pristine = newest.read_bytes()
    with h5py.File(newest) as f:
        interval = f["Checkpoint"].attrs["LevelInterval"]
    # the last interval, from the output at -2 hr to t_end at -1.5 hr (code units: M)
    assert interval == pytest.approx(0.5 * 3600.0 / 4.925e0, rel=1e-3), interval
    restart = [str(engine_path()), str(tmp_path / "first.nml"), "--set", "run.restart=.true.",
               "--set", "run.t_end=-1.0"]
    for attr, bad in (("LevelInterval", float("nan")), ("LevelInterval", -1.0), ("Time", float("nan")),
                      ("Time", float("inf"))):
        newest.write_bytes(pristine)
        with h5py.File(newest, "r+") as f:
            f["Checkpoint"].attrs[attr] = bad
        result = subprocess.run(restart, capture_output=True, text=True)
        assert result.returncode == 2 and "unreadable" in result.stdout + result.stderr, (attr, bad, result.stderr)
    newest.write_bytes(pristine)
    with h5py.File(newest, "r+") as f:
        del f["Checkpoint"].attrs["LevelInterval"]
    result = subprocess.run(restart, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "warning: the checkpoint (engine before 0.6.3)" in result.stdout, result.stdout


@pytest.mark.slow
def test_a_stop_before_pericentre_and_a_restart_strip_nothing(tmp_path):
    """The probe of docs/decisions/levels-across-intervals.md at full size (about 2 min on
    2 cores): beta = 0.5, a* = -0.99, N = 5000, stopped in substep 400 (t = 1898 M,
    pericentre at 2429 M) and restarted. Engines up to 0.6.2 stripped 0.46 % of the star
    beyond 1.5 R* (r_99 0.707 R* at 0.25 d against 0.514 uninterrupted); 0.6.3 gives 0.515
    against 0.513, nothing stripped."""
    import sys
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    import signal_restart_tde as probe
    star = probe.cached_relaxed_star(probe.N)
    engine = str(engine_path())
    probe.run(engine, tmp_path / "whole", star)
    r99_whole, beyond_whole = probe.tail(sorted((tmp_path / "whole").glob("snap_*.h5"))[-1])
    text = probe.run(engine, tmp_path / "stopped", star, stop_substep=400)
    assert "stopped by signal" in text, text[-2000:]
    probe.run(engine, tmp_path / "stopped", star, "--set", "run.restart=.true.")
    r99, beyond = probe.tail(sorted((tmp_path / "stopped").glob("snap_*.h5"))[-1])
    assert beyond_whole == 0.0 and beyond == 0.0, (beyond_whole, beyond)
    assert abs(r99 - r99_whole) < 0.03 * r99_whole, (r99, r99_whole)
