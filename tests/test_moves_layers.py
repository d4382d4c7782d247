"""`sequence moves` lists the library's layers (the upper-body clips a score can put over a
move with `with LAYER` or `layer LAYER`), in its tables and in --json."""
from __future__ import annotations

import json

from click.testing import CliRunner

from sequencer.cli.moves import moves


def test_moves_lists_every_layer_with_its_weights(library):
    out = CliRunner().invoke(moves, [], terminal_width=400)
    assert out.exit_code == 0, out.output
    assert "layers" in out.output and "with LAYER [for D]" in out.output
    assert library.layers, "the built-in library has layers"
    for layer in library.layers.values():
        row = next(line for line in out.output.splitlines() if f" {layer.name} " in line
                   and f" {layer.clip} " in line)
        for group, weight in layer.weights.items():
            assert f"{group} {weight:g}" in row, (layer.name, row)


def test_moves_json_has_the_layers(library):
    out = CliRunner().invoke(moves, ["--json"])
    assert out.exit_code == 0
    got = {y["name"]: y for y in json.loads(out.stdout)["layers"]}
    assert set(got) == set(library.layers)
    for name, layer in library.layers.items():
        assert got[name]["clip"] == layer.clip and got[name]["weights"] == dict(layer.weights)
