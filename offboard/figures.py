"""Figures of flight logs (PNG), as the paper's Figs. 10-16: the 3D trajectory against the
reference, x, y, z and roll, pitch, yaw against time with their references, and the
tracking error against time. Several logs are overlaid for a comparison.

matplotlib is imported here only (the Agg backend: no display needed), so the flight code
does not depend on it.
"""
from pathlib import Path

import numpy as np

AXES = (("x", "m"), ("y", "m"), ("z", "m"), ("roll", "rad"), ("pitch", "rad"), ("yaw", "rad"))


def _pyplot():
    try:
        import matplotlib
    except ImportError:
        raise RuntimeError("figures need matplotlib: pip install '.[plot]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def plot_logs(logs, out_dir):
    """logs: [(label, columns)] with the columns of the scored window. Returns the paths."""
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []

    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    label, cols = logs[0]
    ax.plot(cols["x_ref"], cols["y_ref"], cols["z_ref"], "k--", linewidth=1.2, label="reference")
    for label, cols in logs:
        ax.plot(cols["x"], cols["y"], cols["z"], linewidth=1.0, label=label)
    z = np.concatenate([cols["z_ref"]] + [c["z"] for _, c in logs])
    mid, half = 0.5 * (np.max(z) + np.min(z)), max(0.5 * (np.max(z) - np.min(z)), 1.0)
    ax.set_zlim(mid - half, mid + half)  # at least 2 m tall: noise should look like noise
    ax.set_xlabel("x east [m]")
    ax.set_ylabel("y north [m]")
    ax.set_zlabel("z up [m]")
    ax.set_title("3D trajectory (as the paper's Fig. 10)")
    ax.legend(loc="upper left", fontsize=8)
    written.append(_save(fig, out / "trajectory_3d.png", plt))

    for axis, unit in AXES:
        fig, ax = plt.subplots(figsize=(8, 3.2))
        t0 = logs[0][1]["t"][0]
        ax.plot(logs[0][1]["t"] - t0, logs[0][1][f"{axis}_ref"], "k--", linewidth=1.2, label="reference")
        for label, cols in logs:
            ax.plot(cols["t"] - cols["t"][0], cols[axis], linewidth=1.0, label=label)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"{axis} [{unit}]")
        ax.set_title(f"{axis} against its reference")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        written.append(_save(fig, out / f"{axis}.png", plt))

    fig, axes = plt.subplots(3, 1, figsize=(8, 6.5), sharex=True)
    for ax, (axis, unit) in zip(axes, AXES[:3]):
        for label, cols in logs:
            ax.plot(cols["t"] - cols["t"][0], cols[f"{axis}_ref"] - cols[axis], linewidth=1.0, label=label)
        ax.set_ylabel(f"e_{axis} [{unit}]")
        ax.grid(True, alpha=0.3)
    axes[0].set_title("tracking error, reference minus measured (eq. 46's l_i)")
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    written.append(_save(fig, out / "tracking_error.png", plt))
    return written


def plot_iteration_curves(runs, path):
    """The tuner's iteration curves, as the paper's Figs. 6 and 8: the best eq. (45) index so
    far against the iteration, one panel per loop. runs: [(label, [StageResult, ...])]."""
    plt = _pyplot()
    stages = [r.stage for r in runs[0][1]]
    fig, axes = plt.subplots(1, len(stages), figsize=(5.2 * len(stages), 3.6))
    for ax, i in zip(np.atleast_1d(axes), range(len(stages))):
        for label, results in runs:
            curve = results[i].curve
            ax.plot(range(len(curve)), curve, linewidth=1.2, label=label)
        ax.set_title(f"{stages[i]} loop")
        ax.set_xlabel("iteration")
        ax.set_ylabel("best index F, eq. (45)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return _save(fig, path, plt)


def plot_sweep(rows, out_dir):
    """One heatmap figure per controller: a panel per gust strength (columns) and GPS rate
    (rows), mass scale against GPS delay, colour the 3D true e_mse on one log scale for all; broken cells crossed out."""
    from matplotlib.colors import LogNorm
    from matplotlib.ticker import LogLocator, StrMethodFormatter
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    gusts = sorted({r["gust_max_m_s"] for r in rows})
    masses = sorted({r["mass_scale"] for r in rows})
    delays = sorted({r["gps_delay_s"] for r in rows})
    finite = [r["e_mse_xyz_m"] for r in rows if np.isfinite(r["e_mse_xyz_m"])] or [1.0]
    norm = LogNorm(vmin=max(min(finite), 1e-3), vmax=max(max(finite), 2 * max(min(finite), 1e-3)))
    written = []
    rates = sorted({r.get("gps_rate_hz") for r in rows}, key=lambda v: (v is None, v))
    for controller in dict.fromkeys(r["controller"] for r in rows):
        width_in, height_in = 3.2 * len(gusts) + 1.6, 3.4 * len(rates) + 0.4
        fig, axes = plt.subplots(len(rates), len(gusts), figsize=(width_in, height_in), squeeze=False)
        # margins in inches for the labels, titles and the colour bar (fixed, not measured
        # from the drawn text as bbox_inches="tight" does, which draws the figure twice)
        fig.subplots_adjust(left=0.75 / width_in, right=1.0 - 0.3 / width_in, bottom=0.6 / height_in,
                            top=1.0 - 0.6 / height_in, wspace=0.25, hspace=0.45)
        for row_axes, rate in zip(axes, rates):
            for ax, gust in zip(row_axes, gusts):
                grid = np.full((len(masses), len(delays)), np.nan)
                for r in rows:
                    if r["controller"] == controller and r["gust_max_m_s"] == gust and r.get("gps_rate_hz") == rate:
                        i, j = masses.index(r["mass_scale"]), delays.index(r["gps_delay_s"])
                        grid[i, j] = r["e_mse_xyz_m"]
                        text = "broke" if r["broken"] else f"{r['e_mse_xyz_m']:.3f}"
                        dark = r["broken"] or not norm(r["e_mse_xyz_m"]) < 0.6  # viridis_r darkens upwards
                        ax.text(j, i, text, ha="center", va="center", fontsize=8, color="white" if dark else "black")
                        if r["broken"]:
                            ax.plot([j - 0.5, j + 0.5], [i - 0.5, i + 0.5], "w-", linewidth=0.8)
                image = ax.imshow(np.where(np.isfinite(grid), grid, norm.vmax), norm=norm, cmap="viridis_r",
                                  origin="lower", aspect="auto")
                ax.set_xticks(range(len(delays)), [f"{d:g}" for d in delays])
                ax.set_yticks(range(len(masses)), [f"{m:g}" for m in masses])
                ax.set_xlabel("GPS delay [s]")
                ax.set_title(f"gusts up to {gust:g} m/s" + (f", GPS {rate:g} Hz" if rate else ""), fontsize=10)
            row_axes[0].set_ylabel("plant mass / model mass")
        bar = fig.colorbar(image, ax=axes.ravel().tolist(), label="3D true e_mse [m]")
        # ticks labelled as plain numbers: the log axis' own labels are mathtext, whose
        # parsing was a large part of a heatmap's drawing time
        bar.locator = LogLocator(subs=(1.0, 2.0, 5.0) if norm.vmax >= 5.0 * norm.vmin else "all")
        bar.formatter = StrMethodFormatter("{x:g}")
        bar.minorticks_off()
        fig.suptitle(f"{controller}: robustness sweep", fontsize=11)
        path = out / f"sweep-{controller.replace('/', '_')}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def _save(fig, path, plt):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
