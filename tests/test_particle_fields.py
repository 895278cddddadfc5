"""The particle field table (fortran/base/particle_fields.f90) against the files the
engine writes: a snapshot lists exactly the table's snapshot fields with their units,
descriptions, dtypes and shapes, and a checkpoint read back (checkpoint_read) and written
again (checkpoint_write) restores every field the table sends to files."""

import h5py
import numpy as np
import pytest

from conftest import namelist, run_engine_nml
from pytdek import _tdek, snapshot, star
from pytdek.constants import G_CGS, MSUN_G, RSUN_CM

N_STAR = 300
T_DYN_S = (RSUN_CM**3 / (G_CGS * MSUN_G)) ** 0.5  # solar star


#: the SPH scenes' layouts (particle_fields.f90 need_*): a relaxation stores SPH and
#: self-gravity as one sum; a KS disruption with hole substeps stores them apart, with the
#: relativistic rates and the hole flow's velocity (not written)
LAYOUTS = {"relax": ("always", "newtonian"), "tde_ks": ("always", "relativistic", "split")}


@pytest.fixture(scope="module", params=sorted(LAYOUTS))
def sph_run(request, tmp_path_factory):
    """a short relaxation, or a short KS disruption, of a placed star: snapshots and a
    checkpoint of an SPH scene"""
    d = tmp_path_factory.mktemp("fields")
    ic = star.polytrope_particles(N_STAR, gamma=5.0 / 3.0, seed=5)
    snapshot.write_snapshot(d / "placed.h5", {"Scene": "placed"}, star.snapshot_fields(ic))
    if request.param == "relax":
        groups = {"run": {"scene": "relax", "output_dir": str(d / "out"), "t_end": 1.0 * T_DYN_S, "t_unit": "s",
                          "dt_output": 0.5 * T_DYN_S, "dt_checkpoint": 0.5 * T_DYN_S},
                  "star": {"ic_file": str(d / "placed.h5")},
                  "relax": {"method": "damped", "damping": 1.0, "ekin_stop": 0.0}}
    else:
        groups = {"run": {"scene": "tde", "output_dir": str(d / "out"), "t_end": 4.0, "t_unit": "M",
                          "dt_output": 2.0, "dt_checkpoint": 2.0},
                  "blackhole": {"mass_msun": 1e6, "spin": 0.5, "coords": "KS"},
                  "star": {"ic_file": str(d / "placed.h5"), "n_particles": N_STAR},
                  "orbit": {"beta": 1.0, "r0_rt": 3.0}}
    result = run_engine_nml(d, namelist(**groups))
    assert result.returncode == 0, result.stderr
    return request.param, d / "out"


def test_engine_table_is_consistent():
    rows = snapshot.engine_field_table()
    written = [row["dataset"] for row in rows if row["output"] != "none"]
    # every field written to files has a dataset name, and none is written twice
    assert "" not in written and len(written) == len(set(written))
    assert all(row["dataset"] == "" for row in rows if row["output"] == "none")
    names = [row["name"] for row in rows]
    assert len(names) == len(set(names)) and all(names)
    # every field is described; snapshot fields are allocated in every scene
    assert all(row["description"] for row in rows)
    assert all(row["family"] == "base" for row in rows if row["output"].startswith("snapshot"))
    assert set(snapshot.FIELDS) == {"Coordinates", "Velocities", "ParticleIDs", "Masses", "LorentzFactor",
                                    "InternalEnergy", "Density", "SmoothingLength", "Potential"}
    assert snapshot.FIELDS["ParticleIDs"]["dtype"] == np.int64


def test_snapshot_field_list_from_file_equals_engine_table(sph_run):
    _, sph_run = sph_run
    snap = sorted(sph_run.glob("snap_[0-9]*.h5"))[-1]
    from_file = snapshot.read_field_table(snap)
    table = snapshot.FIELDS
    assert set(from_file) == set(table)
    with h5py.File(snap, "r") as f:
        n = f["Header"].attrs["NumPart_ThisFile"][0]
    for name, row in table.items():
        got = from_file[name]
        assert got["units"] == row["units"], name
        assert got["description"] == row["description"], name
        assert got["dtype"] == row["dtype"], name
        assert got["shape"] == row["shape"], name
    # the reader returns exactly those fields, one row per particle
    _, fields = snapshot.read_snapshot(snap)
    assert set(fields) == set(table) and all(len(a) == n for a in fields.values())


def _datasets(path):
    with h5py.File(path, "r") as f:
        out = {}
        for group in ("PartType0", "Checkpoint"):
            for name, ds in f[group].items():
                out[name] = (ds[()], ds.dtype, dict(ds.attrs))
        return out


def test_checkpoint_round_trip_restores_every_table_field(sph_run, tmp_path):
    layout, sph_run = sph_run
    latest = sph_run / (sph_run / "checkpoint_latest").read_text().strip()
    ierr = _tdek.bind_sph.checkpoint_copy(str(sph_run), str(tmp_path))
    assert ierr == 0
    copy = tmp_path / (tmp_path / "checkpoint_latest").read_text().strip()
    a, b = _datasets(latest), _datasets(copy)
    written = {k: v for k, v in snapshot.engine_fields(("snapshot", "snapshot_gas", "checkpoint")).items()
               if v["need"] in LAYOUTS[layout]}
    # the scene writes exactly the fields of its layout
    assert set(a) == set(written) == set(b)
    for name, row in written.items():
        assert name in a and name in b, name
        values_a, dtype_a, attrs_a = a[name]
        values_b, dtype_b, attrs_b = b[name]
        assert dtype_a == dtype_b == row["dtype"], name
        assert values_a.shape == values_b.shape and values_a.shape[1:] == row["shape"], name
        assert values_a.tobytes() == values_b.tobytes(), name
        assert attrs_a["Units"].decode() == row["units"] and attrs_a == attrs_b, name
    # the SPH fields are not all trivial (the copy is not of initial values)
    assert all(np.ptp(a[k][0]) > 0 for k in ("SPH_Omega", "SPH_Vsig", "SPH_DensitySPH", "SPH_Divv"))
