"""`sequence plot SCORE -o plot.png`: the resolved plan as a timeline picture."""
from __future__ import annotations

from pathlib import Path

import click

from sequencer.cli.options import INPUT_FILE, library_option, out_option, react_option


@click.command("plot")
@click.argument("score", type=INPUT_FILE)
@out_option(help="PNG to write (default renders/<score stem>-plan.png)")
@react_option()
@library_option()
def plot(score: Path, out: Path | None, react: bool, library_dirs) -> None:
    """Draw the plan of SCORE: move, bridge and camera-shot lanes, limits, fatigue, request timing."""
    from sequencer.pipeline import library_for, plan_for, score_for
    from sequencer.render.plot import plot_plan

    out = out or Path("renders") / f"{score.stem}-plan.png"
    if out.suffix.lower() != ".png":
        raise click.BadParameter("the plot must be a .png", param_hint="-o")
    lib = library_for(library_dirs)
    sc = score_for(score, lib)
    plan = plan_for(sc, lib, react=react)
    fat = lib.fatigue[0] if lib.fatigue else None
    limit_s = fat.max_continuous_s * sc.skill ** lib.skill.fatigue_exp if fat else None
    plot_plan(plan, out, title=sc.title or score.stem, fatigue_state=fat.state if fat else None,
              fatigue_limit_s=limit_s)
    click.echo(f"wrote {out}")
