"""`sequence import | loop | blendpoints | bridge`: bring mocap into a user library.

The user library (a folder: ``library.toml`` + ``clips/built/``) is sequencer.library.user;
names given to these commands are looked up there first, then in the built-in library.
"""
from __future__ import annotations

from pathlib import Path

import click

from sequencer.cli.options import INPUT_FILE, user_library_option
from sequencer.core.errors import AssetError
from sequencer.library.user import (add_bridge, add_state, manifest_path, resolve_clip,
                                    save_user_clip)

__all__ = ["import_take", "loop", "blendpoints", "bridge"]


# ----------------------------------------------------------------------------- commands
UP_AXES = ["Y", "Z", "X", "+Y", "+Z", "+X", "-Y", "-Z", "-X"]


def _made_dirs(library_dir: Path) -> list[Path]:
    """The folders an import would create (library, clips, clips/built), missing now."""
    return [d for d in (library_dir, library_dir / "clips", library_dir / "clips" / "built")
            if not d.exists()]


def _remove_empty(dirs: list[Path]) -> None:
    """Remove the folders a failed import created, deepest first, if they are empty."""
    for d in reversed(dirs):
        try:
            d.rmdir()
        except OSError:
            pass


@click.command("import")
@click.argument("take", type=INPUT_FILE)
@click.option("--as", "name", required=True, help="name of the new move")
@click.option("--map", "map_path", type=INPUT_FILE,
              help="joint map TOML ([map] generic = \"source\"); it always wins over the "
                   "built-in maps and the name guess")
@user_library_option()
@click.option("--fps", type=float, default=30.0, show_default=True, help="resample to this rate")
@click.option("--up", "up_axis", type=click.Choice(UP_AXES, case_sensitive=False),
              default=None, help="force the take's up axis, e.g. y or -Z (default: detected)")
@click.option("--scale", type=click.FloatRange(min=0.0, min_open=True, max=1e6), default=None,
              help="metres per unit of the take (0.01 for centimetres; default: detected "
                   "from the standing height)")
@click.option("--report", "report_sheet", is_flag=True,
              help="write a contact sheet of the retargeted take beside the source's own "
                   "skeleton: LIBRARY/reports/NAME.png")
@click.option("--shadow", is_flag=True, help="allow a built-in move's name (the user's move replaces it)")
def import_take(take, name, map_path, library_dir, fps, up_axis, scale, report_sheet, shadow):
    """Retarget a BVH (or FBX) TAKE onto the generic skeleton and add it as a move.

    Every import is measured on arrival (standing height, motion, bone lengths, floor,
    speed and acceleration): the figures are printed, and an implausible take is refused
    (exit status 2) with what was measured and what to try (--up, --map, --scale)."""
    from sequencer.core.validate import check_clip_fps
    from sequencer.library.names import check_move_name
    name = check_move_name(name, library_dir, allow_shadow=shadow)   # hardening N1
    fps = check_clip_fps(fps, "--fps", None)                          # hardening I1
    from sequencer.core.clip import Clip
    from sequencer.core.skeleton import load_skeleton
    from sequencer.mocap.retarget import load_take, retarget
    sk = load_skeleton()
    src = load_take(take)
    clip, report = retarget(src, sk, user_map=map_path, fps=fps, name=name, up_axis=up_axis,
                            scale=scale, check=True)
    for line in report.lines():
        click.echo(line)
    if clip.num_frames < 3:
        raise AssetError(f"{take}: only {clip.num_frames} frames; a move needs at least 3")
    created = _made_dirs(Path(library_dir))
    try:
        out = save_user_clip(library_dir, Clip(name, clip.rotations, clip.root_translation, clip.fps,
                                               contacts=clip.contacts,
                                               exit_frames=(clip.num_frames - 1,)))
        add_state(library_dir, name, "oneshot", clip.num_frames - 1, clip.fps,
                  description=f"imported from {take.name}")
    except BaseException:
        _remove_empty(created)
        raise
    click.echo(f"wrote {out} ({clip.num_frames} frames at {clip.fps:g} fps) and state {name!r} "
               f"in {manifest_path(library_dir)}")
    if report_sheet:
        from sequencer.mocap.sheet import import_sheet
        sheet = import_sheet(src, clip, report, sk, Path(library_dir) / "reports" / f"{name}.png")
        click.echo(f"wrote {sheet} (the source above, the retargeted take below)")


@click.command("loop")
@click.argument("name")
@click.option("--cycles", type=click.IntRange(1, 64), default=1, show_default=True,
              help="the loop holds this many periods of the motion")
@click.option("--min", "min_frames", type=click.IntRange(2), default=None,
              help="shortest period (frames)")
@click.option("--max", "max_frames", type=click.IntRange(2), default=None,
              help="longest period (frames)")
@click.option("--start", "first", type=click.IntRange(0), default=0, show_default=True,
              help="search from this frame of the take")
@click.option("--end", "last", type=click.IntRange(0), default=None,
              help="search up to this frame (default: the last)")
@click.option("--as", "as_name", default=None, help="add the loop to the library under this name")
@click.option("--keys", "keys_path", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="also write the loop as a clip key file (every frame a key; an existing "
                   "file's sweeps, impacts and grounding settings are kept)")
@user_library_option()
@click.option("--shadow", is_flag=True, help="allow a built-in move's name (the user's move replaces it)")
def loop(name, cycles, min_frames, max_frames, first, last, as_name, keys_path, library_dir,
         shadow):
    """Find the best loop window in move NAME: seam error and per-cycle root delta."""
    if as_name is not None:                                           # hardening N2
        from sequencer.library.names import check_move_name
        check_move_name(as_name, library_dir, allow_shadow=shadow)
    from sequencer.mocap.motion import find_loop
    from sequencer.core.skeleton import load_skeleton
    sk = load_skeleton()
    clip, _ = resolve_clip(name, library_dir)
    if first >= clip.num_frames or (last is not None and last <= first):
        raise click.BadParameter(f"--start {first} / --end {last}: not a frame range of "
                                 f"{name}'s {clip.num_frames} frames", param_hint="'--start'")
    span = (min(last, clip.num_frames - 1) if last is not None else clip.num_frames - 1) - first
    lo = min_frames or max(4, int(round(0.4 * clip.fps)))
    hi = max_frames or max(lo, min(int(round(3.0 * clip.fps)), span // cycles))
    if lo > hi:
        raise click.BadParameter(f"--min {lo} is above --max {hi}", param_hint="'--min'")
    res = find_loop(clip, sk, lo, hi, cycles=cycles, name=as_name or f"{name}.loop",
                    first=first, last=last)
    click.echo(f"loop of {name}: frames {res.start}..{res.start + res.length} "
               f"({res.length} frames, {res.length / clip.fps:.3f} s, {cycles} cycle(s))")
    click.echo(f"  seam error {res.seam_error_m * 100:.2f} cm (pose+velocity), "
               f"largest seam jump after closing {res.seam_jump_m * 100:.2f} cm")
    ct = res.cycle_translation
    click.echo(f"  per-cycle root delta: yaw {res.cycle_yaw_deg:+.2f} deg, "
               f"translation ({ct[0]:+.3f}, {ct[2]:+.3f}) m on the floor")
    if keys_path is not None:
        from sequencer.mocap.keys import write_loop_keys
        head = [f"{as_name or name}: a loop cut by `sequence loop {name} --start {first}"
                + (f" --end {last}" if last is not None else "")
                + f" --min {lo} --max {hi} --keys {keys_path.name}`",
                f"from frames {res.start}..{res.start + res.length} of {name} "
                f"({clip.num_frames} frames at {clip.fps:g} fps); every frame is a key."]
        click.echo(f"wrote {write_loop_keys(res.clip, sk, keys_path, head)}")
    if as_name:
        out = save_user_clip(library_dir, res.clip, as_name)
        add_state(library_dir, as_name, "loop", res.length, clip.fps, exit_frames=[0],
                  description=f"loop cut from {name}")
        click.echo(f"wrote {out} and state {as_name!r} in {manifest_path(library_dir)}")


@click.command("blendpoints")
@click.argument("a")
@click.argument("b")
@click.option("-k", "count", type=click.IntRange(1, 1000), default=5, show_default=True, help="how many to list")
@user_library_option()
def blendpoints(a, b, count, library_dir):
    """List the frame pairs where A's pose is closest to B's, after floor alignment."""
    from sequencer.mocap.motion import blend_points
    from sequencer.core.skeleton import load_skeleton
    sk = load_skeleton()
    ca, _ = resolve_clip(a, library_dir)
    cb, _ = resolve_clip(b, library_dir)
    pts = blend_points(ca, cb, sk, k=count)
    click.echo(f"{'rank':>4}  {a + ' frame':>16}  {b + ' frame':>16}  distance cm")
    for i, p in enumerate(pts, 1):
        click.echo(f"{i:>4}  {p.frame_a:>16}  {p.frame_b:>16}  {p.distance_m * 100:10.2f}")


@click.command("bridge")
@click.argument("a")
@click.argument("b")
@click.option("--frames", type=click.IntRange(1, 10000), default=None,
              help="bridge length (default 0.5 s)")
@user_library_option()
def bridge(a, b, frames, library_dir):
    """Build a bridge clip from A to B at their best blend point and add it to the library."""
    from sequencer.mocap.motion import blend_points, build_bridge
    from sequencer.core.skeleton import load_skeleton
    sk = load_skeleton()
    lib = library_dir
    ca, sa = resolve_clip(a, lib)
    cb, sb = resolve_clip(b, lib)
    exits = None
    if sa and sa.get("exit_frames") and sa.get("kind") == "loop" and sa.get("builtin"):
        exits = sa["exit_frames"]
    n_a = ca.num_frames if ca.loop else ca.num_frames - 1
    n_b = cb.num_frames if cb.loop else cb.num_frames - 1
    # a one-shot is entered near its start and left near its end, so that a bridge in and
    # a bridge out never cut the take down to nothing: the first / last third of it
    frames_a = exits if exits else (range(n_a) if ca.loop else range(max(0, (2 * n_a) // 3), n_a + 1))
    frames_b = range(n_b) if cb.loop else range(0, max(1, n_b // 3))
    best = blend_points(ca, cb, sk, k=1, frames_a=frames_a, frames_b=frames_b)[0]
    name = f"{a}.to.{b}"
    br = build_bridge(ca, best.frame_a, cb, best.frame_b, sk, frames=frames, name=name)
    out = save_user_clip(lib, br, name)
    add_bridge(lib, a, b, name, br.num_frames - 1, best.frame_a, best.frame_b, br.fps)
    held = ", ".join(sorted(br.contacts)) or "none"
    click.echo(f"bridge {a} frame {best.frame_a} -> {b} frame {best.frame_b} "
               f"(distance {best.distance_m * 100:.2f} cm), {br.num_frames - 1} frames, "
               f"held contacts: {held}")
    click.echo(f"wrote {out} and bridge {a}->{b} in {manifest_path(lib)}")
