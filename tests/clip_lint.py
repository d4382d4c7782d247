"""The linter over a few built clips, for the move tests (test_vocab_*)."""
from __future__ import annotations


def lint_clips(library, sk, names):
    """The linter's report over the named built clips, with the key files' declared
    impacts and sweeps (what `sequence lint` measures for those clips)."""
    from sequencer.authoring.build import BUILT_DIR, KEYS_DIR
    from sequencer.checks import motion as MO
    from sequencer.checks.lint import lint_library
    from sequencer.core.clip import load_clip
    clips = {n: load_clip(BUILT_DIR / f"{n}.npz") for n in names}
    return lint_library(library, clips, sk, exemptions=MO.load_exemptions(KEYS_DIR))
