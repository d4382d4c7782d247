"""The pipeline, stage by stage: parse → Score → resolve → Plan → bake → Timeline.

Each function takes the previous stage's data and returns the next one; the CLI stops
after whichever stage a command needs (``check`` after the plan and its bake checks,
``plot`` after the plan, ``bake``/``export``/``render`` after the timeline). Nothing here
imports the GL stack.
"""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from sequencer.core.errors import AssetError
from sequencer.library.manifest import MoveLibrary, load_library
from sequencer.core.skeleton import load_skeleton

__all__ = ["library_for", "score_for", "plan_for", "resolve_score", "timeline_for_plan",
           "timeline_for_score", "load_any_timeline", "with_bake_checks", "timeline_exemptions"]


def library_for(library_dirs=None) -> MoveLibrary:
    """The built-in library plus user libraries (folders holding a library.toml)."""
    extra = []
    for d in library_dirs or ():
        m = Path(d) / "library.toml"
        if not m.exists():
            raise AssetError(f"{d}: no library.toml in this user library folder")
        extra.append(m)
    return load_library(extra=extra or None)


def score_for(path, library: MoveLibrary):
    """Parse a score with the library's names (for suggestions and group defaults)."""
    from sequencer.score import load_score
    return load_score(path, library.requestable_names, library.group_defaults,
                      one_shots=library.one_shots, max_speeds=library.max_speeds,
                      layer_names=list(library.layers))


def plan_for(score, library: MoveLibrary, react: bool = False):
    """Resolve a Score into a Plan with the state machine."""
    from sequencer.fsm import resolve
    return resolve(score, library, react=react)


def resolve_score(path, react: bool = False, library_dirs=None):
    """Score file → (Score, MoveLibrary, Plan): the library, parse, resolve."""
    library = library_for(library_dirs)
    score = score_for(path, library)
    return score, library, plan_for(score, library, react=react)


def timeline_for_plan(plan, library: MoveLibrary):
    """Bake a plan with the library's clips (user libraries' clips included)."""
    from sequencer.bake.baker import bake
    return bake(plan, library.load_clips(), load_skeleton())


def timeline_for_score(path, react: bool = False, library_dirs=None):
    """Score file → Timeline (parse, resolve, bake)."""
    _, library, plan = resolve_score(path, react=react, library_dirs=library_dirs)
    return timeline_for_plan(plan, library)


def with_bake_checks(plan, library: MoveLibrary, figures: dict | None = None, timeline=None):
    """The plan with the baked timeline's checks (sequencer.checks.timeline) added to its
    warnings, each as ``bake check: <message>`` (``--strict`` treats them like the plan's).
    ``figures``, when given, is filled with the take's motion figures: speed_m_s,
    accel_m_s2, skate_ratio, contact_frames (``checks.timeline.timeline_figures``).
    ``timeline``, when given, is this plan's bake (``timeline_for_plan(plan, library)``)
    that the caller already has: it is checked instead of baking the plan again."""
    from sequencer.checks.timeline import check_timeline, timeline_figures
    from sequencer.core.plan import PlanWarning
    tl = timeline_for_plan(plan, library) if timeline is None else timeline
    if plan.layers or plan.looks:      # what the bake did with them (bake/overlays.py)
        from sequencer.bake.overlays import held_off_warnings
        plan = replace(plan, layers=tl.plan.layers, looks=tl.plan.looks,
                       warnings=tuple(plan.warnings) + held_off_warnings(tl.plan))
    exempt = timeline_exemptions(plan, library)
    issues = check_timeline(tl, exempt=exempt)
    if figures is not None:
        v, a, sk = timeline_figures(tl, exempt)
        figures.update(speed_m_s=v, accel_m_s2=a, skate_ratio=sk.ratio,
                       contact_frames=sk.contact_frames)
    if not issues:
        return plan
    extra = tuple(PlanWarning(f"bake check: {i.message}", None) for i in issues)
    return replace(plan, warnings=tuple(plan.warnings) + extra)


def timeline_exemptions(plan, library: MoveLibrary):
    """The impact frames and sweeps the plan's clips declare (their key files, next to the
    built clips), per timeline frame: (impact (F,) bool, sweep effector -> (F,) bool)."""
    from sequencer.bake.baker import shown_clip_frames
    from sequencer.checks.motion import load_exemptions, timeline_masks
    ex = {}
    for d in [library.clip_dir, *library.user_clip_dirs]:
        if d is not None:
            for name, e in load_exemptions(Path(d).parent / "keys").items():
                ex.setdefault(name, e)
    return timeline_masks(int(plan.frames), shown_clip_frames(plan, library.load_clips()), ex)


def load_any_timeline(path, react: bool = False, library_dirs=None):
    """A .npz timeline as it is, or anything else as a score to bake."""
    from sequencer.core.timeline import load_timeline
    p = Path(path)
    if p.suffix.lower() == ".npz":
        return load_timeline(p)
    return timeline_for_score(p, react=react, library_dirs=library_dirs)
