"""The `sequence` command line: one click group; each command lives in sequencer/commands/.

Commands are imported lazily so that `sequence check` never loads the GL stack. A
``SequencerError`` (bad input) is printed without a traceback and exits with status 2.
"""
from __future__ import annotations

import importlib
import sys

import click

from .errors import SequencerError

# command name -> "module:attribute" under sequencer.commands
COMMANDS = {
    "check": "sequencer.commands.check:check",
    "bake": "sequencer.commands.bake:bake",
    "export": "sequencer.commands.export:export",
    "moves": "sequencer.commands.moves:moves",
    "lint": "sequencer.commands.lint:lint",
    "render": "sequencer.commands.render:render",
    "reel": "sequencer.commands.reel:reel",
    "plot": "sequencer.commands.plot:plot",
    "import": "sequencer.commands.mocap:import_take",
    "loop": "sequencer.commands.mocap:loop",
    "blendpoints": "sequencer.commands.mocap:blendpoints",
    "bridge": "sequencer.commands.mocap:bridge",
}


class LazyGroup(click.Group):
    def list_commands(self, ctx):
        out = []
        for name, target in COMMANDS.items():
            if importlib.util.find_spec(target.split(":")[0]) is not None:
                out.append(name)
        return sorted(out)

    def get_command(self, ctx, name):
        target = COMMANDS.get(name)
        if target is None:
            return None
        mod, attr = target.split(":")
        try:
            return getattr(importlib.import_module(mod), attr)
        except ModuleNotFoundError as e:
            if e.name == mod:
                return None
            raise


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="sequencer")
def cli():
    """sequencer: turn breakdance scores into pose timelines and video."""


def main(argv=None) -> None:
    from . import interrupt
    interrupt.install()  # Ctrl-C and SIGTERM: clean up, exit 130
    try:
        cli.main(args=argv, prog_name="sequence", standalone_mode=False)
    except SequencerError as e:
        click.echo(e.format(), err=True)
        sys.exit(e.exit_code)
    except click.exceptions.Abort:
        click.echo("interrupted", err=True)
        sys.exit(130)
    except KeyboardInterrupt:
        click.echo("interrupted", err=True)
        sys.exit(130)
    except click.ClickException as e:
        e.show()
        sys.exit(2 if e.exit_code == 2 else e.exit_code)
    except click.exceptions.Exit as e:
        sys.exit(e.exit_code)


if __name__ == "__main__":
    main()
