"""Snapshot files: HDF5 in the GADGET/SWIFT layout of CONTRACT.md.

A snapshot holds group ``Header`` (attributes) and group ``PartType0`` (one dataset per
gas field, one row per particle). What a gas field may be (dataset name, trailing
shape, dtype, units, description) is not kept here: :func:`engine_fields` reads it from
the engine's particle field table (``fortran/base/particle_fields.f90``, through the
binding ``bind_sph.particle_field_info``), and :func:`read_field_table` reads it from a
file's ``Units`` and ``Description`` attributes. :data:`FIELDS` is the engine's table of
snapshot fields. Writers fill the GADGET header
attributes that follow from the data (``NumPart_ThisFile``, ``NumPart_Total``,
``MassTable``, ``NumFilesPerSnapshot``, ``BoxSize``, ``Redshift``, ``Time`` = 0 unless
given) and write atomically: to a temporary file in the same directory, then renamed, so
a reader never sees a half-written snapshot. Readers list the fields from the file.

The reading side for analysis: :func:`load` gives a :class:`Snapshot` (header, fields,
where it came from, with typed accessors), :func:`snapshot_paths` the snapshots of an
output directory in order, :func:`accreted_mass` and :func:`initial_mass` the mass the
run's ``accreted.h5`` removed before a snapshot and the mass present at the start.

Physical units without multiplying by hand: :func:`quantity` (one field) and
``load(path, units=True)`` (all fields) give unyt arrays in cgs, from the unit column of
:data:`FIELDS` and the header's ``Unit*`` attributes; :func:`to_sarracen` gives a
sarracen SarracenDataFrame (columns x, y, z, vx, vy, vz, m, h, rho, u, ...; its ``units``
name each column's unit, its ``params`` hold Phantom's udist, umass, utime and hfact).
:func:`yt_load` opens a snapshot in yt with the header's units and the kernel support that
tdek uses. unyt, yt and sarracen are the optional extras ``pytdek[yt]`` and
``pytdek[sarracen]``.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

__all__ = ["FIELDS", "engine_field_table", "engine_fields", "read_field_table", "write_snapshot", "read_snapshot",
           "Snapshot", "load", "snapshot_paths", "accreted_mass", "initial_mass", "quantity", "field_unit",
           "to_sarracen", "SARRACEN_COLUMNS", "yt_load"]

# the engine table's codes (fortran/base/particle_fields.f90 store_* and out_*)
_STORAGE = {1: ((), "f8"), 2: ((3,), "f8"), 3: ((), "i8"), 4: ((), "i4"), 5: ((), "bool"), 6: ((), "f4")}
_OUTPUT = {0: "none", 1: "snapshot", 2: "snapshot_gas", 3: "checkpoint"}
_FAMILY = {1: "base", 2: "sph"}
_NEED = {0: "always", 1: "split", 2: "relativistic", 3: "newtonian"}


def engine_field_table() -> list[dict]:
    """Every row of the engine's particle field table, in its order: dict(name
    (particles_t component), dataset ('' if never written), shape (trailing), dtype,
    units, description, family ('base' or 'sph'), output ('none', 'snapshot',
    'snapshot_gas' (scenes with gas), 'checkpoint'), bytes (per particle in the
    engine's memory in an SPH scene; 0 for a field it derives when written, as Density),
    need (the SPH scenes that store it: 'always', 'split' (hole substeps),
    'relativistic', 'newtonian' (not relativistic: SPH and self-gravity as one sum)))."""
    from . import _tdek
    b = _tdek.bind_sph
    rows = []
    for f in range(1, int(b.particle_field_count()) + 1):
        name, dataset, units, description, storage, family, where, nbytes, need, ierr = b.particle_field_info(f)
        if ierr != 0:
            raise RuntimeError(f"particle_field_info({f}): ierr {ierr}")
        shape, dtype = _STORAGE[int(storage)]
        rows.append(dict(name=name.decode().strip(), dataset=dataset.decode().strip(), shape=shape,
                         dtype=np.dtype(dtype), units=units.decode().strip(),
                         description=description.decode().strip(),
                         family=_FAMILY[int(family)], output=_OUTPUT[int(where)],
                         bytes=int(nbytes), need=_NEED[int(need)]))
    return rows


def engine_fields(output: tuple[str, ...] = ("snapshot", "snapshot_gas")) -> dict:
    """The rows of :func:`engine_field_table` written to ``output``, by dataset name."""
    return {row["dataset"]: row for row in engine_field_table() if row["output"] in output}


def read_field_table(path: str | os.PathLike, group: str = "PartType0") -> dict:
    """The fields of a file's group as the file describes them: dataset name ->
    dict(shape (trailing), dtype, units, description), from the datasets and their
    ``Units`` and ``Description`` attributes."""
    with h5py.File(path, "r") as f:
        return {name: dict(shape=ds.shape[1:], dtype=ds.dtype,
                           units=_plain(ds.attrs.get("Units", "")),
                           description=_plain(ds.attrs.get("Description", "")))
                for name, ds in f[group].items()}


#: the engine's snapshot fields (dataset name -> see :func:`engine_fields`)
FIELDS = engine_fields()

#: number of GADGET particle types in the per-type header arrays (gas = index 0)
N_TYPES = 6


def _header_defaults(n_part: int) -> dict:
    counts = np.zeros(N_TYPES, dtype=np.uint64)
    counts[0] = n_part
    return {
        "Time": 0.0,
        "NumPart_ThisFile": counts,
        "NumPart_Total": counts.copy(),
        "NumPart_Total_HighWord": np.zeros(N_TYPES, dtype=np.uint64),
        "MassTable": np.zeros(N_TYPES),
        "NumFilesPerSnapshot": 1,
        "BoxSize": 0.0,
        "Redshift": 0.0,
    }


def _checked_fields(fields: dict) -> tuple[dict, int]:
    if "Coordinates" not in fields:
        raise ValueError("snapshot fields: 'Coordinates' is required")
    out = {}
    n_part = None
    for name, values in fields.items():
        if name not in FIELDS:
            raise ValueError(f"snapshot field {name!r}: unknown; allowed: {', '.join(FIELDS)}")
        trailing, dtype = FIELDS[name]["shape"], FIELDS[name]["dtype"]
        a = np.asarray(values)
        if n_part is None:
            n_part = a.shape[0] if a.ndim else -1
        if a.shape != (n_part, *trailing):
            raise ValueError(f"snapshot field {name!r}: shape {a.shape}, expected "
                             f"({n_part}, {', '.join(map(str, trailing))})".replace(", )", ")"))
        if np.issubdtype(dtype, np.integer):
            if a.size and (not np.issubdtype(a.dtype, np.integer) or a.min() < 0):
                raise ValueError(f"snapshot field {name!r}: must be non-negative integers")
        a = a.astype(dtype)
        out[name] = a
    return out, n_part


def write_snapshot(path: str | os.PathLike, header: dict, fields: dict) -> Path:
    """Write ``fields`` (name -> array, see :data:`FIELDS`) and the header attributes
    ``header`` (merged over the GADGET defaults) to ``path`` atomically. Returns the path."""
    path = Path(path)
    data, n_part = _checked_fields(fields)
    attrs = _header_defaults(n_part)
    attrs.update(header)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            hdr = f.create_group("Header")
            for key, value in attrs.items():
                # strings fixed-length, as the engine writes them (it cannot read h5py's
                # variable-length strings: a relaxed star's Scene must reach it)
                hdr.attrs[key] = np.bytes_(value.encode()) if isinstance(value, str) else value
            gas = f.create_group("PartType0")
            for name, a in data.items():
                ds = gas.create_dataset(name, data=a)
                # as the engine writes them (io_hdf5.f90 describe)
                ds.attrs["Units"] = np.bytes_(FIELDS[name]["units"])
                ds.attrs["Description"] = np.bytes_(FIELDS[name]["description"])
            f.flush()
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise
    return path


def _plain(value):
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray):
        return value
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_snapshot(path: str | os.PathLike) -> tuple[dict, dict]:
    """Read a snapshot: (header attributes as a dict, fields of PartType0 as arrays)."""
    with h5py.File(path, "r") as f:
        header = {k: _plain(v) for k, v in f["Header"].attrs.items()}
        fields = {name: ds[()] for name, ds in f["PartType0"].items()}
    return header, fields


@dataclass
class Snapshot:
    """A snapshot in memory: header attributes, PartType0 fields and where it came from."""
    header: dict
    fields: dict
    path: Path | None = None

    def __iter__(self):
        # header, fields = snapshot (as read_snapshot returns them)
        return iter((self.header, self.fields))

    @property
    def coords(self) -> str:
        c = self.header.get("Coords", "newtonian")
        return c.decode() if isinstance(c, bytes) else str(c)

    @property
    def spin(self) -> float:
        return float(self.header.get("Spin", 0.0))

    @property
    def pos(self) -> np.ndarray:
        return np.asarray(self.fields["Coordinates"], dtype=np.float64)

    @property
    def vel(self) -> np.ndarray:
        return np.asarray(self.fields["Velocities"], dtype=np.float64)

    @property
    def mass(self) -> np.ndarray:
        return np.asarray(self.fields["Masses"], dtype=np.float64)

    @property
    def n(self) -> int:
        return self.pos.shape[0]

    def unit(self, name: str, default: float = 1.0) -> float:
        return float(self.header.get(name, default))

    @property
    def time_since_pericentre(self) -> float:
        return float(self.header.get("TimeSincePericentre", np.nan))


def load(snapshot, units: bool = False) -> Snapshot:
    """A :class:`Snapshot` from a path (a Snapshot is returned unchanged). With
    ``units=True`` every field is a unyt array in cgs (ParticleIDs stay integers). A
    Snapshot unpacks as ``header, fields = load(path)``."""
    if isinstance(snapshot, Snapshot):
        header, fields, path = snapshot.header, snapshot.fields, snapshot.path
        if not units:
            return snapshot
    else:
        header, fields = read_snapshot(snapshot)
        path = Path(snapshot)
    if units:
        fields = {name: (values if name == "ParticleIDs" else quantity((header, fields), name))
                  for name, values in fields.items()}
    return Snapshot(header, fields, path)


def snapshot_paths(output_dir) -> list[Path]:
    """The snap_NNNN.h5 files of an output directory, in order."""
    return sorted(Path(output_dir).glob("snap_[0-9][0-9][0-9][0-9].h5"))


def accreted_mass(snapshot) -> float:
    """Mass (code units) in accreted.h5 next to the snapshot, removed up to the snapshot's
    Time (0 if there is no such file)."""
    snap = load(snapshot)
    if snap.path is None:
        return 0.0
    acc = snap.path.parent / "accreted.h5"
    if not acc.exists():
        return 0.0
    with h5py.File(acc, "r") as f:
        if "Masses" not in f or f["Masses"].shape[0] == 0:
            return 0.0
        m = f["Masses"][()]
        t = f["Time"][()] if "Time" in f else np.zeros_like(m)
    t_snap = float(snap.header.get("Time", np.inf))
    return float(np.sum(m[t <= t_snap * (1 + 1e-12) + 1e-300]))


def initial_mass(snapshot) -> float:
    """Mass present in the snapshot plus the mass accreted before it (code units)."""
    snap = load(snapshot)
    return float(snap.mass.sum()) + accreted_mass(snap)
#: unit-column dimension -> (header attribute with its size in cgs, cgs base powers)
DIMENSIONS = {
    "length": ("UnitLength_in_cm", {"cm": 1}),
    "mass": ("UnitMass_in_g", {"g": 1}),
    "time": ("UnitTime_in_s", {"s": 1}),
    "velocity": ("UnitVelocity_in_cm_per_s", {"cm": 1, "s": -1}),
}


def unit_expression(units: str) -> str:
    """The engine table's unit text as a product of dimensions: 'code mass / code length^3'
    -> 'mass/length^3', 'code length (UnitLength_in_cm)' -> 'length', '' -> '1'."""
    import re
    text = re.sub(r"\([^)]*\)", "", units).replace("code ", "").replace(" ", "")
    return text or "1"


def field_unit(name: str, header: dict) -> tuple[float, str]:
    """(factor, cgs unit) of field ``name``: value_cgs = factor * value_code, e.g.
    Density -> (UnitMass_in_g / UnitLength_in_cm^3, "g*cm**-3").

    The unit is the FIELDS expression (e.g. ``mass/length^3``) with each dimension replaced
    by the header's ``Unit*`` value; ValueError if the header lacks one it needs."""
    if name not in FIELDS:
        raise ValueError(f"snapshot field {name!r}: unknown; allowed: {', '.join(FIELDS)}")
    expression = unit_expression(FIELDS[name]["units"])
    if expression == "1":
        return 1.0, "dimensionless"
    factor, powers = 1.0, {"g": 0, "cm": 0, "s": 0}
    numerator, _, denominator = expression.partition("/")
    for part, sign in ((numerator, 1), (denominator, -1)):
        for token in filter(None, part.split("*")):
            dim, _, power = token.partition("^")
            power = sign * int(power or 1)
            attr, base = DIMENSIONS[dim]
            if attr not in header:
                raise ValueError(f"snapshot header: no {attr}, so {name} has no physical unit")
            factor *= float(header[attr]) ** power
            for unit, p in base.items():
                powers[unit] += p * power
    unit = "*".join(u if p == 1 else f"{u}**{p}" for u, p in powers.items() if p)
    return factor, unit


def _header_and_fields(snapshot):
    if isinstance(snapshot, (str, os.PathLike)):
        return read_snapshot(snapshot)
    header, fields = snapshot
    return header, fields


def quantity(snapshot, field: str):
    """Field ``field`` of a snapshot (a path, or (header, fields)) as a unyt array in cgs."""
    import unyt
    header, fields = _header_and_fields(snapshot)
    if field not in fields:
        raise KeyError(f"snapshot has no field {field!r}; it has {', '.join(fields)}")
    factor, unit = field_unit(field, header)
    return unyt.unyt_array(np.asarray(fields[field], dtype=np.float64) * factor, unit).in_cgs()


#: snapshot field (component) -> sarracen column, in Phantom's names where it has them
SARRACEN_COLUMNS = {
    ("Coordinates", 0): "x", ("Coordinates", 1): "y", ("Coordinates", 2): "z",
    ("Velocities", 0): "vx", ("Velocities", 1): "vy", ("Velocities", 2): "vz",
    ("Masses", None): "m", ("SmoothingLength", None): "h", ("Density", None): "rho",
    ("InternalEnergy", None): "u", ("Potential", None): "poten",
    ("LorentzFactor", None): "lorentz", ("ParticleIDs", None): "iorig",
}

#: h = HFACT (m / rho)^(1/3): the engine's eta (fortran/kernel.f90), Phantom's hfact
HFACT = 1.2


def to_sarracen(path: str | os.PathLike):
    """A snapshot as a sarracen.SarracenDataFrame in the snapshot's code units.

    Columns: x, y, z, vx, vy, vz, m, h, rho, u, poten, lorentz, iorig (those present).
    ``sdf.units`` gives each column's unit (a unyt-readable string, e.g. "1.4767e+11*cm");
    ``sdf.params`` holds Phantom's ``udist``, ``umass``, ``utime`` (cgs), ``hfact`` = 1.2,
    ``time`` and the snapshot's header. Density is the engine's rest-frame density; h
    follows the SPH (coordinate-frame) density, as in the engine."""
    import pandas as pd
    import sarracen
    header, fields = read_snapshot(path)
    columns, units = {}, {}
    for (name, component), column in SARRACEN_COLUMNS.items():
        if name not in fields:
            continue
        values = fields[name] if component is None else fields[name][:, component]
        columns[column] = values
        if name == "ParticleIDs":
            units[column] = "dimensionless"
            continue
        try:
            factor, unit = field_unit(name, header)
            units[column] = f"{factor!r}*{unit}" if unit != "dimensionless" else unit
        except ValueError:
            units[column] = "code unit (no Unit* in the header)"
    params = {k: v for k, v in header.items() if np.ndim(v) == 0}
    params.update({"hfact": HFACT, "time": float(header.get("Time", 0.0))})
    for key, attr in (("udist", "UnitLength_in_cm"), ("umass", "UnitMass_in_g"),
                      ("utime", "UnitTime_in_s")):
        if attr in header:
            params[key] = float(header[attr])
    sdf = sarracen.SarracenDataFrame(pd.DataFrame(columns), params=params)
    sdf.units = pd.Series(units)
    return sdf


#: tdek's kernel reaches 2 h (M4 cubic spline); yt's GADGET frontend takes SmoothingLength
#: as the support radius (GADGET's convention), so yt must be given 2 h
KERNEL_SUPPORT_IN_H = 2.0


def yt_load(path: str | os.PathLike, bounding_box=None):
    """The snapshot as a yt dataset (GADGET-HDF5 frontend), as in the README: units from the
    header, and yt's smoothing length set to the kernel support 2 h.

    Without that override yt reads SmoothingLength as the support radius and its SPH
    projections come out twice as concentrated (measured: 13 % peak error on a star,
    tests/test_readers.py). ``bounding_box`` defaults to a cube holding every particle
    with a margin (a bounding box also turns yt's periodicity off)."""
    import yt
    header, fields = read_snapshot(path)
    if bounding_box is None:
        pos = fields["Coordinates"]
        reach = float(np.max(np.abs(pos))) + 2 * float(np.max(fields.get("SmoothingLength", 0.0)))
        half = max(1.1 * reach, 1.0)
        bounding_box = [[-half, half]] * 3
    ds = yt.load(os.fspath(path),
                 unit_base={"length": (header["UnitLength_in_cm"], "cm"),
                            "mass": (header["UnitMass_in_g"], "g"),
                            "velocity": (header["UnitVelocity_in_cm_per_s"], "cm/s")},
                 bounding_box=bounding_box)

    def support(field, data):
        return KERNEL_SUPPORT_IN_H * data["PartType0", "SmoothingLength"]

    ds.add_field(("PartType0", "smoothing_length"), function=support, sampling_type="particle",
                 units="code_length", force_override=True)
    return ds
