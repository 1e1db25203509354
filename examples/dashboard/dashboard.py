"""Dashboard of a vbi-study output folder, from its Parquet files alone.

    python examples/dashboard/dashboard.py OUTPUT_DIR [FIGURE_DIR]

Draws, per study and case: μ(t) with μ ± κσ (and Monte Carlo mean and
sample paths when present), σ(t), the EPSD time–frequency map on a log
colour scale, and the checks table when the study has one; for a
deterministic case (`moving_forces`, `track.profile`), each output's time
history. Units come from the files' Arrow schema (each column's field
metadata `unit`, and the schema metadata `units`: output → unit).
Headless (matplotlib's Agg backend); writes PNGs to FIGURE_DIR (default
OUTPUT_DIR/dashboard) and prints each path.
"""

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import polars as pl  # noqa: E402
import pyarrow.parquet as pq  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402


def units_of(path: Path) -> dict:
    """Output → SI unit, from the Arrow schema's metadata."""
    meta = pq.read_schema(path).metadata or {}
    return json.loads(meta.get(b"units", b"{}"))


def history_figures(case_dir: Path, out_dir: Path, study: str) -> list[Path]:
    written = []
    history = pl.read_parquet(case_dir / "history.parquet")
    units = units_of(case_dir / "history.parquet")
    for output in history["output"].unique(maintain_order=True).to_list():
        unit = units.get(output, "").replace("^2", "²")
        h = history.filter(pl.col("output") == output).sort("t")
        k = int(h["value"].abs().arg_max())
        fig, ax = plt.subplots(figsize=(10, 4))
        ax.plot(h["t"], h["value"], lw=1.0)
        ax.plot(h["t"][k], h["value"][k], "ro", label=f"max |x| = {abs(h['value'][k]):.4g} {unit}")
        ax.set(xlabel="t (s)", ylabel=f"{output} ({unit})", title=f"{study} / {case_dir.name}: {output}")
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = out_dir / study / case_dir.name / f"{output}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=80)
        plt.close(fig)
        written.append(path)
    return written


def case_figures(case_dir: Path, out_dir: Path, study: str) -> list[Path]:
    written = []
    moments = pl.read_parquet(case_dir / "moments.parquet")
    epsd = pl.read_parquet(case_dir / "epsd.parquet")
    units = units_of(case_dir / "moments.parquet")
    mc_path, paths_path = case_dir / "mc.parquet", case_dir / "mc_paths.parquet"
    mc = pl.read_parquet(mc_path) if mc_path.exists() else None
    paths = pl.read_parquet(paths_path) if paths_path.exists() else None
    case = case_dir.name
    for output in moments["output"].unique(maintain_order=True).to_list():
        unit = units.get(output, "").replace("^2", "²")
        m = moments.filter(pl.col("output") == output).sort("t")
        fig, (ax1, ax2, ax3) = plt.subplots(1, 3, figsize=(16, 4.5))
        fig.suptitle(f"{study} / {case}: {output}")
        if paths is not None:
            for i, (_, p) in enumerate(
                paths.filter(pl.col("output") == output).group_by("sample", maintain_order=True)
            ):
                ax1.plot(p["t"], p["value"], color="0.6", lw=0.7, label="MC samples" if i == 0 else None)
        ax1.fill_between(m["t"], m["lower"], m["upper"], alpha=0.3, label="μ ± κσ")
        ax1.plot(m["t"], m["mean"], lw=1.5, label="μ(t)")
        ax2.plot(m["t"], m["sd"], lw=1.5, label="σ(t) spectral")
        if mc is not None:
            c = mc.filter(pl.col("output") == output).sort("t")
            ax1.plot(c["t"], c["mean"], "r", lw=0.8, label="MC mean")
            ax2.plot(c["t"], c["sd"], "r", lw=0.8, label="MC sd")
        ax1.set(xlabel="t (s)", ylabel=f"{output} ({unit})", title="mean and bounds")
        ax2.set(xlabel="t (s)", ylabel=f"σ ({unit})", title="standard deviation")
        ax1.legend(fontsize=8)
        ax2.legend(fontsize=8)
        e = epsd.filter(pl.col("output") == output)
        times = e["t"].unique(maintain_order=True).to_numpy()
        freqs = e["f_hz"].unique(maintain_order=True).to_numpy()
        s = e["epsd"].to_numpy().reshape(len(times), len(freqs)).T
        top = s.max() if s.max() > 0 else 1.0
        im = ax3.pcolormesh(
            times, freqs, np.clip(s, top * 1e-6, None), norm=LogNorm(vmin=top * 1e-6, vmax=top), shading="nearest"
        )
        fig.colorbar(im, ax=ax3, label=f"S (({unit})²/Hz)")
        ax3.set(xlabel="t (s)", ylabel="f (Hz)", title="EPSD")
        fig.tight_layout()
        path = out_dir / study / case / f"{output}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=80)
        plt.close(fig)
        written.append(path)
    checks_path = case_dir / "checks.parquet"
    if checks_path.exists():
        checks = pl.read_parquet(checks_path)
        cols = ["check", "output", "limit", "worst", "t_worst", "margin", "passed", "p_exceed", "mc_p_exceed"]
        table = checks.select(cols)
        fig, ax = plt.subplots(figsize=(14, 0.6 + 0.4 * table.height))
        ax.axis("off")
        cells = [[f"{v:.4g}" if isinstance(v, float) else str(v) for v in row] for row in table.rows()]
        ax.table(cellText=cells, colLabels=cols, loc="center")
        ax.set_title(f"{study} / {case}: checks")
        path = out_dir / study / case / "checks.png"
        fig.savefig(path, dpi=80, bbox_inches="tight")
        plt.close(fig)
        written.append(path)
    return written


def main() -> int:
    if len(sys.argv) < 2:
        print(__doc__, file=sys.stderr)
        return 2
    root = Path(sys.argv[1])
    out_dir = Path(sys.argv[2]) if len(sys.argv) > 2 else root / "dashboard"
    manifests = sorted(root.glob("*/manifest.json"))
    if not manifests:
        print(f"{root} holds no study results (no <study>/manifest.json)", file=sys.stderr)
        return 2
    for manifest in manifests:
        info = json.loads(manifest.read_text())
        study = info["study"]["name"]
        for case in info["cases"]:
            case_dir = manifest.parent / case["id"]
            draw = history_figures if (case_dir / "history.parquet").exists() else case_figures
            for p in draw(case_dir, out_dir, study):
                print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
