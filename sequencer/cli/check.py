"""`sequence check SCORE`: parse a score, resolve it through the state machine, show the plan."""
from __future__ import annotations

import json
import sys

import click
from rich.markup import escape

from sequencer.cli.options import (INPUT_FILE, console, json_option, library_option, react_option,
                                   strict_option)
from sequencer.core.errors import Diagnostic, LimitError
from sequencer.core.text import printable

__all__ = ["check"]


def _table(plan, score_warnings) -> None:
    from rich.table import Table
    out = console()
    title = escape(printable(plan.title or "plan"))   # a title is user text: no escapes, no markup
    t = Table(title=f"{title}: {plan.frames} frames at {plan.fps} fps ({plan.frames / plan.fps:.2f} s), "
                    f"{plan.mode} mode, skill {plan.skill:g}")
    # frames as `render --frames` takes them: inclusive (0-23 is 24 frames), pasteable
    for col in ("time", "frames (incl.)", "state", "clip", "kind", "cause", "reason"):
        t.add_column(col, overflow="fold")
    for s in plan.segments:
        cause = s.cause + (f" ({s.limit})" if s.limit else "")
        last = s.end_frame - 1
        span = f"{s.start_frame}-{last}" if last > s.start_frame else \
            (str(s.start_frame) if last == s.start_frame else "(none)")
        t.add_row(f"{s.start_frame / plan.fps:7.2f}s", span, s.state,
                  s.clip, s.kind, cause, s.reason)
    out.print(t)
    _camera(out, plan)
    _music(out, plan)
    _overlays(out, plan)
    ws = list(score_warnings) + list(plan.warnings)
    for w in ws:
        where = f"line {w.line}: " if getattr(w, "line", None) is not None else ""
        out.print(f"[yellow]warning[/yellow]: {where}{escape(printable(w.message))}", highlight=False)


def _overlays(out, plan) -> None:
    """The layers and looks over the moves (sequencer.fsm.overlays): frames, eases, and
    where planted contacts held them off (after the bake)."""
    fps = float(plan.fps)
    for kind, rows in (("layer", plan.layers), ("look", plan.looks)):
        for r in rows:
            name = r["layer"] if kind == "layer" else "at " + r["target"]
            a, b = r["start_frame"], r["end_frame"]
            extra = ""
            if kind == "layer":
                extra = "; weights " + ", ".join(f"{g} {w:g}" for g, w in r["weights"].items())
            held = r.get("held_off")
            if held is not None:
                extra += ("; held off " + ", ".join(f"{h['effector']} {h['frames']} frames"
                                                    for h in held)) if held else "; never held off"
            if "clamped_frames" in r:
                extra += f"; {r['clamped_frames']} frames at the neck limits"
            out.print(f"{kind}: {escape(printable(name))} (line {r['line']}) frames {a}-{b - 1} "
                      f"({a / fps:.2f}-{b / fps:.2f} s), ease {r['ease_in_frames']}/"
                      f"{r['ease_out_frames']} frames{escape(extra)}", highlight=False)


def _camera(out, plan) -> None:
    """The camera's shots (Plan.shots): when, which, the transition and why."""
    if not plan.shots:
        return
    out.print("camera:", highlight=False)
    for s in plan.shots:
        how = f"ease {s.ease_frames / plan.fps:.2f} s" if s.transition == "ease" else "cut"
        out.print(f"  {s.frame / plan.fps:7.2f}s  frame {s.frame:<6} {s.label:<24} {how:<12} "
                  f"{escape(printable(s.reason))}", highlight=False)


def _music(out, plan) -> None:
    """The music and grid the plan used, and each on-beat request's accents against
    their beats (the worst error, and every accent's)."""
    m = plan.music
    if not m:
        return
    grid = m.get("grid") or {}
    src = {"audio": "tracked from the audio (tempo auto)", "tempo": "a constant tempo"}
    where = escape(printable(m.get("path") or "(none: the tempo alone)"))
    out.print(f"music: {where}, offset {m.get('offset', 0):g} s, "
              f"{m.get('tempo') or 0:.2f} bpm, grid {src.get(grid.get('source'), '?')}, "
              f"{len(grid.get('beats', []))} beats", highlight=False)
    by: dict = {}
    for a in plan.accents:
        by.setdefault((a["request"], a["line"], a["state"]), []).append(a["error_frames"])
    for (_, line, state), errs in by.items():
        worst = max(errs, key=abs)
        each = " ".join(f"{e:+.1f}" for e in errs)
        out.print(f"  line {line}: {state}: {len(errs)} accent(s), worst {worst:+.2f} frames "
                  f"from its beat ({each})", highlight=False)
    if plan.accents:
        within = sum(abs(a["error_frames"]) <= 1.0 for a in plan.accents)
        out.print(f"  {within}/{len(plan.accents)} accents within one frame of their beat",
                  highlight=False)


@click.command("check")
@click.argument("score", type=INPUT_FILE)
@json_option("Write the plan as JSON to stdout.")
@react_option("Notice each request at its time and take the next exit point (the seed's "
              "behaviour), instead of arriving on time.")
@strict_option("Treat warnings (lateness, limits, bake checks) as errors.")
@click.option("--no-bake", is_flag=True, help="Stop after the plan: skip baking and its timeline checks.")
@library_option()
def check(score, as_json, react, strict, no_bake, library_dirs):
    """Parse SCORE and resolve it into a plan of clip segments; bake it and check the timeline."""
    from sequencer.pipeline import resolve_score, with_bake_checks
    sc, library, plan = resolve_score(score, react=react, library_dirs=library_dirs)
    figures: dict = {}
    if not no_bake:
        plan = with_bake_checks(plan, library, figures)
    if as_json:
        from sequencer.cli.jsonout import SCHEMA  # the plan's keys, with a schema version
        sys.stdout.write(json.dumps({"schema": SCHEMA, **plan.to_json()}, indent=2) + "\n")
    else:
        _table(plan, sc.warnings)
        if figures:
            console().print(f"motion: fastest joint {figures['speed_m_s']:.1f} m/s, largest "
                            f"acceleration {figures['accel_m_s2']:.0f} m/s², skating on "
                            f"{figures['skate_ratio'] * 100:.1f}% of "
                            f"{figures['contact_frames']} contact frames", highlight=False)
    if strict and plan.warnings:
        raise LimitError(f"{len(plan.warnings)} warning(s) under --strict",
                         [Diagnostic(str(score), w.line, None, w.message) for w in plan.warnings])
