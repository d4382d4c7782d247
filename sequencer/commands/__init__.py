"""CLI commands, one module per family (see sequencer.cli)."""
