"""The paper's claims as orderings of two methods, and what a comparison's intervals say about each.

A claim "A is better than B on statistic S" is checked on the paired bootstrap difference A − B
(`bootstrap.seed_episode_bootstrap(pairs=...)`): it *holds* where the 95 % interval lies above 0, is
*reversed* where it lies below, and is *not resolved* where it spans 0 (the data allow either order).
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot_index.analysis.bootstrap import AVERAGE, CONDITIONALS

HOLDS, REVERSED, NOT_RESOLVED = "holds", "reversed", "not resolved"


@dataclass
class Claim:
    better: str
    """Label (`RunSpec.label`) of the method the paper finds better."""
    worse: str
    """Label of the method the paper finds worse."""
    statistic: str = AVERAGE
    """What is compared: "SR_task (average)", "P(G|R)", "P(T|G)" or "SR_task <task>"."""
    paper: str = ""
    """The paper's numbers behind the claim (e.g. "85.8 vs 50.3, Table 3"), shown beside ours."""

    def check(self, labels: set[str], tasks: list[str]) -> None:
        """Refuse a claim the comparison could never test: an unknown method or statistic."""
        unknown = sorted({self.better, self.worse} - labels)
        if unknown:
            raise ValueError(
                f"claim {self.better} > {self.worse}: {unknown} are no run's label ({sorted(labels)})"
            )
        known = [AVERAGE, *CONDITIONALS, *(f"SR_task {t}" for t in tasks)]
        if self.statistic not in known:
            raise ValueError(
                f"claim {self.better} > {self.worse}: statistic {self.statistic!r} is none of {known}"
            )


def verdict(difference: dict) -> str:
    """HOLDS, REVERSED or NOT_RESOLVED for a bootstrap summary of better − worse."""
    low, high = difference["CI95"]
    if low > 0:
        return HOLDS
    if high < 0:
        return REVERSED
    return NOT_RESOLVED


def evaluate_claims(claims: list[Claim], pairs: list[dict]) -> list[dict]:
    """Each claim with our difference and its verdict, or verdict None where a method is not evaluated yet
    (or the statistic is undefined: a conditional rate of a method that never reached)."""
    by_pair = {(p["minuend"], p["subtrahend"]): p["differences"] for p in pairs}
    checked = []
    for claim in claims:
        differences = by_pair.get((claim.better, claim.worse))
        difference = None if differences is None else differences[claim.statistic]
        known = difference is not None and difference["value"] is not None
        checked.append(
            {
                "better": claim.better,
                "worse": claim.worse,
                "statistic": claim.statistic,
                "paper": claim.paper,
                "difference": difference if known else None,
                "verdict": verdict(difference) if known else None,
            }
        )
    return checked


def claims_markdown(checked: list[dict]) -> str:
    """The claims' table: the paper's numbers, our difference in points with its 95 % interval, the
    verdict."""
    lines = [
        "Each claim of the paper as an ordering of two methods, checked on our paired bootstrap difference "
        "(better − worse, in points): it **holds** where the 95 % interval lies above 0, is **reversed** "
        "where it lies below, and is not resolved where it spans 0.",
        "",
        "| claim | statistic | paper | ours: better − worse | verdict |",
        "|---|---|---|---|---|",
    ]
    for c in checked:
        if c["verdict"] is None:
            ours, word = "–", "not evaluated yet"
        else:
            low, high = c["difference"]["CI95"]
            ours = f"{100 * c['difference']['value']:+.1f} [{100 * low:+.0f}, {100 * high:+.0f}]"
            word = c["verdict"] if c["verdict"] == NOT_RESOLVED else f"**{c['verdict']}**"
        lines.append(
            f"| {c['better']} > {c['worse']} | {c['statistic']} | {c['paper'] or '–'} | {ours} | {word} |"
        )
    return "\n".join(lines) + "\n"
