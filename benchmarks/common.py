"""Shared helpers for the benchmarks: stars, engine runs, timing records."""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import numpy as np

from pytdek import snapshot, star
from pytdek.engine import engine_path


def placed_star(path: Path, n: int, gamma: float = 5.0 / 3.0) -> Path:
    """A placed (unrelaxed) polytrope in the star's units."""
    ic = star.polytrope_particles(n, gamma=gamma, seed=11)
    snapshot.write_snapshot(path, {"Scene": "placed"}, star.snapshot_fields(ic))
    return path


def cached_relaxed_star(n: int) -> Path:
    """The relaxed star of the pipeline's cache (relaxing it once if needed)."""
    import tempfile
    from pytdek import engine, pipeline
    # the engine's default relaxation (&relax defaults), as a tde run uses
    with tempfile.TemporaryDirectory() as tmp:
        nml = Path(tmp) / "defaults.nml"
        nml.write_text("&run scene = 'tde' /\n")
        relax = engine.resolved_parameters(nml)["relax"]
    params = {"star": {"n_particles": n, "gamma": 5.0 / 3.0, "mass_msun": 1.0, "radius_rsun": 1.0},
              "relax": relax}
    return pipeline.relaxed_star(params)


def run(nml_text: str, workdir: Path, name: str = "run.nml", check: bool = True) -> tuple[float, subprocess.CompletedProcess]:
    workdir.mkdir(parents=True, exist_ok=True)
    nml = workdir / name
    nml.write_text(nml_text)
    t0 = time.perf_counter()
    result = subprocess.run([str(engine_path()), str(nml)], capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if check and result.returncode != 0:
        raise RuntimeError(f"engine failed ({result.returncode}): {result.stderr}")
    return wall, result


def timing(out: Path) -> dict:
    return json.loads((Path(out) / "timing.json").read_text())


def tde_namelist(out, star_file, coords, spin, beta, t_end, t_unit="day", dt_output=0.25, n=None,
                 extra="", r0_rt=5.0, theta_a=90.0, theta0=90.0, star_mass=1.0, star_radius=1.0,
                 rows_per_output=1):
    return (f"&run scene = 'tde' output_dir = '{out}' t_end = {t_end} t_unit = '{t_unit}'\n"
            f"     dt_output = {dt_output} dt_checkpoint = 100.0 overwrite = .true. "
            f"rows_per_output = {rows_per_output} /\n"
            f"&blackhole mass_msun = 1.0e6 spin = {spin} coords = '{coords}' /\n"
            f"&star mass_msun = {star_mass} radius_rsun = {star_radius} ic_file = '{star_file}' /\n"
            f"&orbit beta = {beta} r0_rt = {r0_rt} theta_a_deg = {theta_a} theta0_deg = {theta0} /\n"
            + extra)


def last_snapshot(out: Path) -> Path:
    return sorted(Path(out).glob("snap_[0-9]*.h5"))[-1]


def markdown_table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        lines.append("| " + " | ".join(str(c) for c in row) + " |")
    return "\n".join(lines)
