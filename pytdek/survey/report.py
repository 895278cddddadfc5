"""survey.csv and the survey's plots, from the run records or from the CSV alone.

CSV columns: one per varying key (``group.key``), then ``name``, ``status``,
``output_dir``, ``wall_s``, ``N`` (star.n_particles), ``updates`` (timing.json
``particle_updates``), ``attempts``, ``error``, ``coords`` and every numeric key of the run's
summary.json (in the order summary.json gives them).

Plots (``[survey] plots``, or chosen from what varies): ``delta_e`` Delta E / E_ref against
beta per spin with the beta^0 and beta^2 guides (paper Fig. 12); ``n_beta`` a piecewise
power-law fit Delta E = k beta^n_low below beta_b and ~ beta^n_high above, with its
uncertainties (scipy curve_fit; n_beta_fit.json) and the local slopes; ``mdot`` the Mdot
curves per spin, one panel per beta (Fig. 11; pytdek.analysis.fallback_rate of each run's
last snapshot); ``self_bound`` the self-bound fraction against spin (Figs 4, 5, 8).
"""

from __future__ import annotations

import csv
import json
import math
import warnings
from pathlib import Path

import numpy as np

from . import index

FIXED_COLUMNS = ("name", "status", "output_dir", "wall_s", "N", "updates", "attempts",
                 "error", "coords")
PLOT_FILES = {"delta_e": "delta_e_beta.png", "n_beta": "n_beta.png", "mdot": "mdot.png",
              "self_bound": "self_bound_spin.png"}
FIT_FILE = "n_beta_fit.json"
#: the fit of n(beta) leaves out partial disruptions (paper Sec. 5.2: n drops sharply below 1)
FIT_BETA_MIN = 1.0
#: with fewer points the break is fixed at the paper's beta ~ 4 (Fig. 12) instead of fitted
FREE_BREAK_MIN_POINTS = 6
PAPER_BREAK_BETA = 4.0
#: the paper's colours: Newtonian black, a* = 0 red, |a*| = 0.5 green, |a*| = 0.99 blue
SPIN_COLOURS = {0.0: "tab:red", 0.5: "tab:green", 0.99: "tab:blue"}
SPIN_MATCH = 0.02


# ---------------------------------------------------------------- the CSV

def _timing_updates(run_dir: Path):
    try:
        return json.loads((Path(run_dir) / index.TIMING_FILE).read_text()).get("particle_updates")
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def _summary(run_dir: Path) -> dict:
    try:
        return json.loads((Path(run_dir) / index.SUMMARY_FILE).read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return {}


def _numeric(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _value_of(record: dict, key: str):
    """A varying key's value for one run: its own, else the engine's resolved value (a
    grid run shows the base's coords in a column that only a [[run]] row varies)."""
    if key in record.get("values", {}):
        return record["values"][key]
    group, name = key.split(".")
    return ((record.get("params") or {}).get(group) or {}).get(name, "")


def csv_rows(varying_keys: list, records: list) -> tuple[list, list]:
    """(columns, rows) of survey.csv from the runs' records, in survey order."""
    rows, summary_keys = [], []
    for rec in records:
        params = rec.get("params") or {}
        row = {key: _value_of(rec, key) for key in varying_keys}
        row.update(name=rec["name"], status=rec["status"], output_dir=rec.get("output_dir", ""),
                   wall_s=round(rec["wall_s"], 3) if rec.get("wall_s") else "",
                   N=params.get("star", {}).get("n_particles", ""),
                   attempts=rec.get("attempts", 0),
                   error=rec.get("error") or "" if rec["status"] != "completed" else "")
        if rec["status"] == "completed":
            summary = _summary(rec["output_dir"])
            updates = _timing_updates(rec["output_dir"])
            row["updates"] = "" if updates is None else updates
            row["coords"] = summary.get("coords", params.get("blackhole", {}).get("coords", ""))
            for key, value in summary.items():
                if _numeric(value) or (value is None and key in summary_keys):
                    if key not in summary_keys:
                        summary_keys.append(key)
                    row[key] = "" if value is None else value
        rows.append(row)
    columns = list(varying_keys) + list(FIXED_COLUMNS) + [k for k in summary_keys
                                                          if k not in varying_keys]
    return columns, rows


def write_csv(path: Path, columns: list, rows: list) -> Path:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=columns, restval="", extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    tmp.replace(path)
    return path


def read_csv(path: Path) -> list[dict]:
    """survey.csv as dicts; numbers as floats, empty cells as None."""
    rows = []
    with open(path, newline="") as f:
        for raw in csv.DictReader(f):
            row = {}
            for key, text in raw.items():
                if text == "":
                    row[key] = None
                    continue
                try:
                    row[key] = float(text)
                except ValueError:
                    row[key] = text
            rows.append(row)
    return rows


# ---------------------------------------------------------------- series and styles

def _completed(rows):
    return [r for r in rows if r.get("status") == "completed"
            and r.get("delta_E_over_E_ref") is not None]


def series_key(row, several_coords: bool) -> tuple:
    coords = str(row.get("coords"))
    if coords == "newtonian":
        return ("newtonian", 0.0)
    return (coords if several_coords else "kerr", round(float(row.get("spin") or 0.0), 4))


def series_label(key) -> str:
    coords, spin = key
    if coords == "newtonian":
        return "Newtonian"
    return f"{'' if coords == 'kerr' else coords + ', '}a* = {spin:+.2f}"


def series_style(key) -> dict:
    coords, spin = key
    if coords == "newtonian":
        return {"color": "black", "linestyle": "-"}
    colour = next((c for s, c in SPIN_COLOURS.items() if abs(abs(spin) - s) < SPIN_MATCH), None)
    if colour is None:
        colour = f"C{int(abs(spin) * 10) % 10}"
    return {"color": colour, "linestyle": "-" if spin == 0 else ("--" if spin > 0 else ":")}


def group_series(rows) -> dict:
    several = len({str(r.get("coords")) for r in rows if r.get("coords") != "newtonian"}) > 1
    groups: dict = {}
    for row in rows:
        groups.setdefault(series_key(row, several), []).append(row)
    return dict(sorted(groups.items(), key=lambda kv: (kv[0][0] != "newtonian", kv[0])))


def default_plots(rows) -> list:
    done = _completed(rows)
    plots = []
    if len({r.get("beta") for r in done}) >= 2:
        plots += ["delta_e", "n_beta"]
    if done:
        plots.append("mdot")
    if len({(r.get("coords"), r.get("spin")) for r in done}) >= 2:
        plots.append("self_bound")
    return plots


# ---------------------------------------------------------------- n(beta)

def _piecewise(x, ln_k, n_low, n_high, x_break):
    """ln Delta E against ln beta: slope n_low up to x_break, n_high beyond, continuous."""
    return ln_k + n_low * np.minimum(x, x_break) + n_high * np.maximum(x - x_break, 0.0)


def fit_n_beta(beta, delta_e, beta_min: float = FIT_BETA_MIN) -> dict | None:
    """Piecewise power-law fit of Delta E / E_ref (beta) for beta >= beta_min:
    k beta^n_low below beta_break, k beta_break^n_low (beta / beta_break)^n_high above.
    Errors are curve_fit's standard errors (None with no degree of freedom left)."""
    from scipy.optimize import OptimizeWarning, curve_fit
    beta, delta_e = np.asarray(beta, float), np.asarray(delta_e, float)
    ok = (beta >= beta_min) & np.isfinite(delta_e) & (delta_e > 0)
    x, y = np.log(beta[ok]), np.log(delta_e[ok])
    order = np.argsort(x)
    x, y = x[order], y[order]
    if x.size < 3:
        return None
    free = x.size >= FREE_BREAK_MIN_POINTS
    x_break = math.log(PAPER_BREAK_BETA)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OptimizeWarning)
        if free:
            p0 = [y[0], 0.0, 2.0, min(max(x_break, x[1]), x[-2])]
            bounds = ([-np.inf, -np.inf, -np.inf, x[1]], [np.inf, np.inf, np.inf, x[-2]])
            popt, pcov = curve_fit(_piecewise, x, y, p0=p0, bounds=bounds)
            n_params = 4
        elif x[-1] > x_break and np.any(x <= x_break):
            popt, pcov = curve_fit(lambda xx, a, b, c: _piecewise(xx, a, b, c, x_break),
                                   x, y, p0=[y[0], 0.0, 2.0])
            popt, pcov = np.append(popt, x_break), np.pad(pcov, (0, 1))
            n_params = 3
        else:  # every point on one side of the break: one power law
            popt, pcov = curve_fit(lambda xx, a, b: a + b * xx, x, y, p0=[y[0], 1.0])
            popt = np.array([popt[0], popt[1], np.nan, np.nan])
            pcov = np.pad(pcov, (0, 2))
            n_params = 2
    dof = x.size - n_params
    err = np.sqrt(np.abs(np.diag(pcov))) if dof > 0 and np.all(np.isfinite(pcov)) else None

    def pick(i, transform=lambda v: v):
        if not np.isfinite(popt[i]):
            return None, None
        value = transform(popt[i])
        if err is None or (not free and i == 3):
            return float(value), None
        # k and beta_break: propagate the error of their logarithm
        sigma = float(err[i] * value) if i in (0, 3) else float(err[i])
        return float(value), sigma

    k, k_err = pick(0, math.exp)
    n_low, n_low_err = pick(1)
    n_high, n_high_err = pick(2)
    b, b_err = pick(3, math.exp)
    residual = y - _piecewise(x, *np.nan_to_num(popt))
    return {"k": k, "k_err": k_err, "n_low": n_low, "n_low_err": n_low_err,
            "n_high": n_high, "n_high_err": n_high_err, "beta_break": b,
            "beta_break_err": b_err, "beta_break_fitted": bool(free),
            "beta_min": beta_min, "n_points": int(x.size), "dof": int(dof),
            "rms_log_residual": float(np.sqrt(np.mean(residual ** 2)))}


def local_slopes(beta, delta_e):
    """n between neighbouring points: d ln Delta E / d ln beta at their geometric mean."""
    order = np.argsort(beta)
    b, d = np.asarray(beta, float)[order], np.asarray(delta_e, float)[order]
    n = np.diff(np.log(d)) / np.diff(np.log(b))
    return np.sqrt(b[1:] * b[:-1]), n


# ---------------------------------------------------------------- plots

def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


LABELLED_MANTISSAS = (1, 2, 3, 4, 5, 7)  # minor ticks labelled on a log beta axis (not 6, 8, 9: crowded)


def _plain_beta_ticks(ax) -> None:
    """beta on a log axis labelled 0.5, 0.7, 1, 2, 3 ... rather than 10^0, 2 x 10^0."""
    from matplotlib.ticker import FuncFormatter

    def label(v, _pos):
        mantissa = v / 10.0 ** math.floor(math.log10(v) + 1e-9) if v > 0 else 0.0
        return f"{v:g}" if any(abs(mantissa - m) < 1e-6 for m in LABELLED_MANTISSAS) else ""
    plain = FuncFormatter(label)
    ax.xaxis.set_major_formatter(plain)
    ax.xaxis.set_minor_formatter(plain)


def plot_delta_e(rows, path: Path, title: str = "") -> Path | None:
    done = _completed(rows)
    if len({r["beta"] for r in done}) < 2:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    for key, group in group_series(done).items():
        group = sorted(group, key=lambda r: r["beta"])
        ax.plot([r["beta"] for r in group], [r["delta_E_over_E_ref"] for r in group],
                marker="o", label=series_label(key), **series_style(key))
    betas = np.array(sorted({r["beta"] for r in done}))
    near_one = min(done, key=lambda r: abs(math.log(r["beta"])))
    k = near_one["delta_E_over_E_ref"]  # both guides go through the point nearest beta = 1
    grid = np.geomspace(betas.min(), betas.max(), 50)
    ax.plot(grid, k * np.ones_like(grid), "k:", lw=1, label=r"$\propto\beta^0$")
    ax.plot(grid, k * (grid / near_one["beta"]) ** 2, "k--", lw=1, label=r"$\propto\beta^2$")
    ax.set_xscale("log")
    ax.set_yscale("log")
    _plain_beta_ticks(ax)
    ax.set_xlabel(r"$\beta$")
    ax.set_ylabel(r"$\Delta\mathcal{E}/\mathcal{E}_{\rm ref}$")
    ax.set_title(title or r"energy spread against $\beta$")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_n_beta(rows, path: Path, fit_path: Path, title: str = "") -> Path | None:
    done = _completed(rows)
    fits = {}
    series = group_series(done)
    for key, group in series.items():
        fit = fit_n_beta([r["beta"] for r in group], [r["delta_E_over_E_ref"] for r in group])
        if fit:
            fits[series_label(key)] = fit
    index.write_json(fit_path, fits)
    if not fits:
        return None
    plt = _pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 7.0), sharex=True)
    for key, group in series.items():
        label = series_label(key)
        if label not in fits:
            continue
        style = series_style(key)
        b = np.array([r["beta"] for r in group])
        d = np.array([r["delta_E_over_E_ref"] for r in group])
        top.plot(b, d, "o", color=style["color"])
        fit = fits[label]
        grid = np.geomspace(max(FIT_BETA_MIN, b.min()), b.max(), 100)
        p = [math.log(fit["k"]), fit["n_low"], fit["n_high"] or 0.0,
             math.log(fit["beta_break"]) if fit["beta_break"] else 1e9]
        top.plot(grid, np.exp(_piecewise(np.log(grid), *p)), label=_fit_label(label, fit), **style)
        bc, n = local_slopes(b, d)
        bottom.plot(bc, n, "o", color=style["color"])
        bb = fit["beta_break"] or b.max()
        bottom.plot([grid[0], bb], [fit["n_low"]] * 2, **style)
        if fit["n_high"] is not None:
            bottom.plot([bb, grid[-1]], [fit["n_high"]] * 2, **style)
    for n_ref, ls in ((0, ":"), (2, "--")):
        bottom.axhline(n_ref, color="k", lw=0.8, ls=ls)
    top.set_xscale("log")
    top.set_yscale("log")
    _plain_beta_ticks(bottom)
    top.set_ylabel(r"$\Delta\mathcal{E}/\mathcal{E}_{\rm ref}$")
    top.legend(fontsize=7)
    top.set_title(title or r"piecewise power law $\Delta\mathcal{E}\propto\beta^n$")
    bottom.set_xlabel(r"$\beta$")
    bottom.set_ylabel(r"$n$ (points: between neighbours; lines: fit)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _fit_label(label, fit) -> str:
    def pm(v, e):
        return "?" if v is None else (f"{v:.2f}" if e is None else f"{v:.2f}±{e:.2f}")
    text = f"{label}: n = {pm(fit['n_low'], fit['n_low_err'])}"
    if fit["n_high"] is not None:
        text += (f" | {pm(fit['n_high'], fit['n_high_err'])} beyond "
                 f"β = {pm(fit['beta_break'], fit['beta_break_err'])}")
    return text


def plot_mdot(rows, path: Path, title: str = "") -> Path | None:
    from .. import analysis
    done = _completed(rows)
    if not done:
        return None
    betas = sorted({r["beta"] for r in done})
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(betas), figsize=(5.0 * len(betas), 4.2), squeeze=False)
    drawn = False
    for ax, beta in zip(axes[0], betas):
        for key, group in group_series([r for r in done if r["beta"] == beta]).items():
            for row in group:
                snaps = analysis.snapshot_paths(row["output_dir"])
                if not snaps:
                    continue
                t, mdot = analysis.fallback_rate(snaps[-1])
                keep = (t > 0) & (mdot > 0)
                if keep.any():
                    ax.plot(t[keep], mdot[keep], label=series_label(key), **series_style(key))
                    drawn = True
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("t since pericentre [d]")
        ax.set_title(f"β = {beta:g}")
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel(r"$\dot M$ [M$_\odot$/yr]")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path if drawn else None


def plot_self_bound(rows, path: Path, title: str = "") -> Path | None:
    done = [r for r in rows if r.get("status") == "completed"
            and r.get("self_bound_fraction") is not None]
    if not done:
        return None
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    betas = sorted({r["beta"] for r in done})
    for i, beta in enumerate(betas):
        at = [r for r in done if r["beta"] == beta]
        suffix = f", β = {beta:g}" if len(betas) > 1 else ""
        for coords in sorted({str(r["coords"]) for r in at}):
            pts = sorted((r for r in at if str(r["coords"]) == coords), key=lambda r: r["spin"])
            if coords == "newtonian":
                for r in pts:
                    ax.axhline(r["self_bound_fraction"], color=f"C{i}", ls="--", lw=1,
                               label=f"Newtonian{suffix}")
                continue
            ax.plot([r["spin"] for r in pts], [r["self_bound_fraction"] for r in pts],
                    marker="o", color=f"C{i}", ls="-" if coords == "KS" else ":",
                    label=f"{coords}{suffix}")
    ax.set_xlabel("a*  (> 0 prograde, < 0 retrograde)")
    ax.set_ylabel("self-bound fraction")
    ax.set_ylim(-0.03, 1.03)
    ax.set_title(title or "self-bound fraction against spin")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def draw(output_dir: Path, rows: list, plots: list | None = None, title: str = "") -> dict:
    """Draw the requested plots (default: by what varies) into output_dir; {name: path}."""
    output_dir = Path(output_dir)
    plots = default_plots(rows) if plots is None else plots
    made = {}
    for name in plots:
        path = output_dir / PLOT_FILES[name]
        if name == "delta_e":
            result = plot_delta_e(rows, path, title)
        elif name == "n_beta":
            result = plot_n_beta(rows, path, output_dir / FIT_FILE, title)
        elif name == "mdot":
            result = plot_mdot(rows, path, title)
        else:
            result = plot_self_bound(rows, path, title)
        if result is not None:
            made[name] = result
    return made
