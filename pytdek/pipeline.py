"""`./tdek FILE.nml [--set group.key=value ...]`: everything a namelist asks for, in order.

geodesic, gas: the engine only.
relax: the placed star (pytdek.star, Lane-Emden + stretched close-packed lattice) unless
       &star ic_file names one, then the engine's relax scene.
tde:   the relaxed star from &star ic_file or from the relaxed-star cache (relaxing it once
       with the engine when the cache misses), then the engine's tde scene, then the
       analysis (summary.json and plots).

`python -m pytdek prepare-star FILE.nml [--set ...]` does only the star part of a tde run
(find or relax the cached star), so that a survey relaxes each of its stars once, first.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from .engine import EngineError, resolved_parameters, run_engine

#: the longest a cached star is relaxed (dynamical times); &relax (method and its stop) decides
#: when it is relaxed before that
CACHE_RELAX_DYNAMICAL_TIMES = 10.0
KERNEL_NAME = "cubic-spline"


def _say(text: str) -> None:
    print(f"tdek: {text}", flush=True)


def _set(key: str, value) -> list[str]:
    text = f"'{value}'" if isinstance(value, (str, Path)) else repr(value)
    return ["--set", f"{key}={text}"]


def placed_star_file(n_particles: int, gamma: float, directory: Path) -> Path:
    """A placed (unrelaxed) polytrope in the star's units, written as a snapshot."""
    from . import snapshot, star
    ic = star.polytrope_particles(n_particles, gamma=gamma, mass=1.0, radius=1.0)
    path = directory / f"placed_star_N{n_particles}_gamma{gamma:.6f}.h5"
    snapshot.write_snapshot(path, {"Scene": "placed", "Gamma": gamma}, star.snapshot_fields(ic))
    return path


def relaxed_star(params: dict) -> Path:
    """The relaxed star for a tde run: from the cache, or relaxed now and cached."""
    from . import snapshot, star_cache
    st = params["star"]
    key = cached_star_key(params)
    n, gamma = key["n_particles"], key["gamma"]
    rx = params["relax"]

    def build():
        with tempfile.TemporaryDirectory(prefix="tdek-relax-") as tmp:
            tmp = Path(tmp)
            placed = placed_star_file(n, gamma, tmp)
            t_dyn_s = _dynamical_time_s(float(st["mass_msun"]), float(st["radius_rsun"]))
            out = tmp / "relax"
            nml = tmp / "relax.nml"
            nml.write_text(
                f"&run scene = 'relax' output_dir = '{out}' t_unit = 's'\n"
                f"     t_end = {CACHE_RELAX_DYNAMICAL_TIMES * t_dyn_s} dt_output = {t_dyn_s}\n"
                f"     dt_checkpoint = {CACHE_RELAX_DYNAMICAL_TIMES * t_dyn_s} /\n"
                f"&star mass_msun = {st['mass_msun']} radius_rsun = {st['radius_rsun']} gamma = {gamma}\n"
                f"      n_particles = {n} ic_file = '{placed}' /\n"
                f"&relax method = '{rx['method']}' damping = {rx['damping']} ekin_stop = {rx['ekin_stop']}\n"
                f"       shift_stop = {rx['shift_stop']} /\n")
            _say(f"relaxing a star of {n} particles ({rx['method']}) for up to "
                 f"{CACHE_RELAX_DYNAMICAL_TIMES:g} dynamical times")
            run_engine([nml])
            return snapshot.read_snapshot(out / "relaxed_star.h5")

    path, _ = star_cache.get_or_build(build, **key, progress=lambda text: _say(text))
    return path


def cached_star_key(params: dict) -> dict:
    """The star-cache key (keyword arguments of pytdek.star_cache) of a tde run's star.
    The star is relaxed in its own units, so mass and radius are 1 whatever M* and R*."""
    st = params["star"]
    # the namelist's 1.6666667 and 5/3 are the same star: the key uses 6 significant digits
    return {"mass": 1.0, "radius": 1.0, "gamma": float(f"{float(st['gamma']):.6g}"),
            "n_particles": int(st["n_particles"]), "kernel": KERNEL_NAME,
            "relaxation": str(params["relax"]["method"]).strip()}


def _dynamical_time_s(mass_msun: float, radius_rsun: float) -> float:
    from .constants import G_CGS, MSUN_G, RSUN_CM
    return ((radius_rsun * RSUN_CM) ** 3 / (G_CGS * mass_msun * MSUN_G)) ** 0.5


def run(namelist: str, overrides: list[str] | None = None) -> int:
    extra = []
    for item in overrides or []:
        extra += ["--set", item]
    try:
        params = resolved_parameters(namelist, extra)
    except EngineError as err:
        print(err, file=sys.stderr)
        return err.status
    scene = params["run"]["scene"]
    st = params["star"]
    if scene == "relax" and not st["ic_file"]:
        cache = Path(tempfile.mkdtemp(prefix="tdek-placed-"))
        extra += _set("star.ic_file", placed_star_file(int(st["n_particles"]), float(st["gamma"]), cache))
    if scene == "tde" and not st["ic_file"]:
        try:
            extra += _set("star.ic_file", relaxed_star(params))
        except EngineError as err:
            print(f"tdek: error: relaxing the star failed: {err}", file=sys.stderr)
            return err.status
    # run_engine passes SIGTERM and SIGINT on to the engine, which checkpoints and stops
    status = run_engine([namelist, *extra], check=False).returncode
    if status != 0:
        return status
    if scene == "tde":
        from . import analysis_cli
        return analysis_cli.analyse(params["run"]["output_dir"])
    return 0


def prepare_star(namelist: str, overrides: list[str] | None = None) -> int:
    """Make sure the relaxed star a tde namelist needs is in the cache; print its path."""
    extra = []
    for item in overrides or []:
        extra += ["--set", item]
    try:
        params = resolved_parameters(namelist, extra)
    except EngineError as err:
        print(err, file=sys.stderr)
        return err.status
    if params["run"]["scene"] != "tde" or params["star"]["ic_file"]:
        _say("this run needs no cached star")
        return 0
    try:
        path = relaxed_star(params)
    except EngineError as err:
        print(f"tdek: error: relaxing the star failed: {err}", file=sys.stderr)
        return err.status
    print(path)
    return 0
