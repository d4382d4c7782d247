"""Deterministic synthetic scores for the benchmarks: N minutes, one request every 2 s.

    python bench/make_score.py MINUTES FPS OUT.txt
"""
from __future__ import annotations

import sys
from pathlib import Path

# a tour that only uses reachable, sensible moves; cycled through the whole score
TOUR = ["toprock", "footwork.sixstep", "windmill", "swipe", "windmill", "headspin.tick",
        "headspin.glide", "headspin.drill", "headspin.glide", "headspin.tick", "windmill",
        "footwork.sixstep", "freeze.chair hold 1s", "toprock", "flare", "windmill"]


def make_score(minutes: float, fps: int = 60, every_s: float = 2.0) -> str:
    n = int(minutes * 60 / every_s)
    lines = [f'title "bench {minutes:g} min"', f"fps {fps}", f"end {int(minutes * 60)}s", ""]
    for i in range(n):
        t = i * every_s
        lines.append(f"{t:.1f}s {TOUR[i % len(TOUR)]}")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    minutes, fps, out = float(sys.argv[1]), int(sys.argv[2]), Path(sys.argv[3])
    out.write_text(make_score(minutes, fps), encoding="utf-8")
