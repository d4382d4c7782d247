"""`sequence moves [--library DIR] [--sheet DIR]`: list the library; write contact sheets."""
from __future__ import annotations

import sys
from pathlib import Path

import click

from sequencer.cli.options import console, json_option, library_dir_option


def library_tables(library) -> list:
    """rich Tables: states, groups, bridges and limits of a MoveLibrary."""
    from rich.table import Table

    st = Table(title="states")
    numeric = ("frames", "fps", "speed default", "speed max", "rate limit", "crossfade",
               "entry frame")
    for c in ("state", "kind", "frames", "fps", "speed default", "speed max", "rate limit",
              "group", "exit frames", "description"):
        st.add_column(c, justify="right" if c in numeric else "left")
    for s in library.states.values():
        kind = s.kind + (" (from any)" if s.from_any else "") + ("" if s.requestable else " (internal)")
        if s.hold_frame is not None:
            kind += f" hold@{s.hold_frame}"
        st.add_row(s.name + (" *" if s.name == library.entry else ""), kind, str(s.frames),
                   f"{s.fps:g}", f"{s.speed_default:g}", f"{s.speed_max:g}",
                   f"{s.rate_cap:g}" + ("" if s.rate_limit is not None else " (=max)"),
                   s.group or "",
                   ", ".join(map(str, s.exit_frames)), s.description)
    st.caption = (f"* entry state; library at {library.fps} fps; rate limit: the physical "
                  "limit, at any skill (=max: speed max, by default)")

    gt = Table(title="groups")
    for c in ("group", "default", "variants", "description"):
        gt.add_column(c)
    for g in library.groups.values():
        gt.add_row(g.name, g.default, ", ".join(g.variants), g.description)

    bt = Table(title="bridges")
    for c in ("from", "to", "clip", "frames", "exit frames", "entry frame", "crossfade",
              "rate limit"):
        bt.add_column(c, justify="right" if c in numeric else "left")
    for b in library.bridges:
        cap = "" if b.is_direct else f"{library.bridge_cap(b):g}" + (
            "" if b.rate_limit is not None else " (ends)")
        bt.add_row(b.src, b.dst, b.clip or "(direct)", str(b.frames),
                   ", ".join(map(str, b.exit_frames)), str(b.entry_frame), str(b.crossfade_frames),
                   cap)
    bt.caption = "rate limit: the physical limit of the ramp ((ends): the lower of its ends')"

    yt = Table(title="layers")
    for c in ("layer", "clip", "frames", "weights", "ease", "description"):
        yt.add_column(c, justify="right" if c in ("frames", "ease") else "left")
    for y in library.layers.values():
        weights = ", ".join([f"{g} {w:g}" for g, w in y.weights.items()]
                            + [f"{j} {w:g}" for j, w in y.joints.items()])
        yt.add_row(y.name, y.clip, str(y.frames), weights, f"{y.ease_s:g} s", y.description)
    yt.caption = ("`with LAYER \\[for D]` or `layer LAYER` in a score: the clip over the move, "
                  "weighted per joint group (0: the move's own motion)")

    lt = Table(title="limits")
    for c in ("limit", "kind", "rule"):
        lt.add_column(c)
    for f in library.fatigue:
        lt.add_row(f.name, "fatigue", f"{f.state} longer than {f.max_continuous_s:g} s -> "
                                      f"{f.rest_state} for {f.rest_s:g} s, then back")
    if library.overspeed is not None:
        o = library.overspeed
        lt.add_row(o.name, "over-speed", f"above a state's speed max -> {o.bail_state}, "
                                         f"then by the bridges to {o.resume_state}")
    sk = library.skill
    lt.add_row("skill", "scaling", f"speed x s^{sk.speed_exp:g}, fatigue x s^{sk.fatigue_exp:g}, "
                                   f"s in [{sk.min_skill:g}, {sk.max_skill:g}]")
    lt.add_row("rate limits", "physical", _rate_rule(library))
    rt = Table(title="longest route")
    for c in ("from", "to", "seconds", "frames", "via"):
        rt.add_column(c, justify="right" if c in ("seconds", "frames") else "left")
    longest = longest_route_json(library)
    if longest is not None:
        rt.add_row(longest["from"], longest["to"], f"{longest['seconds']:.2f}",
                   str(longest["frames"]), " -> ".join(longest["via"]))
    requestable = sum(1 for s in library.states.values() if s.requestable)
    rt.caption = (f"{len(library.states)} moves ({requestable} requestable); the time from leaving "
                  "one to arriving in another, as the machine routes it (skill 1, default speeds)")
    return [st, gt, bt, yt, lt, rt]


def _rate_rule(library) -> str:
    """The limits table's line for the physical rate limits (docs/fsm.md)."""
    from sequencer.checks.motion import ACCEL_MAX, SPEED_MAX
    declared = sum(1 for s in library.states.values() if s.rate_limit is not None)
    bridges = [b for b in library.bridges if not b.is_direct]
    own = sum(1 for b in bridges if b.rate_limit is not None)
    return (f"any skill: every rate clamped to the rate limit (a speed above it warns); lint "
            f"11: <= {SPEED_MAX:g} m/s, {ACCEL_MAX:g} m/s². Declared by {declared}/"
            f"{len(library.states)} states (else speed max), {own}/{len(bridges)} bridges "
            f"(else the lower end's)")


def longest_route_json(library) -> dict | None:
    """The longest of the quickest routes between two requestable moves
    (sequencer.fsm.route.longest_route, at skill 1 and the library's fps)."""
    from sequencer.fsm.graph import Graph
    from sequencer.fsm.route import longest_route

    graph = Graph(library)
    route = longest_route(graph)
    if route is None:
        return None
    return {"from": route.src, "to": route.dst, "frames": route.after_frames,
            "seconds": round(route.after_frames / float(graph.fps), 6), "via": list(route.states)}


def library_json(library) -> dict:
    """The library as ``moves --json`` gives it."""
    return {"entry": library.entry, "fps": library.fps,
            "states": list(library.states.values()), "groups": list(library.groups.values()),
            "bridges": list(library.bridges), "layers": list(library.layers.values()),
            "limits": {"fatigue": list(library.fatigue), "overspeed": library.overspeed,
                       "skill": library.skill},
            "longest_route": longest_route_json(library)}


@click.command("moves")
@library_dir_option()
@click.option("--sheet", "sheet_dir", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="write a contact sheet per clip (8 stills) into this folder")
@click.option("--stick", is_flag=True, help="draw matplotlib stick figures instead of rendering")
@json_option("Write the library as JSON to stdout: entry, fps, states, groups, bridges, "
             "layers, limits, longest_route (schema in sequencer/cli/jsonout.py); messages go to stderr.")
def moves(library_dir: Path | None, sheet_dir: Path | None, stick: bool, as_json: bool = False) -> None:
    """List the move library's states, groups, bridges, layers and limits, and its longest route."""
    from sequencer.cli.lint import open_library

    library, skeleton, _ = open_library(library_dir)
    if as_json:
        from rich.console import Console
        from sequencer.cli.jsonout import emit
        emit("moves", library_json(library))
        out = Console(stderr=True)
    else:
        out = console()
        for t in library_tables(library):
            out.print(t)
    if sheet_dir is None:
        return
    if stick:  # matplotlib stick figures, with the measured contacts marked
        from sequencer.authoring.sheet import contact_sheet
    else:      # the real renderer: the dancer, the stage, a fixed camera
        from sequencer.render.sheet import clip_sheet

        def contact_sheet(clip, skeleton, path, n):  # labelled as the library names the clip
            b = next((b for b in library.bridges if b.clip == clip.name), None)
            s = next((s for s in library.states.values() if s.clip == clip.name), None)
            return clip_sheet(clip, skeleton, path, n=n, kind="bridge" if b else "move",
                              state=f"{b.src}->{b.dst}" if b else (s.name if s else None))
    from sequencer.checks.lint import load_available_clips

    clips = load_available_clips(library)
    wanted = [s.clip for s in library.states.values()] + [b.clip for b in library.bridges if b.clip]
    missing = [n for n in dict.fromkeys(wanted) if n not in clips]
    sheet_dir.mkdir(parents=True, exist_ok=True)
    for name in dict.fromkeys(wanted):
        if name in clips:
            path = sheet_dir / f"{name}.png"
            contact_sheet(clips[name], skeleton, path, n=8)
            out.print(f"wrote {path}", highlight=False)
    if missing:
        out.print(f"[red]no built clip for: {', '.join(missing)} (run `make clips`)[/red]")
        sys.exit(1)
