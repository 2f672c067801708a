"""Counters of refused input, by reason and by claimed source sysid.

Every frame or report the link, the swarm bus or a plausibility gate refuses is counted here,
never dropped silently: ``companion fly --json`` reports them, tests assert on them. The
source is the sysid the frame *claims* (unauthenticated unless signed), which is still what an
operator needs to see who is being impersonated. Bounded: at most 256 sources.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field


@dataclass
class Rejections:
    by_reason: Counter[str] = field(default_factory=Counter)
    by_source: dict[int, Counter[str]] = field(default_factory=dict)

    def add(self, reason: str, source: int | None = None, n: int = 1) -> None:
        self.by_reason[reason] += n
        if source is not None and 0 <= source <= 255:
            c = self.by_source.get(source)
            if c is None:
                c = self.by_source[source] = Counter()
            c[reason] += n

    @property
    def total(self) -> int:
        return sum(self.by_reason.values())

    def merge(self, other: Rejections) -> None:
        self.by_reason.update(other.by_reason)
        for s, c in other.by_source.items():
            self.by_source.setdefault(s, Counter()).update(c)

    def summary(self) -> dict[str, object]:
        """JSON-ready: totals and per source (string keys, sorted)."""
        return {
            "total": self.total,
            "by_reason": dict(sorted(self.by_reason.items())),
            "by_source": {
                str(s): dict(sorted(c.items())) for s, c in sorted(self.by_source.items())
            },
        }
