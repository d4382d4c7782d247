"""The render farm and the frame conventions: frame selections, sequence patterns, the
one `render` command (one process and --workers), and chunked rendering on one shared
two-worker Dask LocalCluster (tiny frames), with a killed worker, resume, and a chunk
that fails on every retry.
"""
from __future__ import annotations

import _thread
import io
import json
import logging
import os
import re
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from sequencer.core.errors import RenderError, SequencerError
from sequencer.render.frames import (FrameSpecError, check_start_number, file_numbers,
                                     format_frames, parse_frame_spec)
from sequencer.render.patterns import PatternError, parse_pattern, sequence_files, wrote_summary

sys.path.insert(0, str(Path(__file__).resolve().parent))
from synthetic import synthetic_timeline  # noqa: E402 (tests/synthetic.py)

SIZE = (64, 36)
N = 12


# ------------------------------------------------------------------ frame selections

@pytest.mark.parametrize("spec, want", [
    ("0-4", (0, 1, 2, 3, 4)),
    ("7", (7,)),
    ("1-10x3", (1, 4, 7, 10)),
    ("1-100x5,200,210-220", tuple(range(1, 101, 5)) + (200,) + tuple(range(210, 221))),
    (" 3 - 5 , 1 ", (1, 3, 4, 5)),
    ("5,1-6,2", (1, 2, 3, 4, 5, 6)),           # sorted, duplicates removed
    ("0-9x20", (0,)),
    ("4-4", (4,)),
])
def test_frame_spec_parses_inclusive_ranges_lists_and_steps(spec, want):
    assert parse_frame_spec(spec, 300) == want


@pytest.mark.parametrize("spec, words", [
    ("", "empty"), ("  ", "empty"), ("1,,2", "item 2: is empty"), ("3,", "empty"),
    ("5-3", "reversed (5 > 3); write 3-5"), ("1-5x0", "step must be at least 1"),
    ("abc", "is not N, A-B or A-BxS"), ("1-2-3", "is not N"), ("1.5", "is not N"),
    ("-5", "0 or more"), ("0-24", "frame 24 is outside the timeline's frames 0-23"),
    ("2,30-40", "item 2 '30-40': frame 30 is outside"), ("0-\u00b2", "is not N"),
    ("\uff11", "is not N"), ("0-" + "9" * 5000, "more than 12 digits"),
])
def test_frame_spec_errors_name_the_item_and_exit_2(spec, words):
    with pytest.raises(FrameSpecError) as e:
        parse_frame_spec(spec, 24)
    assert words in e.value.message
    assert isinstance(e.value, SequencerError) and e.value.exit_code == 2


def test_frame_spec_size_is_checked_before_expanding():
    t = time.perf_counter()
    with pytest.raises(FrameSpecError, match="more than"):
        parse_frame_spec("0-99999999999")
    with pytest.raises(FrameSpecError, match="outside"):
        parse_frame_spec("0-99999999999", 100)
    assert time.perf_counter() - t < 0.5


def test_format_frames_round_trips_and_start_number_maps_files():
    for spec in ("0-4", "1-96x5,200,210-220", "1,3", "0-3,10-14x2", "5"):
        f = parse_frame_spec(spec)
        assert parse_frame_spec(format_frames(f)) == f
    assert format_frames((0, 1, 2, 3, 10, 12, 14)) == "0-3,10-14x2"
    assert file_numbers((0, 1, 5), 1001) == (1001, 1002, 1006)
    with pytest.raises(FrameSpecError):
        check_start_number(-1)
    with pytest.raises(FrameSpecError):
        check_start_number("x")


# ------------------------------------------------------------------ patterns

@pytest.mark.parametrize("pattern, number, want", [
    ("out/take.%04d.png", 12, "out/take.0012.png"),
    ("out/take.####.png", 12, "out/take.0012.png"),
    ("out/take.#.png", 12, "out/take.12.png"),
    ("out/take_%06d.exr", 1001, "out/take_001001.exr"),
    ("out/take.%d.png", 7, "out/take.7.png"),
    ("out/take.png", 3, "out/take.0003.png"),          # the existing name.####.ext convention
    ("out/take.####.png", 123456, "out/take.123456.png"),
    ("out/100%%.%03d.png", 5, "out/100%.005.png"),
])
def test_patterns_expand_to_real_names(pattern, number, want):
    assert str(parse_pattern(pattern, "png").path(number)) == want


@pytest.mark.parametrize("pattern, words", [
    ("a.####.%04d.png", "2 frame placeholders"), ("a.##.##.png", "2 frame placeholders"),
    ("a.%4d.png", "pads with spaces"), ("a.%s.png", "not a frame placeholder"),
    ("shot##/a.png", "not in the folder"), ("shot%04d/a.####.png", "not in the folder"),
    ("####", "only the frame number"), ("", "empty"),
])
def test_bad_patterns_are_refused(pattern, words):
    with pytest.raises(PatternError) as e:
        parse_pattern(pattern, "png")
    assert words in e.value.message and e.value.exit_code == 2


def test_pattern_required_and_wrote_line():
    with pytest.raises(PatternError, match="no frame placeholder"):
        parse_pattern("a.png", "png", require=True)
    p = parse_pattern("r/t.%04d.png")
    assert str(p.hash_pattern) == "r/t.####.png"
    files = sequence_files(p, (0, 1, 2, 10), start_number=1000)
    assert [f.name for f in files] == ["t.1000.png", "t.1001.png", "t.1002.png", "t.1010.png"]
    assert wrote_summary(files) == "r/t.1000.png .. r/t.1010.png (4 files)"
    assert wrote_summary(files[:2]) == "r/t.1000.png, r/t.1001.png"


# ------------------------------------------------------------------ the cluster

@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed")
    import cloudpickle
    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the fault-injecting tasks
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=logging.CRITICAL)
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def tl():
    return synthetic_timeline(N, fps=24)


def _opts(out, fmt, **kw):
    from sequencer.render.front import RenderOptions
    kw.setdefault("size", SIZE)
    kw.setdefault("progress", False)
    return RenderOptions(out=out, format=fmt, **kw)


def _one(tl, out, fmt, engine="pyrender", **kw):
    """A one-process render through the front."""
    from sequencer.render.front import render
    return render(tl, _opts(out, fmt, **kw), engine)


@pytest.fixture(scope="module")
def reference(tl, tmp_path_factory):
    """One-process renders: PNGs without HUD, and PNGs with the HUD (the MP4's content)."""
    d = tmp_path_factory.mktemp("ref")
    _one(tl, d / "plain.####.png", "png")
    _one(tl, d / "hud.####.png", "png", hud=True)
    _one(tl, d / "one.mp4", "mp4")
    return d


def _farm(tl, out, fmt, client, frames=range(N), engine="pyrender", opts=None, **kw):
    from sequencer.farm.runner import render_farm
    kw.setdefault("chunk", 4)
    o = _opts(out, fmt, select=tuple(frames), **(opts or {}))
    return render_farm(tl, o, engine, client=client, **kw)


def _decode(path):
    import imageio_ffmpeg
    g = imageio_ffmpeg.read_frames(str(path))
    w, h = next(g)["size"]
    return [np.frombuffer(b, np.uint8).reshape(h, w, 3) for b in g]


def _psnr(a, b):
    mse = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return 99.0 if mse == 0 else 10 * np.log10(255.0 ** 2 / mse)


def _leftovers(folder: Path):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def _assert_png_match(tmp, reference, pattern="f.{:04d}.png", start=0, frames=range(N)):
    for k in frames:
        got = (tmp / pattern.format(k + start)).read_bytes()
        assert got == (reference / f"plain.{k:04d}.png").read_bytes(), f"frame {k} differs"


def _assert_mp4_matches(path, reference, frames=range(N)):
    """Same frame count, and the same decoded frames within the encoder's tolerance: each
    frame at least 30 dB PSNR against the lossless frame (at 64x36, CRF 18 gives 32-37;
    a wrong or shifted frame gives under 25), and on average as close as the one-process
    MP4's frames are, less 1.5 dB (segments have no B-frames; per frame, x264's choices
    move a frame's PSNR by a few dB either way)."""
    from PIL import Image
    got, one = _decode(path), _decode(reference / "one.mp4")
    assert len(got) == len(frames)
    mine, theirs = [], []
    for i, k in enumerate(frames):
        ref = np.asarray(Image.open(reference / f"hud.{k:04d}.png").convert("RGB"))
        mine.append(_psnr(got[i], ref))
        theirs.append(_psnr(one[k], ref))
        assert mine[-1] > 30.0, f"frame {k}: {mine[-1]:.1f} dB"
    assert np.mean(mine) > np.mean(theirs) - 1.5, (mine, theirs)


@pytest.mark.render
def test_two_workers_png_is_byte_identical_to_one_process(tmp_path, tl, client, reference):
    from sequencer.render import front
    rep = tmp_path / "run.json"
    stream = io.StringIO()
    old = sys.stdout, front.PROGRESS_INTERVAL_S
    sys.stdout, front.PROGRESS_INTERVAL_S = stream, 0.0    # a log, a line at every update
    try:
        r = _farm(tl, tmp_path / "f.%04d.png", "png", client, report=rep, opts={"progress": None})
    finally:
        sys.stdout, front.PROGRESS_INTERVAL_S = old
    assert r.frames == N and r.skipped == 0 and len(r.paths) == N
    _assert_png_match(tmp_path, reference)
    assert _leftovers(tmp_path) == []                      # no job folder, no .part files
    assert oct((tmp_path / "f.0000.png").stat().st_mode & 0o777) == "0o644"
    lines = stream.getvalue().splitlines()
    assert lines and all(re.fullmatch(r"pyrender farm: \d+/12 frames \(\d+%\), [\d.]+ fps, "
                                      r"eta \S+", s) for s in lines)
    assert lines[-1].startswith("pyrender farm: 12/12 frames")
    data = json.loads(rep.read_text())
    assert data["status"] == "ok" and data["frames"] == "0-11" and data["chunk_size"] == 4
    assert oct(rep.stat().st_mode & 0o777) == "0o644"
    assert [c["frames"] for c in data["chunks"]] == ["0-3", "4-7", "8-11"]
    assert all(c["worker"].startswith("tcp://") and c["seconds"] > 0 and c["attempts"] == 1
               for c in data["chunks"])
    assert len({c["worker"] for c in data["chunks"]}) == 2      # both workers did work


@pytest.mark.render
def test_steps_and_start_number(tmp_path, tl, client, reference):
    frames = parse_frame_spec("0-10x5,11", N)
    r = _farm(tl, tmp_path / "s.####.png", "png", client, frames=frames, chunk=2,
              opts={"start_number": 1001})
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.1001.png", "s.1006.png",
                                                          "s.1011.png", "s.1012.png"]
    assert [Path(p).name for p in r.paths] == ["s.1001.png", "s.1006.png", "s.1011.png", "s.1012.png"]
    _assert_png_match(tmp_path, reference, "s.{:04d}.png", 1001, frames)


@pytest.mark.render
def test_two_workers_mp4_same_frames_within_tolerance(tmp_path, tl, client, reference):
    r = _farm(tl, tmp_path / "m.mp4", "mp4", client, chunk=5)       # segments of 5, 5, 2
    assert r.paths == [tmp_path / "m.mp4"] and r.frames == N
    _assert_mp4_matches(tmp_path / "m.mp4", reference)
    assert _leftovers(tmp_path) == []
    import imageio_ffmpeg
    n, secs = imageio_ffmpeg.count_frames_and_secs(str(tmp_path / "m.mp4"))
    assert n == N and secs == pytest.approx(N / tl.fps, abs=0.5 / tl.fps)


# ---- fault injection: tasks defined here travel by value (cloudpickle) to the workers

def _folder(opts) -> Path:
    """The test's folder: beside a sequence pattern, or above the job folder's segments."""
    out = Path(opts.out)
    return out.parents[2] if opts.format == "mp4" else out.parent


def kill_once_mid_chunk(timeline_path, opts, engine, meta):
    """Chunk 1's first attempt renders half its frames, then SIGKILLs its own worker."""
    from dataclasses import replace
    from sequencer.farm.chunks import render_chunk
    marker = _folder(opts) / "killed.marker"
    if meta["chunk"] == 1 and not marker.exists():
        marker.write_text(str(os.getpid()))
        half = replace(opts, select=opts.select[: len(opts.select) // 2])
        if opts.format == "mp4":
            half = replace(half, out=_folder(opts) / "half.mp4")
        render_chunk(timeline_path, half, engine, meta)
        os.kill(os.getpid(), signal.SIGKILL)
    return render_chunk(timeline_path, opts, engine, meta)


def always_fail_chunk_1(timeline_path, opts, engine, meta):
    from sequencer.farm.chunks import render_chunk
    if meta["chunk"] == 1:
        raise RenderError("the disk is on fire")
    return render_chunk(timeline_path, opts, engine, meta)


@pytest.mark.render
@pytest.mark.parametrize("fmt", ["png", "mp4"])
def test_worker_killed_mid_chunk_is_retried_and_output_is_complete(tmp_path, tl, client,
                                                                   reference, fmt):
    out = tmp_path / ("k.%04d.png" if fmt == "png" else "k.mp4")
    rep = tmp_path / "run.json"
    r = _farm(tl, out, fmt, client, report=rep, chunk_fn=kill_once_mid_chunk)
    assert (tmp_path / "killed.marker").exists()
    assert r.frames == N
    if fmt == "png":
        _assert_png_match(tmp_path, reference, "k.{:04d}.png")
    else:
        _assert_mp4_matches(out, reference)
    data = json.loads(rep.read_text())
    assert data["status"] == "ok" and data["chunks"][1]["attempts"] >= 2
    assert data["retries"] >= 1 and data["chunks"][1]["lost"] >= 1
    assert data["chunks"][1]["errors"] == []            # a death, not an exception
    assert _leftovers(tmp_path) == []
    (tmp_path / "killed.marker").unlink()
    (tmp_path / "half.mp4").unlink(missing_ok=True)


@pytest.mark.render
@pytest.mark.parametrize("fmt", ["png", "mp4"])
def test_chunk_failing_every_retry_fails_the_job_naming_its_frames(tmp_path, tl, client, fmt):
    from sequencer.farm.runner import FarmFailure
    out = tmp_path / ("x.%04d.png" if fmt == "png" else "x.mp4")
    rep = tmp_path / "run.json"
    with pytest.raises(FarmFailure) as e:
        _farm(tl, out, fmt, client, retries=1, report=rep, chunk_fn=always_fail_chunk_1)
    assert "chunk 1 (frames 4-7) failed" in e.value.message and "disk is on fire" in e.value.message
    assert e.value.exit_code == 1
    assert not (tmp_path / "x.mp4").exists()
    assert _leftovers(tmp_path) == []                  # no job folder, no temporaries
    data = json.loads(rep.read_text())
    assert data["status"] == "failed" and data["failures"]
    assert data["chunks"][1]["attempts"] == 2 and len(data["chunks"][1]["errors"]) == 2
    if fmt == "png":   # the frames of chunk 1 are missing, and nothing else is half there
        assert not any((tmp_path / f"x.{k:04d}.png").exists() for k in range(4, 8))


@pytest.mark.render
def test_resume_png_renders_only_missing_frames(tmp_path, tl, client, reference):
    _farm(tl, tmp_path / "r.####.png", "png", client)
    for k in (2, 3, 9):
        (tmp_path / f"r.{k:04d}.png").unlink()
    r = _farm(tl, tmp_path / "r.####.png", "png", client, resume=True)
    assert (r.frames, r.skipped) == (3, 9)
    assert sorted(Path(p).name for p in r.paths) == ["r.0002.png", "r.0003.png", "r.0009.png"]
    _assert_png_match(tmp_path, reference, "r.{:04d}.png")


def hold_chunks_from_2(timeline_path, opts, engine, meta):
    """Chunks 0-1 render; later chunks are held until 'release', then give up.

    A held chunk must not sit on a worker while chunk 0 or 1 still waits for one: the
    scheduler may hand chunk 2 or 3 to a free worker first (work stealing, a worker back
    from a restart), and two blocked workers would then never let the two segments the
    test interrupts on appear (the CI failure of stop 25: chunk 3 "abandoned" after three
    30 s holds). So until both segments exist a held chunk fails at once and is retried
    (the test allows the most retries, each holding a second), freeing its worker; only then does it block."""
    from sequencer.farm.chunks import render_chunk
    folder = _folder(opts)
    if meta["chunk"] >= 2:
        segs = folder / f".{_final_name(opts)}.farm" / "segments"
        wait = time.time() + 1.0
        while _segments(segs) < 2:
            if time.time() > wait:
                raise RuntimeError("held: chunks 0-1 are not done yet")
            time.sleep(0.05)
        deadline = time.time() + 30
        while not (folder / "release").exists() and time.time() < deadline:
            time.sleep(0.05)
        raise RuntimeError("abandoned")
    return render_chunk(timeline_path, opts, engine, meta)


def _segments(segs: Path) -> int:
    """How many finished segments the job folder holds (none before it exists)."""
    return len([p for p in segs.iterdir() if p.suffix == ".mp4"]) if segs.is_dir() else 0


def _final_name(opts) -> str:
    """The final MP4's name, from a segment's options (the job folder is .<name>.farm)."""
    return Path(opts.out).parents[1].name[1:-len(".farm")]


def record_chunks(timeline_path, opts, engine, meta):
    from sequencer.farm.chunks import render_chunk
    (_folder(opts) / f"ran-{meta['chunk']}").write_text("")
    return render_chunk(timeline_path, opts, engine, meta)


@pytest.mark.render
def test_resume_mp4_after_an_interrupt_renders_only_missing_segments(tmp_path, tl, client, reference):
    out = tmp_path / "i.mp4"
    segs = tmp_path / ".i.mp4.farm" / "segments"

    fired = []

    def interrupt_when_two_segments_exist():
        deadline = time.time() + 60
        while time.time() < deadline:
            if _segments(segs) >= 2:
                fired.append(time.time())
                _thread.interrupt_main()
                return
            time.sleep(0.02)

    from sequencer.core import interrupt
    from sequencer.farm.runner import FarmFailure
    th = threading.Thread(target=interrupt_when_two_segments_exist, daemon=True)
    th.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            try:
                _farm(tl, out, "mp4", client, chunk=3, retries=10,
                      chunk_fn=hold_chunks_from_2)  # 4 chunks
            except FarmFailure as e:   # say whether the interrupt came at all
                pytest.fail(f"no interrupt ended the job (interrupt sent: {bool(fired)}): {e}")
    finally:
        th.join()
        # an earlier CLI test (main) may have installed the project's handler: it keeps
        # the interrupt flag set, and the next render loop's check() would raise again
        interrupt.requested.clear()
    (tmp_path / "release").write_text("")
    assert not out.exists()
    assert len([p for p in segs.iterdir() if p.suffix == ".mp4"]) == 2
    r = _farm(tl, out, "mp4", client, chunk=3, resume=True, chunk_fn=record_chunks)
    assert sorted(p.name for p in tmp_path.glob("ran-*")) == ["ran-2", "ran-3"]
    assert (r.frames, r.skipped) == (6, 6)
    _assert_mp4_matches(out, reference)
    assert _leftovers(tmp_path) == []


def test_bad_input_is_refused_before_any_work(tmp_path, tl):
    from sequencer.farm.runner import render_farm
    from sequencer.render.front import RenderOptions
    cases = [
        (dict(fmt="gif"), "unknown format"),
        (dict(size=(63, 36)), "even width"),
        (dict(select=()), "empty"),
        (dict(select=(0, 99)), "frame 99 is outside the timeline's frames 0-11"),
        (dict(workers=None), "exactly one"),
        (dict(workers=0), "--workers 0"),
        (dict(workers=None, scheduler="localhost"), "tcp://HOST:8786"),
        (dict(chunk=0), "--chunk 0"),
        (dict(retries=-1), "--retries"),
        (dict(start_number=5), "not an mp4"),
        (dict(still=3, fmt="png"), "--still renders one frame in this process"),
    ]
    for change, words in cases:
        o = dict(out=tmp_path / "o.mp4", format="mp4", size=SIZE, select=tuple(range(N)))
        farm = dict(workers=2)
        for k, v in change.items():
            if k in ("workers", "scheduler", "chunk", "retries"):
                farm[k] = v
            else:
                o["format" if k == "fmt" else k] = v
        with pytest.raises(RenderError) as e:
            render_farm(tl, RenderOptions(**o), "pyrender", **farm)
        assert words in e.value.message and e.value.exit_code == 2, change
    with pytest.raises(PatternError):
        render_farm(tl, RenderOptions(out=tmp_path / "a.##.##.png", format="png", size=SIZE),
                    workers=2)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.render
def test_exr_chunks_are_byte_identical_to_one_process(tmp_path, tl, client):
    _one(tl, tmp_path / "one" / "e.####.exr", "exr", frames=(3, 7))
    _farm(tl, tmp_path / "farm" / "e.%04d.exr", "exr", client, frames=range(3, 7), chunk=2)
    for k in range(3, 7):
        assert (tmp_path / "farm" / f"e.{k:04d}.exr").read_bytes() == \
            (tmp_path / "one" / f"e.{k:04d}.exr").read_bytes(), f"frame {k}"
    assert _leftovers(tmp_path / "farm") == []


@pytest.mark.render
def test_scheduler_address(tmp_path, tl, client, reference):
    """--scheduler: a Client of its own to a running cluster (here the module's)."""
    from sequencer.farm.runner import render_farm
    addr = client.scheduler.address
    r = render_farm(tl, _opts(tmp_path / "a.####.png", "png"), scheduler=addr, chunk=6)
    assert r.frames == N and r.report["workers"] == 2
    _assert_png_match(tmp_path, reference, "a.{:04d}.png")


def test_unreachable_scheduler_is_bad_input(tmp_path, tl):
    from sequencer.farm.runner import render_farm
    with pytest.raises(RenderError) as e:
        render_farm(tl, _opts(tmp_path / "a.mp4", "mp4"), scheduler="tcp://127.0.0.1:9",
                    connect_timeout=1)
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in e.value.message
    assert e.value.exit_code == 2
    assert _leftovers(tmp_path) == [] and list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ one process, any selection

@pytest.mark.render
def test_one_process_stepped_mp4_start_number_and_resume(tmp_path, tl, reference):
    """The front renders any selection in this process: a stepped MP4 (3 frames), a
    listed sequence numbered from 10, and --resume of it."""
    r = _one(tl, tmp_path / "s.mp4", "mp4", select=(0, 4, 8))
    assert r.paths == [tmp_path / "s.mp4"] and r.frames == 3
    _assert_mp4_matches(tmp_path / "s.mp4", reference, frames=(0, 4, 8))
    _one(tl, tmp_path / "p.%03d.png", "png", select=(1, 3), start_number=10)
    assert sorted(p.name for p in tmp_path.glob("p.*")) == ["p.011.png", "p.013.png"]
    (tmp_path / "p.011.png").unlink()
    r = _one(tl, tmp_path / "p.%03d.png", "png", select=(1, 3), start_number=10, resume=True)
    assert (r.frames, r.skipped) == (1, 1) and r.paths == [tmp_path / "p.011.png"]
    _assert_png_match(tmp_path, reference, "p.{:03d}.png", 10, (1, 3))
    assert _leftovers(tmp_path) == []


# ------------------------------------------------------------------ the command

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def tl_path(tl, tmp_path_factory):
    from sequencer.core.timeline import save_timeline
    p = tmp_path_factory.mktemp("tl") / "syn.npz"
    save_timeline(tl, p)
    return p


def _cli(args):
    from sequencer.cli import main
    main(["render", *map(str, args)])


@pytest.mark.parametrize("args, words", [
    (["--frames", "5-3"], "reversed"), (["--frames", "0-12"], "frame 12 is outside"),
    (["--frames", ""], "empty"), (["--frames", "1-4x0"], "step"),
    (["--frames", "0-" + "9" * 5000], "more than 12 digits"),
    (["-o", "{d}/a.##.%04d.png"], "2 frame placeholders"),
    (["-o", "{d}/a.%4d.png"], "pads with spaces"),
    (["-o", "{d}/a.mp4", "--start-number", "1001"], "not an mp4"),
    (["--chunk", "4"], "need --workers"), (["--retries", "1"], "need --workers"),
    (["--workers", "2", "--scheduler", "tcp://x:1"], "not both"),
    (["--scheduler", "x:1"], "tcp://HOST:8786"),
    (["-o", "{d}/a.mp4", "--resume"], "--resume is for png and exr"),
    (["--still", "3", "--frames", "0-4"], "--still writes one PNG"),
    (["--still", "3", "--workers", "2"], "--still writes one PNG"),
])
def test_command_refuses_bad_input_with_exit_2(tl_path, tmp_path, capsys, args, words):
    args = [a.format(d=tmp_path) for a in args]
    with pytest.raises(SystemExit) as e:
        _cli([tl_path, "--size", "64x36", *args])
    assert e.value.code == 2
    assert words in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_out_of_range_frames_of_a_score_are_refused_before_the_bake(tmp_path, capsys, monkeypatch):
    import sequencer.pipeline as pipeline

    def no_bake(*a, **k):
        raise AssertionError("baked")
    monkeypatch.setattr(pipeline, "timeline_for_plan", no_bake)
    score = tmp_path / "s.txt"
    score.write_text("end 0:02\n0:00 toprock\n")
    with pytest.raises(SystemExit) as e:
        _cli([score, "--frames", "0-60", "-o", tmp_path / "o.mp4"])    # 2 s at 30 fps
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "frame 60 is outside the timeline's frames 0-59 (60 frames" in err
    assert "Traceback" not in err and not (tmp_path / "o.mp4").exists()


@pytest.mark.render
def test_command_one_process_names_real_files_prints_progress_and_reports(
        tl_path, tmp_path, capsys, reference, monkeypatch):
    from sequencer.render import front
    monkeypatch.setattr(front, "PROGRESS_INTERVAL_S", 0.0)   # a line at every frame
    _cli([tl_path, "--size", "64x36", "--frames", "2-4", "-o", tmp_path / "t.%04d.png",
          "--report", tmp_path / "run.json"])
    out = capsys.readouterr().out.splitlines()
    assert out[-1].startswith(f"wrote {tmp_path}/t.0002.png, {tmp_path}/t.0003.png, "
                              f"{tmp_path}/t.0004.png: 3 frames of 2-4 in ")
    lines = out[:-1]                    # stdout is not a terminal: plain progress lines
    assert len(lines) >= 3 and lines[-1].startswith("render: 3/3 frames (100%), ")
    assert all(re.fullmatch(r"render: \d/3 frames \(\d+%\), [\d.]+ fps, eta \S+", s) for s in lines)
    _assert_png_match(tmp_path, reference, "t.{:04d}.png", frames=(2, 3, 4))
    data = json.loads((tmp_path / "run.json").read_text())
    assert data["status"] == "ok" and data["frames"] == "2-4" and data["frames_total"] == 3
    assert data["chunks"][0]["worker"] == "local" and data["chunks"][0]["seconds"] > 0
    _cli([tl_path, "--size", "64x36", "--frames", "0-10x5", "-o", tmp_path / "u.####.png",
          "--start-number", "1001", "--quiet"])
    assert capsys.readouterr().out.startswith(f"wrote {tmp_path}/u.1001.png, ")
    assert sorted(p.name for p in tmp_path.glob("u.*")) == ["u.1001.png", "u.1006.png", "u.1011.png"]
    _assert_png_match(tmp_path, reference, "u.{:04d}.png", 1001, (0, 5, 10))
    _cli([tl_path, "--size", "64x36", "--frames", "0-10x5", "-o", tmp_path / "u.####.png",
          "--start-number", "1001", "--quiet", "--resume"])
    assert "nothing to render: the 3 frames of 0-10x5 are already there" in capsys.readouterr().out


@pytest.mark.render
def test_command_farm_interrupted_exits_130_and_resume_finishes(tl_path, tmp_path, reference):
    import subprocess
    out = tmp_path / "c.####.png"
    cmd = [sys.executable, "-m", "sequencer.cli", "render", str(tl_path), "--size", "64x36",
           "-o", str(out), "--workers", "1", "--chunk", "2", "--report", str(tmp_path / "run.json")]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    p = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    deadline = time.time() + 60
    while time.time() < deadline and not list(tmp_path.glob("c.*.png")):
        time.sleep(0.02)
    p.send_signal(signal.SIGTERM)
    so, se = p.communicate(timeout=60)
    assert p.returncode == 130, se
    assert "Traceback" not in se
    assert json.loads((tmp_path / "run.json").read_text())["status"] == "interrupted"
    done = sorted(tmp_path.glob("c.*.png"))
    assert not [q for q in tmp_path.iterdir() if q.name.endswith(".part")]
    r = subprocess.run(cmd + ["--resume"], cwd=ROOT, env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert "1 worker)" in r.stdout and ("already there" in r.stdout or len(done) == 0)
    _assert_png_match(tmp_path, reference, "c.{:04d}.png")
    assert _leftovers(tmp_path) == []
    assert f"{len(done)} already there" in r.stdout or len(done) in (0, N)


# ------------------------------------------------------------------ Blender chunks

CYCLES = {"samples": 1, "denoise": False}


@pytest.fixture(scope="module")
def cycles_reference(tl, tmp_path_factory):
    pytest.importorskip("bpy")
    d = tmp_path_factory.mktemp("cycles")
    # a listed selection: two runs (0-1 and 3) in one Blender process
    r = _one(tl, d / "b.####.png", "png", "cycles", select=(0, 1, 3), hud=True, **CYCLES)
    assert [p.name for p in r.paths] == ["b.0000.png", "b.0001.png", "b.0003.png"]
    return d


@pytest.mark.bpy
def test_cycles_chunks_match_a_one_process_blender_render(tmp_path, tl, client, cycles_reference):
    """Blender chunks: each worker runs bpy in its own child process, as one process does."""
    r = _farm(tl, tmp_path / "b.%04d.png", "png", client, frames=(0, 1), engine="cycles",
              chunk=1, opts={"hud": True, "start_number": 100, **CYCLES})
    assert r.frames == 2
    for k in range(2):
        assert (tmp_path / f"b.{k + 100:04d}.png").read_bytes() == \
            (cycles_reference / f"b.{k:04d}.png").read_bytes(), f"frame {k}"
    assert _leftovers(tmp_path) == []


@pytest.mark.bpy
def test_cycles_mp4_segments_join(tmp_path, tl, client, cycles_reference):
    from PIL import Image
    _farm(tl, tmp_path / "b.mp4", "mp4", client, frames=(0, 1), engine="cycles", chunk=1,
          opts=CYCLES)
    got = _decode(tmp_path / "b.mp4")
    assert len(got) == 2
    for k in range(2):
        ref = np.asarray(Image.open(cycles_reference / f"b.{k:04d}.png").convert("RGB"))
        assert _psnr(got[k], ref) > 28.0
    assert _leftovers(tmp_path) == []
