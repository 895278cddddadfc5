"""`python -m pytdek analyse OUTPUT_DIR` and `python -m pytdek compare DIR... --out FILE.png`.

analyse: the self-bound fraction of every snapshot (progress line on stderr), and for the
last snapshot the energy spread, the fallback rate and the constants-of-motion histograms;
writes OUTPUT_DIR/summary.json and the plots render.png, trajectory.png, mdot.png,
histograms.png (listed in summary.json under "plots"); prints the summary and the plot paths.
compare: Mdot curves and Delta E / E_ref of several analysed (or not yet analysed) runs in
one figure.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from . import analysis, plots

PLOTS = {"render": "render.png", "trajectory": "trajectory.png", "mdot": "mdot.png",
         "histograms": "histograms.png"}


def _progress(i, n, t0, what):
    width = 30
    done = int(width * i / max(n, 1))
    elapsed = time.time() - t0
    eta = elapsed / i * (n - i) if i else 0.0
    sys.stderr.write(f"\r{what} [{'#' * done}{'.' * (width - done)}] {i}/{n}  "
                     f"{elapsed:6.1f} s elapsed, ~{eta:5.1f} s left")
    if i == n:
        sys.stderr.write("\n")
    sys.stderr.flush()


def _label(header):
    coords = header["Coords"].decode() if isinstance(header["Coords"], bytes) else str(header["Coords"])
    if coords == "newtonian":
        return f"Newtonian, β = {float(header.get('Beta', np.nan)):.2f}"
    return f"{coords}, a* = {float(header.get('Spin', 0.0)):+.2f}, β = {float(header.get('Beta', np.nan)):.2f}"


def summarise(output_dir, make_plots=True, progress=True) -> dict:
    """Compute the summary of a tde output directory (and draw the plots); returns the dict."""
    out = Path(output_dir)
    snaps = analysis.snapshot_paths(out)
    if not snaps:
        raise FileNotFoundError(f"{out}: no snapshots (snap_NNNN.h5)")
    t0 = time.time()
    series = []
    for i, path in enumerate(snaps, 1):
        snap = analysis.load(path)
        sb = analysis.self_bound(snap)
        series.append({"snapshot": path.name,
                       "t_days_since_pericentre": snap.time_since_pericentre
                       * snap.unit("UnitTime_in_s") / analysis.DAY_S,
                       "self_bound_fraction": sb.fraction, "converged": sb.converged})
        if progress:
            _progress(i, len(snaps), t0, "analyse: self-bound fraction per snapshot")
    last = analysis.load(snaps[-1])
    hdr = last.header
    m0 = analysis.initial_mass(last)
    eps, _, _ = analysis.specific_constants(last)
    width, e_lo, e_hi = analysis._spread(eps, 0.98)
    e_ref = analysis.energy_reference(last)
    fb = analysis.fallback(last)
    ip = int(np.argmax(fb.mdot_msun_per_yr)) if fb.mdot_msun_per_yr.size else None
    mass_unit_msun = last.unit("UnitMass_in_g") / analysis.MSUN_G
    summary = {
        "output_dir": str(out),
        "snapshot": snaps[-1].name,
        "run": _label(hdr),
        "coords": last.coords,
        "spin": last.spin,
        "beta": float(hdr.get("Beta", np.nan)),
        "black_hole_mass_msun": float(hdr["BlackHoleMass_Msun"]),
        "star_mass_msun": float(hdr["StarMass_Msun"]),
        "star_radius_rsun": float(hdr["StarRadius_Rsun"]),
        "n_particles": last.n,
        "t_days_since_pericentre": series[-1]["t_days_since_pericentre"],
        "self_bound_fraction": series[-1]["self_bound_fraction"],
        "self_bound_converged": bool(series[-1]["converged"]),
        "accreted_fraction": analysis.accreted_mass(last) / m0,
        "delta_E_over_E_ref": float(width / e_ref),
        "E_ref_c2": e_ref,
        "energy_98pct_interval_over_E_ref": [float(e_lo / e_ref), float(e_hi / e_ref)],
        "bound_to_hole_fraction": float(fb.bound_mass_msun / (m0 * mass_unit_msun)),
        "plunging_fraction": float(fb.plunging_mass_msun / (m0 * mass_unit_msun)),
        "mdot_peak_msun_per_yr": float(fb.mdot_msun_per_yr[ip]) if ip is not None else 0.0,
        "t_peak_days": float(fb.t_days[ip]) if ip is not None else None,
        "t_first_return_days": float(fb.return_days.min()) if fb.return_days.size else None,
        "self_bound_series": series,
        "definitions": "docs/decisions/analysis-definitions.md",
    }
    if make_plots:
        title = f"{summary['run']}, {summary['t_days_since_pericentre']:.2f} d after pericentre"
        paths = {}
        paths["render"] = plots.plot_render(last, out / PLOTS["render"])
        try:
            traj = analysis.trajectories(out)
            paths["trajectory"] = plots.plot_trajectory(traj, out / PLOTS["trajectory"],
                                                        last.unit("UnitLength_in_cm"),
                                                        title=summary["run"])
            summary["cm_deviation_max_rg"] = float(np.max(traj["deviation_cm"]))
            summary["core_deviation_max_rg"] = float(np.max(traj["deviation_core"]))
        except FileNotFoundError as err:
            print(f"analyse: no trajectory plot ({err})", file=sys.stderr)
        paths["mdot"] = plots.plot_mdot(fb, out / PLOTS["mdot"], title=title)
        paths["histograms"] = plots.plot_histograms(analysis.constants_histograms(last, bins=60),
                                                    out / PLOTS["histograms"], delta=(e_lo, e_hi),
                                                    title=title)
        summary["plots"] = {k: str(v) for k, v in paths.items()}
        # the trace in summary.json for compare()
        summary["mdot_curve"] = {"t_days": fb.t_days.tolist(),
                                 "mdot_msun_per_yr": fb.mdot_msun_per_yr.tolist()}
    return summary


def analyse(output_dir) -> int:
    """Write output_dir/summary.json and the plots; print the summary. Exit status."""
    try:
        summary = summarise(output_dir)
    except (FileNotFoundError, KeyError, ValueError) as err:
        print(f"tdek analyse: error: {err}", file=sys.stderr)
        return 2
    path = Path(output_dir) / "summary.json"
    path.write_text(json.dumps(summary, indent=2) + "\n")
    print(f"summary of {output_dir} ({summary['run']}, {summary['n_particles']} particles, "
          f"{summary['t_days_since_pericentre']:.2f} d after pericentre):")
    print(f"  self-bound fraction       {summary['self_bound_fraction']:.4f}")
    print(f"  accreted fraction         {summary['accreted_fraction']:.4g}")
    print(f"  bound to the hole         {summary['bound_to_hole_fraction']:.4f} of the star")
    print(f"  Delta E / E_ref (98 %)    {summary['delta_E_over_E_ref']:.3f}   (paper, beta = 1: k ~ 2.1)")
    if summary["t_peak_days"] is not None:
        print(f"  peak fallback rate        {summary['mdot_peak_msun_per_yr']:.3g} Msun/yr "
              f"at {summary['t_peak_days']:.3g} d after pericentre")
    print(f"  summary                   {path}")
    for name, p in summary.get("plots", {}).items():
        print(f"  plot {name:<20} {p}")
    return 0


def compare(output_dirs, out_png) -> int:
    """One figure overlaying the Mdot curves and Delta E / E_ref of several runs."""
    runs = []
    for d in output_dirs:
        d = Path(d)
        try:
            s = json.loads((d / "summary.json").read_text()) if (d / "summary.json").exists() else None
            if s is None or "mdot_curve" not in s:
                s = summarise(d, make_plots=False, progress=False)
                last = analysis.load(analysis.snapshot_paths(d)[-1])
                fb = analysis.fallback(last)
                t, mdot = fb.t_days, fb.mdot_msun_per_yr
            else:
                t = np.asarray(s["mdot_curve"]["t_days"])
                mdot = np.asarray(s["mdot_curve"]["mdot_msun_per_yr"])
        except (FileNotFoundError, KeyError, ValueError) as err:
            print(f"tdek compare: error: {d}: {err}", file=sys.stderr)
            return 2
        runs.append({"label": s["run"], "t_days": t, "mdot": mdot,
                     "delta_E_over_E_ref": s["delta_E_over_E_ref"]})
        peak = ("no returning mass" if s["t_peak_days"] is None else
                f"{s['mdot_peak_msun_per_yr']:.3g} Msun/yr at {s['t_peak_days']:.1f} d")
        print(f"  {s['run']:<36} Delta E/E_ref = {s['delta_E_over_E_ref']:.3f}, peak Mdot = {peak}")
    plots.plot_compare(runs, out_png)
    print(f"  comparison plot {out_png}")
    return 0
