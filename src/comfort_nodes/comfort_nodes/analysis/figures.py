"""Report figures (matplotlib, Agg backend): C_C against time and chainage with the EN 12299
comfort-class bands, N_MV per block with the N scale, one-third-octave spectra against the
ISO 2631:1985 boundaries, and discrete-event peaks. Invalid windows are drawn grey, never hidden."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from comfort_nodes.analysis.offline import BagResult

CC_BANDS = ((0.0, 0.2, "#d8f0d0", "very comfortable"), (0.2, 0.3, "#eef6c8", "comfortable"),
            (0.3, 0.4, "#fbefc4", "medium"), (0.4, math.inf, "#f8d6cc", "less comfortable"))
"""EN 12299 continuous comfort classes (m/s^2), as in statistics.en12299.CC_CLASSES."""
N_BANDS = ((0.0, 1.5, "#d8f0d0", "very comfortable"), (1.5, 2.5, "#eef6c8", "comfortable"),
           (2.5, 3.5, "#fbefc4", "medium"), (3.5, 4.5, "#f8d6cc", "uncomfortable"),
           (4.5, math.inf, "#efb8b8", "very uncomfortable"))
AXIS_COLOURS = {"x": "#1f77b4", "y": "#d62728", "z": "#2ca02c"}
MAX_BARS = 600
"""N_MV blocks drawn as bars up to this many (50 h of 3 positions); more as one step line per position."""


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _bands(ax: Any, bands: tuple[tuple[float, float, str, str], ...], top: float) -> None:
    for lo, hi, col, label in bands:
        if lo >= top:
            break
        ax.axhspan(lo, min(hi, top), color=col, zorder=0, lw=0, label=label)
    ax.set_ylim(0, top)


ENVELOPE_BINS = 2000
"""Bins per line of the C_C figures: a long log is drawn from the first, last, smallest and largest value
(and the first invalid one) of each of ~2000 runs of consecutive windows (M4 decimation), ~4 points per
pixel column of the 900-pixel plot, so every peak and gap still shows (a 92-hour log has 332k windows a
line; drawing them all cost ~100 MB and seconds of rendering, every N-th point lost the peaks)."""


def envelope_index(y: npt.NDArray[np.float64], bins: int = ENVELOPE_BINS) -> npt.NDArray[np.intp]:
    """Indices (increasing) of the points of ``y`` that draw the same line at ``bins`` bins: per bin of
    consecutive points its first, last, smallest, largest and first non-finite point (a line break)."""
    n = int(y.shape[0])
    if n <= 5 * bins:
        return np.arange(n)
    c = -(-n // bins)  # points per bin
    nb = -(-n // c)
    yy = np.full(nb * c, np.nan)
    yy[:n] = y
    yy = yy.reshape(nb, c)
    fin = np.isfinite(yy)
    base = np.arange(nb) * c
    lo = base + np.where(fin, yy, np.inf).argmin(axis=1)
    hi = base + np.where(fin, yy, -np.inf).argmax(axis=1)
    nf = base + (~fin).argmax(axis=1)
    idx = np.concatenate([base, np.minimum(base + c - 1, n - 1), lo, hi, nf[~fin.all(axis=1)]])
    return np.unique(idx[idx < n])


def _groups(store: Any) -> list[tuple[tuple[Any, Any], npt.NDArray[np.intp]]]:
    """((position, kind), row indices) in order of first appearance (RecordStore.first_seen: from the
    interned codes, no object array of every row)."""
    return [(k, np.flatnonzero(m)) for k, m in store.first_seen("position", "kind", defaults=("", "P"))]


def _positions(res: BagResult) -> list[tuple[str, str]]:
    return [k for k, _ in _groups(res.windows)]


def _spans(x: npt.NDArray[np.float64], bad: npt.NDArray[np.bool_], merge: float) -> list[tuple[float, float]]:
    """(start, end) x of the runs of ``bad`` points; runs closer than ``merge`` are drawn as one."""
    d = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
    out: list[tuple[float, float]] = []
    for a0, z0 in zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True):
        lo, hi = float(x[a0]) - 1 / 60, float(x[z0 - 1])
        if out and lo - out[-1][1] < merge:
            out[-1] = (out[-1][0], max(out[-1][1], hi))
        else:
            out.append((lo, hi))
    return out


def _cc_plot(res: BagResult, path: Path, xkey: str) -> Path | None:
    plt = _plt()
    groups = _groups(res.windows)
    if not groups:
        return None
    w = res.windows
    t0 = res.start_ns or 0
    valid_c = w.column("valid", True).astype(bool)
    if xkey == "time":
        x_all = w.column("t_end_ns") - t0
        x_all = x_all / 60e9
    else:
        x_all = w.float_column("chainage_m") / 1000.0
    top = 0.0
    for a in "xyz":
        v = w.float_column(f"cc_{a}")[valid_c]
        v = v[np.isfinite(v)]
        top = max(top, float(v.max()) if v.size else 0.0)
        del v
    top = min(max(top, 0.45) * 1.15, 5.0)
    n_ax = len(groups)
    fig, axes = plt.subplots(n_ax, 1, figsize=(10, 2.2 * n_ax + 0.8), sharex=True, squeeze=False)
    for ax, ((pos, kind), sel) in zip(axes[:, 0], groups, strict=True):
        x = x_all[sel]
        valid = valid_c[sel]
        _bands(ax, CC_BANDS, top)
        for a in "xyz":
            y = w.float_column(f"cc_{a}")[sel]
            yv = np.where(valid, y, np.nan)
            i = envelope_index(yv)
            ax.plot(x[i], yv[i], color=AXIS_COLOURS[a], lw=0.9, label=f"C_C{a}")
            if (~valid).any():
                yb = np.where(valid, np.nan, np.minimum(y, top))
                i = envelope_index(yb)
                ax.plot(x[i], yb[i], color="#888888", lw=0.9, ls=":")
        if (~valid).any() and xkey == "time":
            span = float(x[-1] - x[0]) if x.size else 0.0
            for lo, hi in _spans(x, ~valid, span / ENVELOPE_BINS):
                ax.axvspan(lo, hi, color="#bbbbbb", alpha=0.45, lw=0, zorder=0.5)
        ax.set_ylabel(f"{pos} [{kind}]\nm/s²")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", ncol=4, fontsize=7, framealpha=0.8)
    axes[-1, 0].set_xlabel("time since start (min)" if xkey == "time" else "chainage (km)")
    fig.suptitle("EN 12299 continuous comfort C_C (5 s RMS, Wd/Wd/Wb); grey: invalid windows", fontsize=10)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.8 / (2.2 * n_ax + 0.8), top=1 - 0.45 / (2.2 * n_ax + 0.8),
                        hspace=0.15)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _nmv_plot(res: BagResult, path: Path) -> Path | None:
    plt = _plt()
    blocks = [b for b in res.blocks if b.get("type") == "NmvBlock"]
    if not blocks:
        return None
    keys = list(dict.fromkeys(str(b.get("position")) for b in blocks))
    fig, ax = plt.subplots(figsize=(10, 3.4))
    vals = [b.get("n_mv") for b in blocks if b.get("n_mv") is not None and b.get("valid", True)]
    top = max([*vals, 2.0]) * 1.2
    _bands(ax, N_BANDS, min(top, 8.0))
    width = 0.8 / len(keys)
    many = len(blocks) > MAX_BARS
    for j, pos in enumerate(keys):
        rows = [b for b in blocks if b.get("position") == pos]
        idx = np.array([int(b.get("index", i)) for i, b in enumerate(rows)])
        v = np.array([b.get("n_mv") if b.get("n_mv") is not None else np.nan for b in rows], dtype=float)
        ok = np.array([bool(b.get("valid", True)) for b in rows])
        if many:  # one step line per position (thousands of bar patches cost ~10 kB each and say no more)
            order = np.argsort(idx, kind="stable")
            xs, vs, oks = idx[order], np.where(ok, v, np.nan)[order], ok[order]
            ax.step(np.append(xs, xs[-1] + 1), np.append(vs, vs[-1]), where="post", lw=0.9, color=f"C{j}", label=pos)
            if (~oks).any():
                ax.fill_between(np.append(xs, xs[-1] + 1), 0, 0.2 * (1 + j), where=np.append(~oks, ~oks[-1]), step="post",
                                color="#cccccc", hatch="//", edgecolor="#777777", lw=0.4, label=f"{pos} (invalid)")
            continue
        ax.bar(idx[ok] + j * width, v[ok], width, label=pos, edgecolor="black", lw=0.4)
        if (~ok).any():
            ax.bar(idx[~ok] + j * width, np.nan_to_num(v[~ok], nan=0.2), width, color="#cccccc", hatch="//",
                   edgecolor="#777777", lw=0.4, label=f"{pos} (invalid)")
    ax.set_xlabel("5-minute block")
    ax.set_ylabel("N_MV")
    ax.legend(fontsize=7, ncol=4, loc="upper right")
    ax.set_title("EN 12299 mean comfort N_MV per block (standard method)", fontsize=10)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.15, top=0.9)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _spectra_plot(res: BagResult, path: Path) -> Path | None:
    plt = _plt()
    if not res.spectra:
        return None
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.0))
    first = next(iter(res.spectra.values()))
    fc0 = np.array(first["fc_hz"])
    for col, (ax_names, direction) in enumerate(((("x", "y"), "horizontal"), (("z",), "vertical"))):
        ax = axes[col]
        for j, (key, sp) in enumerate(res.spectra.items()):
            fc = np.array(sp["fc_hz"])
            for ax_name in ax_names:
                r = np.array(sp["band_rms_mps2"][ax_name], dtype=float)
                ls = "-" if ax_name != "x" else ":"
                lab = f"{key} {ax_name}" + ("" if sp.get("valid", True) else " (INVALID)")
                ax.plot(fc, r, ls, marker="o", ms=2.5, lw=1, color=f"C{j}", label=lab)
        for kind, ls in (("reduced_comfort", "--"), ("fatigue_decreased_proficiency", "-.")):
            b = np.array([np.nan if v is None else v for v in first["boundaries_8h"][f"{direction}/{kind}"]], dtype=float)
            ax.plot(fc0, b, ls, color="black", lw=1.2, label=kind.replace("_", " ") + " (8 h)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.set_title(f"{direction} ({', '.join(ax_names)})", fontsize=9)
        ax.set_xlabel("one-third-octave band centre (Hz)")
        ax.set_ylabel("band RMS (m/s²)")
        ax.legend(fontsize=6, loc="lower right")
    fig.suptitle("One-third-octave spectra (seed 001 eq. 1-3) vs ISO 2631:1985 boundaries; x dotted", fontsize=10)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.13, top=0.88, wspace=0.25)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _events_plot(res: BagResult, path: Path) -> Path | None:
    if not res.events:
        return None
    plt = _plt()
    t0 = res.start_ns or 0
    fig, ax = plt.subplots(figsize=(10, 2.8))
    ev = res.events
    pos_c = ev.column("position", "")
    x_all = (ev.column("t_peak_ns") - t0) / 60e9
    y_all = np.abs(ev.float_column("peak_mps2"))
    for pos in dict.fromkeys(pos_c.tolist()):
        m = pos_c == pos
        ax.scatter(x_all[m], y_all[m], s=8, label=str(pos))
    ax.set_xlabel("time since start (min)")
    ax.set_ylabel("|peak| (m/s²)")
    ax.set_title("Discrete events (threshold peaks)", fontsize=10)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.17, top=0.88)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _event_average_plot(res: BagResult, path: Path) -> Path | None:
    items = [(k, v) for k, v in res.event_averages.items() if v.get("m")]
    if not items:
        return None
    plt = _plt()
    fig, axes = plt.subplots(1, len(items), figsize=(max(6.5, min(10, 4 * len(items))), 3.2), squeeze=False)
    for ax, (key, ea) in zip(axes[0], items, strict=True):
        u = np.array(ea["u_s"])
        for a in ("y", "z"):
            m = np.array(ea["mean_mps2"][a])
            sd = np.array(ea["std_mps2"][a])
            base = m - np.median(m)  # gravity and offsets removed for display
            ax.plot(u, base, color=AXIS_COLOURS[a], lw=1, label=f"{a} mean")
            ax.fill_between(u, base - sd, base + sd, color=AXIS_COLOURS[a], alpha=0.12, lw=0)
        ax.set_title(f"{key} (M = {ea['m']})", fontsize=8)
        ax.set_xlabel("time from peak (s)")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("m/s² (median removed)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Response averaged around the event peaks (seed 003 eq. 2), ±1 std shaded", fontsize=10)
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.17, top=0.82, wspace=0.3)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def make_figures(res: BagResult, out: Path) -> dict[str, Path]:
    """Write the PNG figures of one bag into ``out``; returns {name: path} of those written."""
    made: dict[str, Path | None] = {
        "cc_time": _cc_plot(res, out / "fig_cc_time.png", "time"),
        "cc_chainage": _cc_plot(res, out / "fig_cc_chainage.png", "chainage") if res.odom else None,
        "nmv_blocks": _nmv_plot(res, out / "fig_nmv_blocks.png"),
        "spectra": _spectra_plot(res, out / "fig_spectra.png"),
        "events": _events_plot(res, out / "fig_events.png"),
        "event_average": _event_average_plot(res, out / "fig_event_average.png"),
    }
    return {k: v for k, v in made.items() if v is not None}
