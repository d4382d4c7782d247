"""Tests for the score parser: one behaviour per test."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from sequencer.core.errors import Diagnostic, ScoreError, ScoreSyntaxError, UnknownMoveError
from sequencer.score import (
    BUILTIN_GROUP_DEFAULTS, BUILTIN_MOVES, BUILTIN_ONE_SHOTS, MAX_CYCLES, MAX_DURATION_S, MAX_ERRORS,
    MAX_REQUESTS, MAX_SCORE_BYTES, Request, Score, format_time, load_score, parse_score,
)

SCORES = Path(__file__).resolve().parent.parent / "scores"
DOCS = Path(__file__).resolve().parent.parent / "docs" / "score-format.md"

ISSUE_EXAMPLE = """\
# a comment
title "Cypher, round one"
fps 30                      # 24, 25, 30, 50 or 60; default 30
tempo 120                   # optional: lets times be written in bars and beats (4/4)
skill 0.9                   # optional: dancer skill, scales speeds and limits
end 0:40                    # optional: otherwise the last request decides the length

0:00     toprock
0:04.5   windmill for 4s
+4s      headspin.glide            # relative to the previous request's time
0:14     headspin.drill speed 1.3
0:22     swipe x3                  # three cycles
bar 14   freeze.chair hold 2s      # needs tempo; "bar 14 beat 3" also works
f1200    toprock                   # an absolute frame number
"""


def parse(text: str, **kw) -> Score:
    return parse_score(text, "t.txt", **kw)


def errors_of(text: str, **kw) -> list[Diagnostic]:
    with pytest.raises(ScoreError) as info:
        parse(text, **kw)
    return [d for d in info.value.diagnostics if d.severity == "error"]


def one_error(text: str, **kw) -> Diagnostic:
    errs = errors_of(text, **kw)
    assert len(errs) == 1, [e.format() for e in errs]
    return errs[0]


def only_request(text: str, **kw) -> Request:
    score = parse(text, **kw)
    assert len(score.requests) == 1
    return score.requests[0]


def time_of(time_text: str, header: str = "tempo 120\n") -> float:
    return only_request(f"{header}{time_text} toprock\n").time_s


# --- the issue's example -------------------------------------------------------------

def test_issue_example_parses_to_the_documented_values():
    score = parse(ISSUE_EXAMPLE)
    assert (score.title, score.fps, score.tempo_bpm, score.skill, score.end_s) == (
        "Cypher, round one", 30, 120.0, 0.9, 40.0)
    got = [(r.time_s, r.frame, r.move, r.state) for r in score.requests]
    assert got == [
        (0.0, 0, "toprock", "toprock"),
        (4.5, 135, "windmill", "windmill"),
        (8.5, 255, "headspin.glide", "headspin.glide"),
        (14.0, 420, "headspin.drill", "headspin.drill"),
        (22.0, 660, "swipe", "swipe"),
        (26.0, 780, "freeze.chair", "freeze.chair"),
        (40.0, 1200, "toprock", "toprock"),
    ]
    assert score.requests[1].for_s == 4.0
    assert score.requests[3].speed == 1.3
    assert score.requests[4].cycles == 3
    assert score.requests[5].hold_s == 2.0
    assert score.warnings == ()


def test_request_records_its_source_span():
    r = only_request("0:00   windmill  for 4s   # c\n")
    assert (r.line, r.col, r.length, r.move_col) == (1, 1, len("0:00   windmill  for 4s"), 8)
    assert r.time_text == "0:00"
    assert r.source_line == "0:00   windmill  for 4s   # c"


def test_requests_keep_file_order_and_index():
    score = parse("0:05 swipe\n0:01 windmill\n")
    assert [r.move for r in score.requests] == ["swipe", "windmill"]
    assert [r.index for r in score.requests] == [0, 1]


def test_defaults_when_no_directives():
    score = parse("0:00 toprock\n")
    assert (score.title, score.fps, score.tempo_bpm, score.skill, score.end_s) == (
        None, 30, None, 1.0, None)
    assert score.end_frame is None


def test_end_frame_uses_fps():
    assert parse("fps 25\nend 0:10\n0:00 toprock\n").end_frame == 250


# --- times ---------------------------------------------------------------------------

@pytest.mark.parametrize("text, seconds", [
    ("0:00", 0.0), ("0:04.5", 4.5), ("1:05", 65.0), ("12:00.25", 720.25),
    ("1:02:03", 3723.0), ("1:02:03.5", 3723.5),
])
def test_clock_times(text, seconds):
    assert time_of(text) == seconds


@pytest.mark.parametrize("text, seconds", [
    ("12.5s", 12.5), ("12.5", 12.5), ("12", 12.0), ("3s", 3.0), ("500ms", 0.5), (".5", 0.5),
])
def test_seconds_times(text, seconds):
    assert time_of(text) == seconds


def test_frame_time_is_frame_over_fps():
    r = only_request("fps 24\nf900 toprock\n")
    assert (r.time_s, r.frame) == (900 / 24, 900)


def test_bar_one_beat_one_is_zero():
    assert time_of("bar 1 beat 1") == 0.0


def test_bar_times_are_one_based_four_four():
    assert time_of("bar 14") == 13 * 4 * 0.5
    assert time_of("bar 14 beat 3") == (13 * 4 + 2) * 0.5


def test_fractional_beat_is_the_and():
    assert time_of("bar 2 beat 2.5") == (4 + 1.5) * 0.5


def test_relative_time_adds_to_previous_request():
    score = parse("tempo 120\n0:10 toprock\n+2s windmill\n+1 bar swipe\n+2 beats flare\n"
                  "+f30 toprock\n+500ms windmill\n+ 1s swipe\n")
    assert [r.time_s for r in score.requests] == [10.0, 12.0, 14.0, 15.0, 16.0, 16.5, 17.5]


def test_relative_time_of_first_request_counts_from_zero():
    assert time_of("+3s") == 3.0


def test_relative_time_follows_file_order_not_time_order():
    score = parse("0:10 toprock\n0:02 windmill\n+1s swipe\n")
    assert score.requests[2].time_s == 3.0


def test_attached_bar_units_in_relative_time():
    score = parse("tempo 60\n0:00 toprock\n+2bars windmill\n")
    assert score.requests[1].time_s == 8.0


def test_frame_rounds_half_up():
    # floor(t * fps + 0.5): 1.5 -> 2 and 4.5 -> 5 (Python's round() would give 4)
    assert only_request("fps 24\n0.0625 toprock\n").frame == 2  # 1/16 s * 24 = 1.5
    assert only_request("fps 24\n0.1875 toprock\n").frame == 5  # 3/16 s * 24 = 4.5


def test_time_text_keeps_what_was_written():
    assert only_request("tempo 120\nbar 3 beat 2 toprock\n").time_text == "bar 3 beat 2"


# --- durations and options ------------------------------------------------------------

@pytest.mark.parametrize("text, seconds", [
    ("4s", 4.0), ("1.5s", 1.5), ("500ms", 0.5), ("4", 4.0), ("f30", 1.0), ("1:30", 90.0),
    ("2 bars", 4.0), ("1 bar", 2.0), ("3 beats", 1.5), ("1 beat", 0.5), ("2bars", 4.0),
    ("3beats", 1.5),
])
def test_for_lengths(text, seconds):
    assert only_request(f"tempo 120\n0:00 windmill for {text}\n").for_s == seconds


def test_hold_length():
    assert only_request("0:00 freeze.chair hold 2s\n").hold_s == 2.0


@pytest.mark.parametrize("text", ["x3", "x 3"])
def test_cycles_attached_or_spaced(text):
    assert only_request(f"0:00 swipe {text}\n").cycles == 3


@pytest.mark.parametrize("text", ["speed 1.3", "@1.3", "@ 1.3"])
def test_speed_forms(text):
    assert only_request(f"0:00 windmill {text}\n").speed == 1.3


def test_options_in_any_order():
    r = only_request("0:00 windmill speed 1.2 for 3s\n")
    assert (r.speed, r.for_s) == (1.2, 3.0)


def test_bare_group_name_resolves_to_default_variant():
    r = only_request("0:00 headspin\n")
    assert (r.move, r.state) == ("headspin", "headspin.tick")


def test_every_builtin_group_resolves():
    for group, state in BUILTIN_GROUP_DEFAULTS.items():
        assert only_request(f"0:00 {group}\n").state == state


def test_user_library_names_are_accepted():
    r = only_request("0:00 airflare\n", move_names=set(BUILTIN_MOVES) | {"airflare"})
    assert r.state == "airflare"


def test_user_group_defaults_are_used():
    r = only_request("0:00 spin\n", move_names={"spin.fast"},
                     group_defaults={"spin": "spin.fast"})
    assert (r.move, r.state) == ("spin", "spin.fast")


def test_drop_is_not_requestable():
    assert one_error("0:00 drop\n").message.startswith("unknown move 'drop'")


# --- whitespace, encodings, comments -------------------------------------------------

def test_crlf_lf_and_cr_line_ends_give_the_same_score():
    lf = parse("fps 25\n0:00 toprock\n0:02 windmill\n")
    crlf = parse("fps 25\r\n0:00 toprock\r\n0:02 windmill\r\n")
    cr = parse("fps 25\r0:00 toprock\r0:02 windmill\r")
    strip = lambda s: [(r.time_s, r.state, r.line) for r in s.requests]  # noqa: E731
    assert strip(lf) == strip(crlf) == strip(cr)


def test_tabs_and_trailing_spaces_are_accepted():
    r = only_request("0:00\twindmill\tfor 4s   \t\n")
    assert (r.for_s, r.move_col) == (4.0, 6)


def test_bom_is_dropped_and_columns_count_after_it():
    err = one_error("\ufeff0:00 windmil\n")
    assert (err.line, err.col) == (1, 6)


def test_bom_in_file_is_accepted(tmp_path):
    p = tmp_path / "bom.txt"
    p.write_bytes(b"\xef\xbb\xbftitle \"Caf\xc3\xa9\"\r\n0:00 toprock\r\n")
    assert load_score(p).title == "Café"


def test_unicode_title():
    assert parse('title "Кипер — 一回戦 🕺"\n0:00 toprock\n').title == "Кипер — 一回戦 🕺"


def test_hash_inside_title_is_not_a_comment():
    assert parse('title "Round #1" # comment\n0:00 toprock\n').title == "Round #1"


def test_title_escapes():
    assert parse('title "say \\"hi\\" \\\\o/"\n0:00 toprock\n').title == 'say "hi" \\o/'


def test_comment_without_space_before_it():
    assert only_request("0:00 toprock#comment\n").move == "toprock"


def test_directives_apply_wherever_they_stand():
    r = only_request("bar 2 toprock\ntempo 60\n")
    assert r.time_s == 4.0


# --- warnings ------------------------------------------------------------------------

def warnings_of(text: str, **kw) -> list[Diagnostic]:
    return list(parse(text, **kw).warnings)


def test_out_of_order_request_is_a_warning():
    (w,) = warnings_of("0:10 toprock\n0:05 windmill\n")
    assert (w.severity, w.line, w.col, w.length) == ("warning", 2, 1, 4)
    assert "comes before" in w.message


def test_duplicate_directive_is_a_warning_and_the_last_wins():
    score = parse("fps 24\nfps 60\n0:00 toprock\n")
    (w,) = score.warnings
    assert score.fps == 60
    assert (w.line, w.col) == (2, 1) and "duplicate 'fps'" in w.message


def test_hold_on_a_loop_is_a_warning():
    (w,) = warnings_of("0:00 windmill hold 2s\n")
    assert (w.line, w.col, w.length) == (1, 15, 4) and "loop" in w.message


def test_hold_on_a_one_shot_is_not_a_warning():
    assert warnings_of("0:00 freeze hold 2s\n") == []


def test_one_shots_parameter_decides_loops():
    assert warnings_of("0:00 windmill hold 2s\n", one_shots={"windmill"}) == []


def test_speed_above_the_highest_is_a_warning():
    (w,) = warnings_of("0:00 windmill speed 3\n", max_speeds={"windmill": 1.5})
    assert (w.line, w.col) == (1, 15) and "bail" in w.message


def test_speed_without_known_limits_is_not_a_warning():
    assert warnings_of("0:00 windmill speed 3\n") == []


def test_warnings_come_with_errors_in_the_score_error():
    with pytest.raises(ScoreError) as info:
        parse("fps 24\nfps 25\n0:00 windmil\n")
    severities = [d.severity for d in info.value.diagnostics]
    assert severities == ["warning", "error"]


# --- errors: one per case ------------------------------------------------------------

def test_empty_file_is_an_error():
    err = one_error("")
    assert (err.line, err.col) == (1, 1) and "empty" in err.message


def test_blank_file_is_an_error():
    assert "empty" in one_error(" \n\t\r\n").message


def test_score_with_no_requests_is_an_error():
    err = one_error("# just a comment\ntitle \"x\"\n")
    assert "no requests" in err.message


def test_bar_time_without_tempo_is_an_error():
    err = one_error("bar 3 toprock\n")
    assert (err.line, err.col, err.length) == (1, 1, 5) and "tempo" in err.message


def test_bar_length_without_tempo_is_an_error():
    err = one_error("0:00 windmill for 2 bars\n")
    assert (err.col, err.length) == (19, 6) and "tempo" in err.message


def test_relative_bars_without_tempo_is_an_error():
    assert "tempo" in one_error("0:00 toprock\n+1 bar windmill\n").message


def test_time_past_end_is_an_error():
    err = one_error("end 0:10\n0:00 toprock\n0:11 windmill\n")
    assert (err.line, err.col) == (3, 1) and "end" in err.message


def test_time_at_end_is_allowed():
    assert parse("end 0:10\n0:10 toprock\n").requests[0].time_s == 10.0


def test_negative_time_is_an_error():
    assert "negative" in one_error("-1s toprock\n").message


def test_negative_duration_is_an_error():
    err = one_error("0:00 windmill for -2s\n")
    assert (err.col, err.length) == (19, 3) and "negative" in err.message


def test_zero_duration_is_an_error():
    assert "above zero" in one_error("0:00 windmill for 0s\n").message


def test_absurd_duration_is_an_error():
    assert "longest" in one_error("0:00 windmill for 9000s\n").message


def test_time_at_the_two_hour_maximum_is_allowed():
    assert MAX_DURATION_S == 7200
    assert only_request("2:00:00 toprock\n").time_s == MAX_DURATION_S


def test_time_past_the_maximum_is_an_error():
    assert "longest" in one_error("2:00:01 toprock\n").message


def test_time_plus_length_past_the_maximum_is_an_error():
    assert "longest" in one_error("1:59:00 windmill for 2:00\n").message


def test_end_past_the_maximum_is_an_error():
    assert "longest" in one_error("end 3:00:00\n0:00 toprock\n").message


def test_end_at_zero_is_an_error():
    assert "after 0:00" in one_error("end 0:00\n0:00 toprock\n").message


def test_relative_end_is_an_error():
    assert "absolute" in one_error("end +4s\n0:00 toprock\n").message


def test_too_many_requests_is_an_error():
    text = "".join(f"f{i} toprock\n" for i in range(MAX_REQUESTS + 1))
    err = one_error(text)
    assert err.line == MAX_REQUESTS + 1 and "too many requests" in err.message


def test_max_requests_is_allowed():
    text = "".join(f"f{i} toprock\n" for i in range(MAX_REQUESTS))
    assert len(parse(text).requests) == MAX_REQUESTS


@pytest.mark.parametrize("value", ["29.96", "0", "120", "thirty", '"30"'])  # 29.97 is NTSC: test_ntsc.py
def test_bad_fps_is_an_error(value):
    err = one_error(f"fps {value}\n0:00 toprock\n")
    assert err.col == 5 and "24, 25, 30, 50, 60" in err.message


@pytest.mark.parametrize("value", ["0", "2.5", "-1", "high"])
def test_bad_skill_is_an_error(value):
    err = one_error(f"skill {value}\n0:00 toprock\n")
    assert err.col == 7 and "skill" in err.message


def test_skill_of_two_is_allowed():
    assert parse("skill 2\n0:00 toprock\n").skill == 2.0


@pytest.mark.parametrize("value", ["0", "1000", "fast"])
def test_bad_tempo_is_an_error(value):
    assert "tempo" in one_error(f"tempo {value}\n0:00 toprock\n").message


def test_tempo_may_say_bpm():
    assert parse("tempo 96 bpm\n0:00 toprock\n").tempo_bpm == 96.0
    assert parse("tempo 96bpm\n0:00 toprock\n").tempo_bpm == 96.0


def test_directive_without_value_is_an_error():
    err = one_error("fps\n0:00 toprock\n")
    assert (err.col, err.message) == (4, "'fps' needs a value, e.g. 'fps 30'")


def test_extra_tokens_after_directive_is_an_error():
    err = one_error("fps 30 60\n0:00 toprock\n")
    assert (err.col, err.length) == (8, 2)


def test_unknown_directive_suggests_the_closest():
    err = one_error("tmepo 120\n0:00 toprock\n")
    assert err.message == "unknown directive 'tmepo' (did you mean 'tempo'?)"
    assert (err.line, err.col, err.length) == (1, 1, 5)


def test_unknown_directive_suggestion_ignores_case():
    assert "(did you mean 'fps'?)" in one_error("FPS 30\n0:00 toprock\n").message


def test_move_without_time_is_an_error():
    err = one_error("windmill for 4s\n0:00 toprock\n")
    assert "has no time" in err.message


def test_unknown_move_suggests_the_closest():
    err = one_error("0:12   windmil for 4s\n")
    assert err.message == "unknown move 'windmil' (did you mean 'windmill'?)"
    assert (err.line, err.col, err.length) == (1, 8, 7)


def test_unknown_move_suggests_from_the_callers_library():
    err = one_error("0:00 airflar\n", move_names={"airflare"}, group_defaults={})
    assert "(did you mean 'airflare'?)" in err.message


def test_unknown_move_raises_unknown_move_error():
    with pytest.raises(UnknownMoveError):
        parse("0:00 windmil\n")


def test_syntax_errors_raise_score_syntax_error():
    with pytest.raises(ScoreSyntaxError):
        parse("0:00 windmill sped 2\n")


def test_unknown_option_suggests_the_closest():
    err = one_error("0:00 windmill sped 2\n")
    assert err.message.startswith("unknown option 'sped' (did you mean 'speed'?)")
    assert (err.col, err.length) == (15, 4)


def test_unknown_option_skips_its_argument():
    # 'sped 2 for 3s': one error for 'sped'; '2' is skipped; 'for 3s' still parses
    assert len(errors_of("0:00 windmill sped 2 for -3s\n")) == 2


def test_option_given_twice_is_an_error():
    err = one_error("0:00 windmill speed 1 speed 2\n")
    assert (err.col, err.length) == (23, 5) and "twice" in err.message


def test_cycles_and_for_together_is_an_error():
    assert "only one" in one_error("0:00 swipe x3 for 2s\n").message


@pytest.mark.parametrize("value", ["x0", "x 0", "x2.5", "x -1", f"x{MAX_CYCLES + 1}"])
def test_bad_cycles_is_an_error(value):
    assert "'x" in one_error(f"0:00 swipe {value}\n").message


def test_cycles_without_number_is_an_error():
    err = one_error("0:00 swipe x\n")
    assert (err.col, err.message) == (13, "'x' needs a number, e.g. 'x 3'")


@pytest.mark.parametrize("value", ["0", "-1", "11", "fast"])
def test_bad_speed_is_an_error(value):
    assert "speed" in one_error(f"0:00 windmill speed {value}\n").message


def test_garbage_token_is_an_error():
    err = one_error("0:00 windmill %%\n")
    assert (err.col, err.length) == (15, 2) and err.message.startswith("unexpected '%%'")


def test_garbage_line_is_an_error():
    assert one_error("%%% !!\n0:00 toprock\n").message.startswith("unexpected '%%%'")


def test_unterminated_title_is_an_error():
    err = one_error('title "Cypher\n0:00 toprock\n')
    assert (err.line, err.col, err.length) == (1, 7, 7) and "unterminated" in err.message


def test_unquoted_title_is_an_error():
    assert "double-quoted" in one_error("title Cypher\n0:00 toprock\n").message


def test_typographic_quotes_in_title_are_explained():
    assert "straight" in one_error("title \u201cCypher\u201d\n0:00 toprock\n").message


def test_string_where_a_move_belongs_is_an_error():
    assert "string" in one_error('0:00 "toprock"\n').message


def test_request_without_move_is_an_error():
    err = one_error("0:00\n")
    assert (err.col, err.length) == (5, 1) and "no move" in err.message


def test_time_glued_to_move_is_an_error():
    err = one_error("0:00toprock\n")
    assert "put a space" in err.message


@pytest.mark.parametrize("value", ["0:4.5", "0:60", "1:60:00", "1:2:3", "0:00:00:00"])
def test_bad_clock_time_is_an_error(value):
    err = one_error(f"{value} toprock\n")
    assert (err.col, err.length) == (1, len(value)) and "time" in err.message


def test_length_used_as_time_is_an_error():
    assert "is a length, not a time" in one_error("tempo 120\n2 bars toprock\n").message


@pytest.mark.parametrize("value", ["bar 0", "bar 2.5", "bar", "bar 2 beat 5", "bar 2 beat 0",
                                   "bar 2 beat"])
def test_bad_bar_time_is_an_error(value):
    assert one_error(f"tempo 120\n{value} toprock\n").line == 2


def test_bad_length_is_an_error():
    assert "bad length" in one_error("0:00 windmill for long\n").message


def test_length_without_value_is_an_error():
    err = one_error("0:00 windmill for\n")
    assert (err.col, err.length) == (18, 1)


def test_all_errors_are_collected():
    errs = errors_of("fsp 30\n0:00 windmil\n0:01 swipe x0\nbar 2 flare\n")
    assert [e.line for e in errs] == [1, 2, 3, 4]


def test_errors_stop_after_the_maximum():
    errs = errors_of("0:00 windmil\n" * (MAX_ERRORS + 50))
    assert len(errs) == MAX_ERRORS + 1
    assert "too many errors" in errs[-1].message


def test_relative_time_after_a_bad_line_gives_no_second_error():
    errs = errors_of("0:00 toprock\nbar 2 windmill\n+1s swipe\n")
    assert [e.line for e in errs] == [2]


def test_huge_numbers_are_range_errors_not_crashes():
    errs = errors_of("f" + "9" * 5000 + " toprock\n0:00 swipe x" + "9" * 5000 +
                     "\n0:00 windmill for " + "9" * 400 + "s\n")
    assert [e.line for e in errs] == [1, 2, 3]


def test_score_too_large_is_an_error():
    assert "too large" in one_error("#" * (MAX_SCORE_BYTES + 1)).message


# --- diagnostics format --------------------------------------------------------------

def test_error_prints_like_a_compiler():
    with pytest.raises(ScoreError) as info:
        parse_score("title \"x\"\n0:12  windmil for 4s\n", "scores/battle.txt")
    assert info.value.format() == (
        "scores/battle.txt:2:7: error: unknown move 'windmil' (did you mean 'windmill'?)\n"
        "    0:12  windmil for 4s\n"
        "          ^^^^^^^")


def test_caret_lines_up_under_tabs():
    with pytest.raises(ScoreError) as info:
        parse("0:00\t\twindmil\n")
    text = info.value.format().splitlines()
    assert text[1].index("windmil") == text[2].index("^")


def test_control_characters_are_not_printed_raw():
    err = one_error("0:00 wind\x1bmill\n")
    assert "\x1b" not in err.format()


def test_score_error_message_summarises():
    with pytest.raises(ScoreError) as info:
        parse("0:00 windmil\n0:01 swipe x0\n")
    assert str(info.value).startswith("t.txt: 2 errors (first, line 1: unknown move")


# --- loading files -------------------------------------------------------------------

def test_load_score_reads_a_file(tmp_path):
    p = tmp_path / "s.txt"
    p.write_text("0:00 toprock\n", encoding="utf-8")
    score = load_score(p)
    assert score.path == str(p) and score.requests[0].state == "toprock"


def test_non_utf8_bytes_are_located_errors(tmp_path):
    p = tmp_path / "latin1.txt"
    p.write_bytes(b"title \"Caf\xe9\"\n0:00 toprock\n0:01 \xff\xfe swipe\n")
    with pytest.raises(ScoreSyntaxError) as info:
        load_score(p)
    got = [(d.line, d.col) for d in info.value.diagnostics]
    assert got == [(1, 11), (3, 6), (3, 7)]
    assert "UTF-8" in info.value.diagnostics[0].message


def test_missing_file_is_a_score_error(tmp_path):
    with pytest.raises(ScoreError) as info:
        load_score(tmp_path / "nope.txt")
    assert "cannot read" in info.value.format()


def test_oversized_file_is_a_score_error(tmp_path):
    p = tmp_path / "big.txt"
    p.write_bytes(b"#" * (MAX_SCORE_BYTES + 1))
    with pytest.raises(ScoreError) as info:
        load_score(p)
    assert "too large" in info.value.format()


# --- JSON ----------------------------------------------------------------------------

def test_json_round_trip():
    score = parse(ISSUE_EXAMPLE + "0:30 windmill hold 1s\n0:01 headspin x2 @1.1\n")
    assert score.warnings  # hold on a loop, out of order
    data = json.loads(json.dumps(score.to_json()))
    assert Score.from_json(data) == score


def test_json_shape():
    data = parse("0:00 headspin x2\n").to_json()
    assert data["format"] == "sequencer.score/1"
    assert set(data) == {"format", "path", "title", "fps", "tempo_bpm", "skill", "end_s",
                         "requests", "warnings"}
    (req,) = data["requests"]
    assert req["move"] == "headspin" and req["state"] == "headspin.tick"
    assert req["span"] == {"line": 1, "col": 1, "length": 16}


def test_malformed_json_is_a_score_error():
    with pytest.raises(ScoreError):
        Score.from_json({"format": "sequencer.score/1", "path": "x"})
    with pytest.raises(ScoreError):
        Score.from_json({"format": "other"})


# --- helpers -------------------------------------------------------------------------

@pytest.mark.parametrize("seconds, text", [
    (0.0, "0:00"), (4.5, "0:04.5"), (65.25, "1:05.25"), (3725.0, "1:02:05"),
])
def test_format_time(seconds, text):
    assert format_time(seconds) == text


# --- the example scores --------------------------------------------------------------

EXAMPLES = sorted(SCORES.glob("*.txt"))


def test_every_example_score_exists():
    names = {p.name for p in EXAMPLES}
    assert {"showreel.txt", "toprock.txt", "footwork.txt", "windmill.txt", "swipe.txt",
            "headspin_tick.txt", "headspin_glide.txt", "headspin_drill.txt", "flare.txt",
            "freeze_chair.txt", "drill_fatigue.txt", "overspeed_bail.txt"} <= names


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_score_parses_without_warnings(path):
    assert load_score(path).warnings == ()


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_example_score_is_shown_in_the_spec(path):
    doc = DOCS.read_text(encoding="utf-8")
    assert path.read_text(encoding="utf-8").strip() in doc


def test_showreel_uses_every_requestable_move():
    score = load_score(SCORES / "showreel.txt")
    # the over-speed produces bail and recover; the air chair needs skill 1.2 (the score's is 1)
    expected = set(BUILTIN_MOVES) - {"bail", "recover", "freeze.airchair"}
    assert {r.state for r in score.requests} == expected
    assert 60 <= score.end_s <= 120


def test_the_parsers_builtin_names_are_the_builtin_librarys():
    """The score layer cannot read the library (tests/test_package.py), so a score parsed
    without one (load_score(path)) checks names against these tuples: they must be the
    built-in library's own states, group defaults and one-shots."""
    from sequencer.library.manifest import DEFAULT_LIBRARY_PATH, load_library
    lib = load_library(DEFAULT_LIBRARY_PATH)
    assert set(BUILTIN_MOVES) == set(lib.states)
    assert dict(BUILTIN_GROUP_DEFAULTS) == {g.name: g.default for g in lib.groups.values()}
    assert BUILTIN_ONE_SHOTS == {n for n, s in lib.states.items() if s.kind != "loop"}
