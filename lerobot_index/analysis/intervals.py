"""95 % Wilson score intervals for the funnel's rates, from their integer counts.

Wilson's interval stays inside [0, 1] and keeps its coverage at rates near 0 or 1, where evaluation
success rates of 50 episodes often sit (the normal approximation gives [1.0, 1.0] for 50 of 50).
"""

from __future__ import annotations

RATE_COUNTS = {
    "SR_reach": ("reach", "episodes"),
    "SR_grasp": ("grasp", "episodes"),
    "SR_task": ("task", "episodes"),
    "P(G|R)": ("reach_and_grasp", "reach"),
    "P(T|G)": ("grasp_and_task", "grasp"),
}
"""Each funnel rate as (numerator, denominator) keys of `pooled_funnel`'s counts."""


def wilson_interval(successes: int, trials: int) -> tuple[float, float] | None:
    """(low, high) of the 95 % Wilson score interval of `successes` in `trials`; None without trials."""
    from scipy.stats import binomtest

    if trials <= 0:
        return None
    ci = binomtest(successes, trials).proportion_ci(confidence_level=0.95, method="wilson")
    return float(ci.low), float(ci.high)


def funnel_intervals(funnel: dict, digits: int = 4) -> dict[str, list[float] | None]:
    """{rate: [low, high]} for every rate of a `pooled_funnel` result."""
    counts = funnel["counts"]
    out: dict[str, list[float] | None] = {}
    for rate, (num, den) in RATE_COUNTS.items():
        interval = wilson_interval(counts[num], counts[den])
        out[rate] = None if interval is None else [round(v, digits) for v in interval]
    return out


def funnel_with_intervals(episodes: list[dict]) -> dict:
    """`pooled_funnel` of eval records (their `funnel`), with `CI95`: every rate's Wilson interval."""
    from lerobot_index.envs.funnel import pooled_funnel

    funnel = pooled_funnel([e["funnel"] for e in episodes])
    return {**funnel, "CI95": funnel_intervals(funnel)}
