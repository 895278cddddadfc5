"""Snapshot I/O (pytdek.snapshot) and the relaxed-star cache (pytdek.star_cache)."""

import os

import h5py
import numpy as np
import pytest

from pytdek import snapshot, star, star_cache
from pytdek.constants import MSUN_G, RSUN_CM

KEY = dict(mass=1.0, radius=1.0, gamma=5.0 / 3.0, n_particles=500, kernel="wendland_c4",
           version="test-1")


def star_fields(n=KEY["n_particles"], seed=0):
    return star.snapshot_fields(star.polytrope_particles(n, seed=seed))


def test_snapshot_round_trip_and_layout(tmp_path):
    fields = star_fields()
    path = snapshot.write_snapshot(tmp_path / "s.h5", {"Time": 2.5, "Scene": "relax"}, fields)
    header, back = snapshot.read_snapshot(path)
    assert set(back) == set(fields)
    for name in fields:
        np.testing.assert_array_equal(back[name], fields[name])
    assert back["Coordinates"].shape == (500, 3)
    assert header["Time"] == 2.5 and header["Scene"] == "relax"
    np.testing.assert_array_equal(header["NumPart_ThisFile"], [500, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(header["NumPart_Total"], [500, 0, 0, 0, 0, 0])
    assert len(header["MassTable"]) == 6 and header["NumFilesPerSnapshot"] == 1
    assert header["BoxSize"] == 0 and header["Redshift"] == 0
    with h5py.File(path) as f:   # GADGET layout, read without pytdek
        assert f["PartType0/Coordinates"].shape == (500, 3)
        # the engine's type (fortran/base/particle_fields.f90: int64), as the engine writes it
        assert f["PartType0/ParticleIDs"].dtype == np.int64
        assert f["PartType0/Masses"].attrs["Units"].decode() == snapshot.FIELDS["Masses"]["units"]
    assert [p.name for p in tmp_path.iterdir()] == ["s.h5"]  # no temporary left


def test_snapshot_rejects_bad_fields_and_leaves_no_file(tmp_path):
    with pytest.raises(ValueError, match="unknown"):
        snapshot.write_snapshot(tmp_path / "a.h5", {}, {"Coordinates": np.zeros((2, 3)),
                                                       "Colour": np.zeros(2)})
    with pytest.raises(ValueError, match="shape"):
        snapshot.write_snapshot(tmp_path / "b.h5", {}, {"Coordinates": np.zeros((2, 3)),
                                                       "Masses": np.zeros(3)})
    assert list(tmp_path.iterdir()) == []


def test_snapshot_write_is_atomic(tmp_path, monkeypatch):
    """A failure while writing leaves the previous file intact and no temporary."""
    path = tmp_path / "s.h5"
    snapshot.write_snapshot(path, {"Time": 1.0}, {"Coordinates": np.ones((4, 3))})

    class Boom(RuntimeError):
        pass

    real_create = h5py.Group.create_dataset

    def failing(self, name, *a, **k):
        if name == "Masses":
            raise Boom
        return real_create(self, name, *a, **k)

    monkeypatch.setattr(h5py.Group, "create_dataset", failing)
    with pytest.raises(Boom):
        snapshot.write_snapshot(path, {"Time": 2.0}, {"Coordinates": np.zeros((4, 3)),
                                                      "Masses": np.ones(4)})
    monkeypatch.undo()
    header, fields = snapshot.read_snapshot(path)
    assert header["Time"] == 1.0 and "Masses" not in fields
    assert [p.name for p in tmp_path.iterdir()] == ["s.h5"]


def test_cache_dir_from_environment(tmp_path, monkeypatch):
    monkeypatch.setenv(star_cache.ENV_VAR, str(tmp_path / "c"))
    assert star_cache.default_cache_dir() == tmp_path / "c"
    assert star_cache.cache_path(**KEY).parent == tmp_path / "c"
    monkeypatch.delenv(star_cache.ENV_VAR)
    assert star_cache.default_cache_dir() == \
        __import__("pathlib").Path.home() / ".cache" / "tdek" / "stars"


def test_second_request_served_from_cache(tmp_path):
    builds = []

    def builder():
        builds.append(1)
        return {"Scene": "relax", "Time": 10.0}, star_fields()

    assert star_cache.lookup(**KEY, cache_dir=tmp_path) is None
    path1, hit1 = star_cache.get_or_build(builder, **KEY, cache_dir=tmp_path, progress=None)
    mtime = os.stat(path1).st_mtime_ns
    path2, hit2 = star_cache.get_or_build(builder, **KEY, cache_dir=tmp_path, progress=None)
    assert (hit1, hit2) == (False, True)
    assert len(builds) == 1 and path1 == path2
    assert os.stat(path2).st_mtime_ns == mtime          # not rewritten
    assert star_cache.lookup(**KEY, cache_dir=tmp_path) == path1
    header, fields = snapshot.read_snapshot(path2)
    assert header["Kernel"] == "wendland_c4" and header["CodeVersion"] == "test-1"
    np.testing.assert_array_equal(fields["Coordinates"], star_fields()["Coordinates"])


@pytest.mark.parametrize("change", [dict(mass=0.6), dict(radius=0.014),
                                    dict(gamma=4.0 / 3.0), dict(n_particles=501),
                                    dict(kernel="cubic_spline"), dict(version="test-2"),
                                    dict(relaxation="damped")])
def test_different_key_misses(tmp_path, change):
    star_cache.store({}, star_fields(), **KEY, cache_dir=tmp_path)
    other = {**KEY, **change}
    assert star_cache.star_key(**other) != star_cache.star_key(**KEY)
    assert star_cache.lookup(**other, cache_dir=tmp_path) is None
    builds = []

    def builder():
        builds.append(1)
        return {}, star_fields(other["n_particles"])

    _, hit = star_cache.get_or_build(builder, **other, cache_dir=tmp_path, progress=None)
    assert not hit and len(builds) == 1
    assert star_cache.lookup(**KEY, cache_dir=tmp_path) is not None   # original kept


def test_foreign_or_corrupt_file_is_a_miss(tmp_path):
    path = star_cache.cache_path(**KEY, cache_dir=tmp_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"not hdf5")
    assert star_cache.lookup(**KEY, cache_dir=tmp_path) is None
    # a valid snapshot at that path but with another record
    snapshot.write_snapshot(path, {"StarCacheRecord": "something else"}, star_fields())
    assert star_cache.lookup(**KEY, cache_dir=tmp_path) is None


def test_key_is_stable_and_exact():
    assert star_cache.star_key(**KEY) == star_cache.star_key(**KEY)
    assert star_cache.star_key(**{**KEY, "gamma": 5 / 3 + 1e-15}) != star_cache.star_key(**KEY)
    with pytest.raises(ValueError):
        star_cache.star_key(**{**KEY, "gamma": 1.0})


def test_snapshot_loads_in_yt(tmp_path):
    """CONTRACT: the layout loads in yt's GADGET-HDF5 frontend as it is (skipped
    without yt)."""
    yt = pytest.importorskip("yt")
    units = {"UnitLength_in_cm": RSUN_CM, "UnitMass_in_g": MSUN_G,
             "UnitTime_in_s": 1593.0, "UnitVelocity_in_cm_per_s": RSUN_CM / 1593.0}
    path = snapshot.write_snapshot(tmp_path / "s.h5", {"Scene": "relax", **units},
                                   star_fields())
    ds = yt.load(str(path), unit_base={
        "length": (units["UnitLength_in_cm"], "cm"), "mass": (units["UnitMass_in_g"], "g"),
        "velocity": (units["UnitVelocity_in_cm_per_s"], "cm/s")},
        bounding_box=[[-1.1, 1.1]] * 3)
    ad = ds.all_data()
    assert ad["PartType0", "Coordinates"].shape == (KEY["n_particles"], 3)
    assert float(ad["PartType0", "Masses"].sum().to("g")) == pytest.approx(MSUN_G, rel=1e-12)


def _build_slowly(count_file, started_file):
    """A builder that records each call (one line per build) and takes a while."""
    import time
    with open(count_file, "a") as f:
        f.write("build\n")
    open(started_file, "w").close()
    time.sleep(1.0)
    return {"Scene": "relax"}, star_fields()


def _get_in_child(cache_dir, count_file, started_file, queue):
    path, hit = star_cache.get_or_build(lambda: _build_slowly(count_file, started_file),
                                        **KEY, cache_dir=cache_dir, progress=None)
    queue.put((str(path), hit))


def test_concurrent_processes_build_one_star_once(tmp_path):
    """Three processes ask for the same missing star at once: the first builds it under the
    entry's file lock, the others wait and are served the file; one build in all."""
    import multiprocessing
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    count, started = tmp_path / "builds.txt", tmp_path / "started"
    first = ctx.Process(target=_get_in_child, args=(tmp_path / "c", count, started, queue))
    first.start()
    while not started.exists():  # the first is building now; the others must wait for it
        pass
    others = [ctx.Process(target=_get_in_child, args=(tmp_path / "c", count, started, queue))
              for _ in range(2)]
    for p in others:
        p.start()
    results = [queue.get(timeout=60) for _ in range(3)]
    for p in [first, *others]:
        p.join(timeout=60)
        assert p.exitcode == 0
    assert count.read_text().count("build") == 1
    assert sorted(hit for _, hit in results) == [False, True, True]
    assert len({path for path, _ in results}) == 1
    assert star_cache.lookup(**KEY, cache_dir=tmp_path / "c") is not None


def test_the_pipeline_key_follows_the_relaxation_method():
    """a star relaxed by another &relax method is another cache entry"""
    from pytdek import pipeline
    params = {"star": {"gamma": 1.6666667, "n_particles": 500}, "relax": {"method": "shift"}}
    shift = pipeline.cached_star_key(params)
    damped = pipeline.cached_star_key({**params, "relax": {"method": "damped"}})
    assert shift["relaxation"] == "shift" and damped["relaxation"] == "damped"
    assert star_cache.star_key(**shift) != star_cache.star_key(**damped)
