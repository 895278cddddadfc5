"""A cache of relaxed stars, so that a survey of many disruptions relaxes each star once.

A relaxed star is a snapshot file (layout of :mod:`pytdek.snapshot`) keyed by
(M*, R*, gamma, N, kernel name, code version, relaxation method). The key is the SHA-256
of a canonical JSON record of those seven values (floats by ``repr``, which round-trips exactly); the
file is ``<cache dir>/star_<key[:20]>.h5`` and its header repeats the record, which
:func:`lookup` checks, so a hash collision or a foreign file is a miss, never a wrong star.

Cache directory: ``$TDEK_STAR_CACHE`` if set, else ``~/.cache/tdek/stars``; every function
also takes ``cache_dir`` explicitly. Files are written atomically (temporary file and
rename). :func:`get_or_build` holds an exclusive ``fcntl.flock`` on ``star_<key[:20]>.lock``
while it builds, so concurrent runs (threads, processes, Dask workers on a shared file
system) that need the same star wait for the one relaxing it and then read its file:
a star is never built twice. The lock goes with the process that holds it, so a killed
build leaves no stale lock.

Mass and radius are recorded as given (the caller's units, e.g. M_sun and R_sun); a
relaxed star stored in its own units G = M* = R* = 1 differs between (M*, R*) only
through these header values.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
from importlib import metadata
from pathlib import Path
from typing import Callable

import h5py

from .snapshot import read_snapshot, write_snapshot

__all__ = ["ENV_VAR", "default_cache_dir", "code_version", "star_key", "cache_path",
           "lookup", "store", "get_or_build"]

ENV_VAR = "TDEK_STAR_CACHE"
_KEY_CHARS = 20  # 80 bits of the hash in the file name
_RECORD_ATTR = "StarCacheRecord"
_LOCK_SUFFIX = ".lock"


def default_cache_dir() -> Path:
    """``$TDEK_STAR_CACHE``, or ``~/.cache/tdek/stars``."""
    env = os.environ.get(ENV_VAR)
    return Path(env).expanduser() if env else Path.home() / ".cache" / "tdek" / "stars"


def code_version() -> str:
    """The installed pytdek version (the default code-version part of the key)."""
    try:
        return metadata.version("pytdek")
    except metadata.PackageNotFoundError:
        return "unknown"


#: the engine's default relaxation method (&relax method), the one the pipeline uses
DEFAULT_RELAXATION = "shift"


def _record(mass, radius, gamma, n_particles, kernel, version, relaxation=DEFAULT_RELAXATION) -> str:
    rec = {
        "mass": repr(float(mass)),
        "radius": repr(float(radius)),
        "gamma": repr(float(gamma)),
        "n_particles": int(n_particles),
        "kernel": str(kernel),
        "version": code_version() if version is None else str(version),
        "relaxation": str(relaxation),
    }
    if not (float(mass) > 0 and float(radius) > 0 and float(gamma) > 1 and int(n_particles) > 0):
        raise ValueError(f"star cache key: need mass > 0, radius > 0, gamma > 1, "
                         f"n_particles > 0; got {rec}")
    return json.dumps(rec, sort_keys=True, separators=(",", ":"))


def star_key(mass: float, radius: float, gamma: float, n_particles: int, kernel: str,
             version: str | None = None, relaxation: str = DEFAULT_RELAXATION) -> str:
    """SHA-256 (hex) of the canonical record of the seven key values."""
    return hashlib.sha256(_record(mass, radius, gamma, n_particles, kernel, version, relaxation)
                          .encode()).hexdigest()


def cache_path(mass: float, radius: float, gamma: float, n_particles: int, kernel: str,
               version: str | None = None, cache_dir: str | os.PathLike | None = None,
               relaxation: str = DEFAULT_RELAXATION) -> Path:
    """Where the relaxed star of this key lives (whether or not it exists yet)."""
    root = default_cache_dir() if cache_dir is None else Path(cache_dir)
    key = star_key(mass, radius, gamma, n_particles, kernel, version, relaxation)
    return root / f"star_{key[:_KEY_CHARS]}.h5"


def lookup(mass: float, radius: float, gamma: float, n_particles: int, kernel: str,
           version: str | None = None, cache_dir: str | os.PathLike | None = None,
           relaxation: str = DEFAULT_RELAXATION) -> Path | None:
    """The cached file of this key, or None if absent, unreadable or of another record."""
    path = cache_path(mass, radius, gamma, n_particles, kernel, version, cache_dir, relaxation)
    if not path.is_file():
        return None
    try:
        with h5py.File(path, "r") as f:
            stored = f["Header"].attrs.get(_RECORD_ATTR)
            n_rows = f["PartType0/Coordinates"].shape[0]
    except (OSError, KeyError):
        return None
    if isinstance(stored, bytes):
        stored = stored.decode()
    if stored != _record(mass, radius, gamma, n_particles, kernel, version, relaxation):
        return None
    if n_rows != int(n_particles):
        return None
    return path


def store(header: dict, fields: dict, mass: float, radius: float, gamma: float,
          n_particles: int, kernel: str, version: str | None = None,
          cache_dir: str | os.PathLike | None = None, relaxation: str = DEFAULT_RELAXATION) -> Path:
    """Write a relaxed star (snapshot header and fields) under its key; returns the path."""
    rec = _record(mass, radius, gamma, n_particles, kernel, version, relaxation)
    path = cache_path(mass, radius, gamma, n_particles, kernel, version, cache_dir, relaxation)
    info = json.loads(rec)
    hdr = dict(header)
    hdr.update({_RECORD_ATTR: rec, "StarMass": float(mass), "StarRadius": float(radius),
                "Gamma": float(gamma), "Kernel": info["kernel"],
                "CodeVersion": info["version"]})
    return write_snapshot(path, hdr, fields)


def get_or_build(builder: Callable[[], tuple[dict, dict]], mass: float, radius: float,
                 gamma: float, n_particles: int, kernel: str, version: str | None = None,
                 cache_dir: str | os.PathLike | None = None,
                 progress: Callable[[str], None] | None = print,
                 relaxation: str = DEFAULT_RELAXATION) -> tuple[Path, bool]:
    """Return (path, served_from_cache). On a miss ``builder()`` must return the relaxed
    star as (header, fields); it is stored and its path returned. The build runs under the
    entry's file lock: another caller of the same key waits, then is served the file."""
    found = lookup(mass, radius, gamma, n_particles, kernel, version, cache_dir, relaxation)
    if found is not None:
        if progress:
            progress(f"star cache: hit {found}")
        return found, True
    path = cache_path(mass, radius, gamma, n_particles, kernel, version, cache_dir, relaxation)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_suffix(_LOCK_SUFFIX), "a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            if progress:
                progress(f"star cache: waiting for another process building {path.name}")
            fcntl.flock(lock, fcntl.LOCK_EX)
        found = lookup(mass, radius, gamma, n_particles, kernel, version, cache_dir, relaxation)
        if found is not None:  # built by the process we waited for
            if progress:
                progress(f"star cache: hit {found}")
            return found, True
        if progress:
            progress(f"star cache: miss; building star M={mass} R={radius} gamma={gamma} "
                     f"N={n_particles} kernel={kernel} relaxation={relaxation}")
        header, fields = builder()
        path = store(header, fields, mass, radius, gamma, n_particles, kernel, version, cache_dir,
                     relaxation)
        if progress:
            progress(f"star cache: stored {path}")
        return path, False


def load(path: str | os.PathLike) -> tuple[dict, dict]:
    """Read a cached star (same as :func:`pytdek.snapshot.read_snapshot`)."""
    return read_snapshot(path)
