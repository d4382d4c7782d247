"""`sequence check SCORE`: parse a score, resolve it through the state machine, show the plan."""
from __future__ import annotations

import json
import sys

import click

from ..errors import Diagnostic, LimitError, SequencerError

__all__ = ["check", "plan_for_score"]


def plan_for_score(path: str, react: bool = False):
    """(score, library, plan) for a score file: parse, then resolve (sequencer.fsm)."""
    from ..fsm import resolve
    from ..library import load_library
    try:
        from ..score import load_score
    except ModuleNotFoundError as e:  # the parser lands separately
        raise SequencerError(f"the score parser is not available ({e})") from None
    library = load_library()
    score = load_score(path, library_names=library.requestable_names,
                       group_defaults=library.group_defaults, one_shots=library.one_shots,
                       max_speeds=library.max_speeds)
    return score, library, resolve(score, library, react=react)


def bake_check_warnings(score, library, plan) -> list:
    """HOOK (bake checks): the baker's timeline checks add their warnings here.

    Returns a list of PlanWarning-like objects (``message``, ``line``). The bake stage
    (sequencer.bake / sequencer.bakecheck) fills this in; ``--strict`` turns them, like
    the plan's own warnings, into an error.
    """
    return []


def _table(plan, score_warnings) -> None:
    from rich.console import Console
    from rich.table import Table
    console = Console() if sys.stdout.isatty() else Console(width=200)
    title = plan.title or "plan"
    t = Table(title=f"{title}: {plan.frames} frames at {plan.fps} fps ({plan.frames / plan.fps:.2f} s), "
                    f"{plan.mode} mode, skill {plan.skill:g}")
    for col in ("time", "frames", "state", "clip", "kind", "cause", "reason"):
        t.add_column(col, overflow="fold")
    for s in plan.segments:
        cause = s.cause + (f" ({s.limit})" if s.limit else "")
        t.add_row(f"{s.start_frame / plan.fps:7.2f}s", f"{s.start_frame}-{s.end_frame}", s.state,
                  s.clip, s.kind, cause, s.reason)
    console.print(t)
    ws = list(score_warnings) + list(plan.warnings)
    for w in ws:
        where = f"line {w.line}: " if getattr(w, "line", None) is not None else ""
        console.print(f"[yellow]warning[/yellow]: {where}{w.message}", highlight=False)


@click.command("check")
@click.argument("score", type=click.Path(dir_okay=False))
@click.option("--json", "as_json", is_flag=True, help="Write the plan as JSON to stdout.")
@click.option("--react", is_flag=True,
              help="Notice each request at its time and take the next exit point (the seed's "
                   "behaviour), instead of arriving on time.")
@click.option("--strict", is_flag=True, help="Treat warnings (lateness, limits, bake checks) as errors.")
def check(score, as_json, react, strict):
    """Parse SCORE and resolve it into a plan of clip segments."""
    sc, library, plan = plan_for_score(score, react=react)
    score_warnings = list(getattr(sc, "warnings", []) or [])
    extra = bake_check_warnings(sc, library, plan)  # HOOK: bake checks (see above)
    if extra:
        from dataclasses import replace
        plan = replace(plan, warnings=tuple(plan.warnings) + tuple(extra))
    if as_json:
        sys.stdout.write(json.dumps(plan.to_json(), indent=2) + "\n")
    else:
        _table(plan, score_warnings)
    if strict and plan.warnings:
        raise LimitError(f"{len(plan.warnings)} warning(s) under --strict",
                         [Diagnostic(str(score), w.line, None, w.message) for w in plan.warnings])
