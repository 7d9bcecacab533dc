"""The paper's reach / grasp / task funnel: per-step events, per-episode records, pooled rates from counts.

Definitions (paper, Experiments):
- reach: the hand's grasp point within 3 cm of the task object (at any step; latched, counted once);
- grasp: a secure hold, i.e. robosuite's `_check_grasp` true for `hold_steps` (30) consecutive control steps;
- task: the task's official `_check_success`.
Rates are computed from integer counts and rounded once, at the end: SR_x = n_x / n, P(G|R) = n_{R∧G} / n_R,
P(T|G) = n_{G∧T} / n_G.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass

GRASP_HOLD_STEPS = 30
REACH_TOLERANCE_M = 0.03
ROUND_DIGITS = 4


@dataclass
class EpisodeFunnel:
    """First step (0-based control step) at which each funnel event happened, or None."""

    first_reach_step: int | None = None
    first_grasp_step: int | None = None
    """First step of the consecutive-contact run that became a secure hold."""
    first_grasp_held_step: int | None = None
    """Step at which that run reached `hold_steps`."""
    first_success_step: int | None = None

    @property
    def reached(self) -> bool:
        return self.first_reach_step is not None

    @property
    def grasped(self) -> bool:
        return self.first_grasp_held_step is not None

    @property
    def succeeded(self) -> bool:
        return self.first_success_step is not None

    def to_dict(self) -> dict:
        return {**asdict(self), "reached": self.reached, "grasped": self.grasped, "succeeded": self.succeeded}


class FunnelTracker:
    """Feeds on per-step (reached, grasping, success) and keeps the episode's funnel events."""

    def __init__(self, hold_steps: int = GRASP_HOLD_STEPS):
        if hold_steps < 1:
            raise ValueError(f"hold_steps must be >= 1; got {hold_steps}")
        self.hold_steps = hold_steps
        self.reset()

    def reset(self) -> None:
        self.step_count = 0
        self.grasp_run = 0
        self.episode = EpisodeFunnel()

    def update(self, reached: bool, grasping: bool, success: bool) -> dict:
        """Record one control step; returns the step's funnel info (for the env's `info`)."""
        t, ep = self.step_count, self.episode
        self.grasp_run = self.grasp_run + 1 if grasping else 0
        held = self.grasp_run >= self.hold_steps
        if reached and ep.first_reach_step is None:
            ep.first_reach_step = t
        if held and ep.first_grasp_held_step is None:
            ep.first_grasp_held_step = t
            ep.first_grasp_step = t - self.hold_steps + 1
        if success and ep.first_success_step is None:
            ep.first_success_step = t
        self.step_count += 1
        return {
            "reach": bool(reached),
            "grasp": bool(grasping),
            "grasp_held": held,
            "is_success": bool(success),
            "reached_so_far": ep.reached,
            "grasped_so_far": ep.grasped,
        }


def pooled_funnel(episodes: Iterable[EpisodeFunnel | dict]) -> dict:
    """Integer counts and rates over episodes (EpisodeFunnel or their `to_dict()`)."""
    flags = []
    for ep in episodes:
        if isinstance(ep, EpisodeFunnel):
            flags.append((ep.reached, ep.grasped, ep.succeeded))
        else:
            flags.append((bool(ep["reached"]), bool(ep["grasped"]), bool(ep["succeeded"])))
    n = len(flags)
    n_r = sum(r for r, _, _ in flags)
    n_g = sum(g for _, g, _ in flags)
    n_t = sum(t for _, _, t in flags)
    n_rg = sum(r and g for r, g, _ in flags)
    n_gt = sum(g and t for _, g, t in flags)

    def rate(num: int, den: int) -> float | None:
        return round(num / den, ROUND_DIGITS) if den else None

    return {
        "counts": {
            "episodes": n,
            "reach": n_r,
            "grasp": n_g,
            "task": n_t,
            "reach_and_grasp": n_rg,
            "grasp_and_task": n_gt,
        },
        "SR_reach": rate(n_r, n),
        "SR_grasp": rate(n_g, n),
        "SR_task": rate(n_t, n),
        "P(G|R)": rate(n_rg, n_r),
        "P(T|G)": rate(n_gt, n_g),
    }
