"""`lerobot-index contact-aligned`: rollouts aligned to their first hand–object contact (t = 0).

For every rollout of a `lerobot-index eval` folder: the executed γ̂ (the entry of the latest predicted chunk
that the step executes), the hand closure (mean of the five bend joints, 0 = open .. 1 = joint limit) and the
hand–object contact count, on a window of control steps around the first step with a contact. Each
rollout's series is smoothed with a 5-sample Gaussian (σ = 1 sample); the plot shows, per policy, the mean
of the smoothed series with a ±2 smoothed-sd band and one highlighted rollout. Rollouts without contact are
counted and left out.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from lerobot_index.intent import get_hand_model

SERIES = ("gamma_hat", "closure", "contacts")
KERNEL = np.exp(-0.5 * np.arange(-2, 3) ** 2)
"""5-sample Gaussian, σ = 1 sample."""


def executed_gamma(gamma_chunks: list[dict], n_steps: int) -> np.ndarray:
    """γ̂ per control step: step s executes entry s − q of the chunk predicted at the last query q ≤ s."""
    out = np.full(n_steps, np.nan)
    for i, record in enumerate(gamma_chunks):
        start = int(record["step"])
        end = int(gamma_chunks[i + 1]["step"]) if i + 1 < len(gamma_chunks) else n_steps
        chunk = np.asarray(record["gamma_hat"], dtype=float)
        span = min(end, n_steps, start + len(chunk)) - start
        if span > 0:
            out[start : start + span] = chunk[:span]
    return out


def closure(hand_q: np.ndarray, hand: str = "fdh6") -> np.ndarray:
    """Mean normalised bend of the fingers and thumb (the hand's joints except thumb rotation)."""
    model = get_hand_model(hand)
    lo, hi = model.joint_limits.T
    bends = slice(0, 5)  # hand joint order: pinky, ring, middle, index, thumb bend, thumb rotation
    return np.mean((np.asarray(hand_q)[:, bends] - lo[bends]) / (hi[bends] - lo[bends]), axis=1)


def smooth(x: np.ndarray) -> np.ndarray:
    """NaN-aware 5-sample Gaussian smoothing (weights renormalised where samples are missing)."""
    valid = np.isfinite(x)
    num = np.convolve(np.where(valid, x, 0.0), KERNEL, mode="same")
    den = np.convolve(valid.astype(float), KERNEL, mode="same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(valid, num / den, np.nan)


def align(episode: dict, window: int, hand: str = "fdh6") -> dict | None:
    """{series: (2·window+1,) values at t = −window..window around the first contact}, or None."""
    steps = episode["steps"]
    contacts = np.array([s["contacts"] for s in steps], dtype=float)
    touching = np.nonzero(contacts > 0)[0]
    if len(touching) == 0:
        return None
    t0 = int(touching[0])
    raw = {
        "gamma_hat": executed_gamma(episode.get("gamma_chunks", []), len(steps)),
        "closure": closure(np.array([s["hand_q"] for s in steps]), hand),
        "contacts": contacts,
    }
    aligned = {"first_contact_step": t0}
    for name, values in raw.items():
        out = np.full(2 * window + 1, np.nan)
        lo, hi = max(0, t0 - window), min(len(values), t0 + window + 1)
        out[lo - t0 + window : hi - t0 + window] = values[lo:hi]
        aligned[name] = out
    return aligned


def summarize(episodes: list[dict], window: int, hand: str = "fdh6") -> dict:
    """Per series: mean and sd over rollouts of the smoothed, aligned series; plus one example rollout."""
    aligned = [a for a in (align(e, window, hand) for e in episodes) if a is not None]
    out: dict = {"t": list(range(-window, window + 1)), "rollouts": len(aligned)}
    out["without_contact"] = len(episodes) - len(aligned)
    for name in SERIES:
        stack = np.array([smooth(a[name]) for a in aligned]) if aligned else np.zeros((0, 2 * window + 1))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # columns without any rollout: NaN, as meant
            mean, sd = np.nanmean(stack, axis=0), np.nanstd(stack, axis=0)
        out[name] = {
            "mean": mean.tolist(),
            "sd": sd.tolist(),
            "highlight": stack[0].tolist() if len(stack) else [],
        }
    return out


def plot(summaries: dict[str, dict], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = {"gamma_hat": "γ̂", "closure": "hand closure", "contacts": "hand–object contacts"}
    fig, axes = plt.subplots(len(SERIES), 1, figsize=(7, 7), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for i, (name, summary) in enumerate(summaries.items()):
        color = colors[i % len(colors)]
        t = np.asarray(summary["t"])
        for ax, series in zip(axes, SERIES, strict=True):
            mean = np.asarray(summary[series]["mean"], dtype=float)
            sd = np.asarray(summary[series]["sd"], dtype=float)
            ax.fill_between(t, mean - 2 * sd, mean + 2 * sd, color=color, alpha=0.18, lw=0)
            ax.plot(t, mean, color=color, lw=1.8, label=f"{name} (n={summary['rollouts']})")
            if summary[series]["highlight"]:
                ax.plot(t, summary[series]["highlight"], color=color, lw=0.9, ls="--")
            ax.set_ylabel(labels[series])
            ax.axvline(0, color="k", lw=0.6)
            ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("control steps from first contact (t = 0); dashed: one rollout; band: ±2 sd")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def contact_aligned_report(
    eval_dirs: dict[str, Path], output_dir: Path, window: int = 60, hand: str = "fdh6"
):
    output_dir.mkdir(parents=True, exist_ok=True)
    summaries = {}
    for name, folder in eval_dirs.items():
        episodes = json.loads((Path(folder) / "episodes.json").read_text())
        summaries[name] = summarize(episodes, window, hand)
    (output_dir / "contact_aligned.json").write_text(json.dumps(summaries) + "\n")
    plot(summaries, output_dir / "contact_aligned.png")
    return summaries
