"""Scene tde, run.stop_when_frozen (fortran/evolve/energy_freeze.f90,
docs/decisions/auto-stop.md): the engine's Delta E / E_ref and dM/dE are pytdek's analysis of
the same snapshot; the run stops at the output that an independent numpy implementation of
the rule predicts from the snapshots, or runs to t_end with a tight tolerance; a restart
continues the test from the checkpoint's record; bad keys are refused."""

from pathlib import Path

import h5py
import numpy as np
import pytest

from conftest import namelist, run_engine_nml
from pytdek import kerr, snapshot, star
from pytdek.constants import HOUR_S, MSUN_G
from pytdek.boundness import constants_histograms, energy_reference, energy_spread, specific_constants

N_STAR = 300
DT_HR = 0.5            # outputs every 0.5 hr
INTERVAL_HR = 1.0      # the freeze interval: two outputs
T_END_HR = 5.0
TIGHT = 1e-9           # never reached: the run goes on to t_end
# the engine's histogram (energy_freeze.f90): bins of 0.1 E_ref over +-5 E_ref about the orbit's energy
EDGES = np.linspace(-5.0, 5.0, 101)


@pytest.fixture(scope="module")
def placed_star(tmp_path_factory):
    d = tmp_path_factory.mktemp("star")
    ic = star.polytrope_particles(N_STAR, seed=11)
    snapshot.write_snapshot(d / "placed.h5", {}, star.snapshot_fields(ic))
    return d / "placed.h5"


def groups_for(out, star_file, coords, tol, t_end=T_END_HR, **run):
    g = {"run": {"scene": "tde", "output_dir": str(out), "t_end": t_end, "t_unit": "hr",
                 "dt_output": DT_HR, "dt_checkpoint": DT_HR, "keep_checkpoints": 1000,
                 "stop_when_frozen": True, "freeze_tolerance": tol, "freeze_interval": INTERVAL_HR},
         "blackhole": {"mass_msun": 1e6, "spin": 0.5 if coords != "newtonian" else 0.0, "coords": coords},
         "star": {"ic_file": str(star_file), "n_particles": N_STAR},
         "orbit": {"beta": 1.0, "r0_rt": 1.5}}
    g["run"].update(run)
    return g


def run(tmp_path, name, groups):
    result = run_engine_nml(tmp_path, namelist(**groups), name=f"{name}.nml")
    assert result.returncode == 0, result.stdout + result.stderr
    return result


def snapshots(out):
    return sorted(Path(out).glob("snap_[0-9]*.h5"))


def pytdek_measure(path):
    """(t since pericentre, Delta E/E_ref, mass fractions below / in EDGES bins / above) by pytdek."""
    snap = snapshot.load(path)
    e_ref = energy_reference(snap)
    hdr = snap.header
    x, v = np.atleast_2d(hdr["InitialCMPosition"]), np.atleast_2d(hdr["InitialCMVelocity"])
    if snap.coords in ("BL", "KS"):
        eps_orbit = float(kerr.constants_of_motion(x, v, snap.spin, snap.coords)[0][0] - 1.0)
    else:
        eps_orbit = float(0.5 * np.dot(v[0], v[0]) - 1.0 / np.linalg.norm(x[0]))
    hist = constants_histograms(snap, bins=(eps_orbit + e_ref * EDGES, np.linspace(-1.0, 1.0, EDGES.size)))["energy"]["mass"]
    eps = specific_constants(snap)[0]
    m_msun = snap.mass * snap.unit("UnitMass_in_g") / MSUN_G
    below = m_msun[eps < eps_orbit + e_ref * EDGES[0]].sum()
    above = m_msun[eps > eps_orbit + e_ref * EDGES[-1]].sum()
    fractions = np.concatenate([[below], hist, [above]]) / m_msun.sum()
    return snap.time_since_pericentre, energy_spread(snap), fractions, snap.unit("UnitTime_in_s")


def snapshot_time_unit_s(measures):
    return measures[0][3]


def hours(measures, t):
    return t * snapshot_time_unit_s(measures) / HOUR_S


def scene_memory(checkpoint):
    """The engine's kept measures of a checkpoint: {time: (spread, fractions)}."""
    with h5py.File(checkpoint, "r") as f:
        packed = f["Checkpoint/SceneMemory"][()]
    assert packed[0] == 1.0
    n = int(packed[1])
    rows = packed[2:].reshape(n, 104)
    return {row[0]: (row[1], row[2:]) for row in rows}


def comparisons(measures):
    """(k, spread change, histogram change) at each output k at or after pericentre that has an
    output at least INTERVAL older, itself at or after pericentre, to compare with (the newest)."""
    times = np.array([m[0] for m in measures])
    interval = INTERVAL_HR * HOUR_S / snapshot_time_unit_s(measures)
    out = []
    for k, (t, s, f, _) in enumerate(measures):
        earlier = [j for j in range(k) if 0 <= times[j] <= t - interval * (1 - 1e-9)]
        if t >= 0 and earlier:
            j = earlier[-1]
            out.append((k, abs(s - measures[j][1]) / measures[j][1], 0.5 * np.abs(f - measures[j][2]).sum()))
    return out


def predicted_stop(measures, tol):
    """The first output where both changes are below tol; None if none."""
    return next((k for k, ds, dh in comparisons(measures) if ds < tol and dh < tol), None)


def changes(measures):
    return np.array([max(ds, dh) for _, ds, dh in comparisons(measures)])


@pytest.fixture(scope="module")
def tight_runs(placed_star, tmp_path_factory):
    d = tmp_path_factory.mktemp("tight")
    out = {}
    for coords in ("KS", "newtonian"):
        result = run(d, coords, groups_for(d / coords, placed_star, coords, TIGHT))
        out[coords] = (d / coords, result.stdout, [pytdek_measure(p) for p in snapshots(d / coords)])
    return out


@pytest.mark.parametrize("coords", ["KS", "newtonian"])
def test_engine_measure_is_pytdek_analysis_of_the_snapshot(tight_runs, coords):
    out, _, measures = tight_runs[coords]
    by_time = {m[0]: m for m in measures}
    checked = 0
    for cp in sorted(out.glob("checkpoint_*.h5")):
        for t, (spread, fractions) in scene_memory(cp).items():
            _, py_spread, py_fractions, _ = by_time[t]      # the same time, bit for bit
            assert spread == pytest.approx(py_spread, rel=1e-12, abs=0)
            assert np.allclose(fractions, py_fractions, rtol=0, atol=1e-13)
            assert abs(fractions.sum() - 1.0) < 1e-13
            checked += 1
    assert checked >= 5
    # the histogram is not trivial: the debris spreads over several bins
    assert np.count_nonzero(measures[-1][2] > 0) >= 5


def test_tight_tolerance_runs_to_t_end(tight_runs):
    out, stdout, measures = tight_runs["KS"]
    assert hours(measures, measures[-1][0]) == pytest.approx(T_END_HR, rel=1e-12)
    assert "stopping" not in stdout
    assert stdout.count("tdek: freeze test at t") == len(changes(measures))


@pytest.fixture(scope="module")
def early_stop(tight_runs, placed_star, tmp_path_factory):
    """A tolerance between two of the tight run's changes, chosen so that the run stops early."""
    _, _, measures = tight_runs["KS"]
    # between two distinct changes: the histogram's are multiples of the particle mass, and
    # a tolerance between two equal ones would hang on the last bit of the sums
    order = np.unique(np.round(changes(measures), 12))
    tol = float(np.sqrt(order[len(order) // 2 - 1] * order[len(order) // 2]))
    k = predicted_stop(measures, tol)
    assert k is not None and k < len(measures) - 1, (order, tol)
    d = tmp_path_factory.mktemp("early")
    result = run(d, "early", groups_for(d / "out", placed_star, "KS", tol))
    return tol, k, d / "out", result.stdout


def test_run_stops_at_the_predicted_output(tight_runs, early_stop):
    tight_out, _, measures = tight_runs["KS"]
    tol, k, out, stdout = early_stop
    snaps = snapshots(out)
    assert len(snaps) == k + 1, (len(snaps), k)
    assert snapshot.load(snaps[-1]).time_since_pericentre == measures[k][0]
    assert "stopping: the debris' energy distribution is frozen" in stdout
    assert "tdek: done" in stdout
    # the final state is checkpointed, and it is the tight run's state at that output
    with h5py.File(sorted(out.glob("checkpoint_*.h5"))[-1]) as f:
        assert f["Checkpoint"].attrs["Time"] == f["Header"].attrs["Time"]
        assert f["Header"].attrs["TimeSincePericentre"] == measures[k][0]
    a = snapshot.read_snapshot(snaps[-1])[1]
    b = snapshot.read_snapshot(snapshots(tight_out)[k])[1]
    for key in ("Coordinates", "Velocities", "InternalEnergy"):
        assert np.array_equal(a[key], b[key]), key


def test_restart_continues_the_freeze_test(early_stop, placed_star, tmp_path):
    tol, k, out_full, _ = early_stop
    measures_full = [pytdek_measure(p) for p in snapshots(out_full)]
    t_stop_hr = hours(measures_full, measures_full[k][0])
    # stop one output before the freeze (t_end), then restart: without the checkpoint's record the
    # restarted run could compare only INTERVAL after its start, and would stop later
    out = tmp_path / "out"
    first = groups_for(out, placed_star, "KS", tol, t_end=t_stop_hr - DT_HR)
    run(tmp_path, "first", first)
    assert len(snapshots(out)) == k
    again = groups_for(out, placed_star, "KS", tol, restart=True)
    result = run(tmp_path, "again", again)
    assert "stopping: the debris' energy distribution is frozen" in result.stdout
    snaps = snapshots(out)
    assert len(snaps) == k + 1
    a = snapshot.read_snapshot(snaps[-1])[1]
    b = snapshot.read_snapshot(snapshots(out_full)[k])[1]
    for key in ("Coordinates", "Velocities", "InternalEnergy"):
        assert np.array_equal(a[key], b[key]), key


def test_off_by_default_writes_no_record(placed_star, tmp_path):
    g = groups_for(tmp_path / "out", placed_star, "KS", TIGHT, t_end=-0.5)
    for key in ("stop_when_frozen", "freeze_tolerance", "freeze_interval"):
        del g["run"][key]
    result = run(tmp_path, "off", g)
    assert "freeze test" not in result.stdout
    for cp in (tmp_path / "out").glob("checkpoint_*.h5"):
        with h5py.File(cp) as f:
            assert "SceneMemory" not in f["Checkpoint"]


@pytest.mark.parametrize("override, key", [
    ({"scene": "relax"}, "run.stop_when_frozen"),
    ({"freeze_interval": 0.25}, "run.freeze_interval"),
    ({"freeze_tolerance": 0.0}, "run.freeze_tolerance"),
    ({"freeze_tolerance": 1.0}, "run.freeze_tolerance"),
    ({"freeze_interval": -1.0}, "run.freeze_interval"),
])
def test_invalid_freeze_keys_refused(placed_star, tmp_path, override, key):
    g = groups_for(tmp_path / "out", placed_star, "KS", 0.01)
    g["run"].update(override)
    result = run_engine_nml(tmp_path, namelist(**g), check=True)
    assert result.returncode == 2
    lines = [ln for ln in (result.stdout + result.stderr).splitlines() if "error" in ln]
    assert len(lines) == 1 and key in lines[0], result.stdout + result.stderr
