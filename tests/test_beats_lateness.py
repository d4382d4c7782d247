"""The beat search (sequencer.fsm.beats) does not make requests late: under ``sync beats``
no request starts more than a beat after its asked time, or after where the machine
starts it without the beat search when its route alone makes it later; lateness is
counted from the score's time (not from the frame the search moved the request to); a
request later than that gets a located warning saying why."""
from __future__ import annotations

import pytest

from sequencer import pipeline as P

TEMPO = 95.0
BEAT = 60.0 / TEMPO * 30        # frames

# eight swipes: slowing them to land their accents on the beat used to push the
# windmill after them 1.2 s late and the last windmill off the end of the plan
SWIPES = """title "swipes on the beat"
sync beats
tempo 95 offset 0.5s
end 0:15

0:00.00  toprock
0:02.50  windmill
0:05.00  swipe x 8
0:13.00  windmill
"""

# the windmill comes half a second after the toprock, which plays at least a cycle (2 s)
TOO_SOON = """title "too soon"
sync beats
tempo 95 offset 0.5s
end 0:06

0:00.00  toprock
0:00.50  windmill
0:03.00  toprock
"""


def plans(tmp_path, text):
    """(score, the plan under sync beats, the plan of the same score without it)."""
    lib = P.library_for()
    synced, plain = tmp_path / "synced.txt", tmp_path / "plain.txt"
    synced.write_text(text)
    plain.write_text(text.replace("sync beats\n", ""))
    score = P.score_for(synced, lib)
    return score, P.plan_for(score, lib), P.plan_for(P.score_for(plain, lib), lib)


@pytest.fixture(scope="module")
def swipes(tmp_path_factory):
    return plans(tmp_path_factory.mktemp("swipes"), SWIPES)


def test_no_request_starts_more_than_a_beat_after_its_time(swipes):
    score, synced, plain = swipes
    assert synced.accents, "the beat search ran"
    for asked, got, free in zip(score.requests, synced.requests, plain.requests):
        assert free.start_frame is not None
        assert got.start_frame is not None, f"{got.move} (line {got.line}) never starts"
        bound = max(asked.frame, free.start_frame) + BEAT
        assert got.start_frame <= bound, (got.move, got.line, got.start_frame - asked.frame)


def test_lateness_is_counted_from_the_scores_time(swipes):
    score, synced, _ = swipes
    for asked, got in zip(score.requests, synced.requests):
        assert got.requested_frame == asked.frame
        assert got.late_frames == got.start_frame - asked.frame
    # within a beat of its time an on-beat request is not reported late
    assert not any("late" in w.message for w in synced.warnings)


def test_a_request_its_route_makes_late_gets_a_located_warning(tmp_path):
    score, synced, plain = plans(tmp_path, TOO_SOON)
    free = plain.requests[1]
    assert free.late_frames > BEAT                       # the route alone is that late
    got = synced.requests[1]
    assert got.late_frames > BEAT and got.start_frame <= free.start_frame + BEAT
    (w,) = [w for w in synced.warnings if "late" in w.message
            and w.line == score.requests[1].line]
    assert w.message.startswith(f"windmill starts {got.late_frames / 30:.2f} s")
    assert f"its route alone starts it {free.late_frames / 30:.2f} s late" in w.message
