"""Issue 22, the doors that are not timelines: user libraries, move names, the state
machine's bounds, I/O failures and output hygiene. Each case of the issue is a test: the
command exits with the documented status (2 bad input, 1 failed write), prints no
traceback, and leaves no partial file and no ``.part`` behind."""
from __future__ import annotations

import errno
import os
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from sequencer.core.errors import AssetError, SequencerError

ROOT = Path(__file__).resolve().parent.parent


def run(capfd, *args) -> tuple[int, str, str]:
    """``sequence ARGS`` in this process: (exit status, stdout, stderr)."""
    from sequencer.cli import main
    capfd.readouterr()
    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as e:
        code = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    out, err = capfd.readouterr()
    assert "Traceback" not in err and "Traceback" not in out, err
    return code, out, err


def no_part_files(folder: Path) -> None:
    left = [p for p in Path(folder).rglob("*") if p.name.endswith(".part")]
    assert not left, left


# ---------------------------------------------------------------- a user library

def _take_bvh(path: Path, frames: int = 40) -> Path:
    """A small Z-up take the importer accepts (the mocap tests' synthetic source rig)."""
    from sequencer.core.skeleton import load_skeleton
    from test_mocap import a_pose_zup_source, bvh_text_for, zup
    J = load_skeleton().num_joints
    rng = np.random.default_rng(0)
    euler = np.cumsum(rng.normal(0, 0.3, (frames, J, 3)), axis=0)
    path.write_text(bvh_text_for(a_pose_zup_source(), euler, np.tile(zup([0, 114.0, 0]), (frames, 1)),
                                 ["ZXY"] * J))
    return path


@pytest.fixture(scope="module")
def user_lib(tmp_path_factory):
    """What a user gets from `sequence import take.bvh --as take` then
    `sequence bridge toprock take` (issue item 8)."""
    from sequencer.cli import main
    d = tmp_path_factory.mktemp("userlib")
    bvh = _take_bvh(d / "take.bvh")
    lib = d / "lib"
    for args in (["import", bvh, "--as", "take", "--library", lib],
                 ["bridge", "toprock", "take", "--library", lib],
                 ["bridge", "take", "toprock", "--library", lib]):
        try:
            main([str(a) for a in args])
        except SystemExit as e:
            assert e.code in (0, None), args
    return lib


def test_lint_and_moves_accept_the_tools_own_user_library(capfd, user_lib):
    code, out, err = run(capfd, "moves", "--library", user_lib)
    assert code == 0, err
    assert "take" in out and "not a state" not in err
    code, out, err = run(capfd, "lint", "--library", user_lib)
    assert code in (0, 1), err          # 1: a violation found (the built-in clips of issue 15)
    assert "not a state" not in err and "error:" not in err, err


def test_an_error_in_a_user_manifest_names_the_users_file(capfd, tmp_path, user_lib):
    import shutil
    lib = tmp_path / "lib"
    shutil.copytree(user_lib, lib)
    man = lib / "library.toml"
    man.write_text(man.read_text().replace('kind = "oneshot"', 'kind = ["oneshot"]'))
    code, _, err = run(capfd, "check", ROOT / "scores" / "swipe.txt", "--no-bake", "--library", lib)
    assert code == 2
    assert str(man) in err and "assets/library.toml" not in err, err


# ---------------------------------------------------------------- library.toml

BAD_MANIFESTS = {
    "a list where a name is expected": ('name = "take"', 'name = ["take"]'),
    "a list where a clip is expected": ('clip = "take"', 'clip = ["take"]'),
    "NaN fps": ('kind = "oneshot"', 'kind = "oneshot"\nfps = nan'),
    "fps 1e-9": ('kind = "oneshot"', 'kind = "oneshot"\nfps = 1e-9'),
    "speed_default 1e-300": ('kind = "oneshot"', 'kind = "oneshot"\nspeed_default = 1e-300'),
    "speed_default as text": ('kind = "oneshot"', 'kind = "oneshot"\nspeed_default = "1"'),
    "fps as text 'thirty'": ("fps = 30", 'fps = "thirty"'),
    "a bridge end that is a list": ('from = "toprock"', 'from = ["toprock"]'),
}


@pytest.mark.parametrize("case", sorted(BAD_MANIFESTS))
def test_bad_user_manifests_are_refused_naming_the_file(capfd, tmp_path, user_lib, case):
    import shutil
    lib = tmp_path / "lib"
    shutil.copytree(user_lib, lib)
    man = lib / "library.toml"
    old, new = BAD_MANIFESTS[case]
    text = man.read_text()
    assert old in text, text
    man.write_text(text.replace(old, new, 1))
    code, _, err = run(capfd, "check", ROOT / "scores" / "swipe.txt", "--no-bake", "--library", lib)
    assert code == 2, err
    assert str(man) in err, err


def test_deep_nesting_and_a_folder_in_place_of_the_manifest(capfd, tmp_path):
    deep = tmp_path / "deep"
    deep.mkdir()
    (deep / "library.toml").write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    code, _, err = run(capfd, "check", ROOT / "scores" / "swipe.txt", "--no-bake", "--library", deep)
    assert code == 2 and "library.toml" in err, err
    folder = tmp_path / "folder"
    (folder / "library.toml").mkdir(parents=True)
    code, _, err = run(capfd, "check", ROOT / "scores" / "swipe.txt", "--no-bake", "--library", folder)
    assert code == 2 and "library.toml" in err, err


def test_builtin_manifest_types_are_checked(tmp_path):
    from sequencer.library.manifest import DEFAULT_LIBRARY_PATH, load_library
    text = DEFAULT_LIBRARY_PATH.read_text()
    # the first ``fps = 30`` / ``speed_max = <number>`` line, whatever the number is now
    for old, new in ((r"^fps = 30\b", 'fps = "thirty"'), (r"^fps = 30\b", "fps = true"),
                     (r"^speed_max = [0-9.]+", "speed_max = nan"),
                     (r"^speed_max = [0-9.]+", "speed_max = 1e300")):
        bad, n = re.subn(old, new, text, count=1, flags=re.M)
        assert n == 1, old                          # the replacement really happened
        p = tmp_path / "library.toml"
        p.write_text(bad)
        with pytest.raises(AssetError, match=str(p).replace("/", ".")):
            load_library(p, clip_dir=DEFAULT_LIBRARY_PATH.parent / "clips" / "built")


# ---------------------------------------------------------------- names (--as)

BAD_NAMES = ["../../../../elsewhere/important", "toprock", "", "my move", "0:00", "x2", "f30"]


@pytest.mark.parametrize("name", BAD_NAMES)
def test_import_as_refuses_bad_names_and_writes_nothing(capfd, tmp_path, name):
    bvh = _take_bvh(tmp_path / "take.bvh", frames=10)
    lib = tmp_path / "lib"
    code, _, err = run(capfd, "import", bvh, "--as", name, "--library", lib)
    assert code == 2, err
    assert "--as" in err
    assert not lib.exists()
    assert not (tmp_path / "elsewhere").exists() and not Path("/elsewhere").exists()


def test_import_as_a_builtin_name_with_shadow(capfd, tmp_path):
    bvh = _take_bvh(tmp_path / "take.bvh", frames=10)
    lib = tmp_path / "lib"
    code, _, err = run(capfd, "import", bvh, "--as", "toprock", "--shadow", "--library", lib)
    assert code == 0, err
    assert (lib / "clips" / "built" / "toprock.npz").exists()


def test_loop_as_refuses_a_path(capfd, tmp_path, user_lib):
    code, _, err = run(capfd, "loop", "take", "--as", "../evil", "--library", user_lib)
    assert code == 2 and "--as" in err, err
    assert not (user_lib / "clips" / "evil.npz").exists()


@pytest.mark.parametrize("fps", ["0", "1e9", "nan", "-30"])
def test_import_fps_bounds(capfd, tmp_path, fps):
    bvh = _take_bvh(tmp_path / "take.bvh", frames=10)
    lib = tmp_path / "lib"
    code, _, err = run(capfd, "import", bvh, "--as", "m", "--fps", fps, "--library", lib)
    assert code == 2, err
    assert not lib.exists()


def test_loop_cycles_zero_is_a_usage_error(capfd, user_lib):
    code, _, err = run(capfd, "loop", "take", "--cycles", "0", "--library", user_lib)
    assert code == 2, err


def test_a_failed_import_leaves_no_empty_clip_folder(capfd, tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT r\n{\n")
    lib = tmp_path / "lib"
    code, _, err = run(capfd, "import", bad, "--as", "m", "--library", lib)
    assert code == 2, err
    assert not (lib / "clips" / "built").exists()


# ---------------------------------------------------------------- the plan's length

LONG_SCORES = {
    "toprock speed 0.00001": "0:00 toprock speed 0.00001\n",
    "headspin.tick x1000 speed 0.001": "0:00 headspin.tick x1000 speed 0.001\n",
    "two requests for 7200s": "0:00 toprock for 7200s\n0:00 windmill for 7200s\n",
    "toprock x1000 speed 0.25": "0:00 toprock x1000 speed 0.25\n",
    "10,000 requests for 7200s": "0:00 toprock for 7200s\n" * 10_000,
}


@pytest.mark.parametrize("case", sorted(LONG_SCORES))
def test_too_long_plans_are_located_errors_before_any_frame_array(capfd, tmp_path, case):
    import tracemalloc
    p = tmp_path / "long.txt"
    p.write_text(LONG_SCORES[case])
    tracemalloc.start()
    try:
        code, _, err = run(capfd, "check", p)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert code == 2, err
    assert f"{p}:" in err and ("2:00:00" in err or "lowest speed" in err), err
    assert peak < 200 * 1024 * 1024, peak         # the bake never started


def test_the_limit_is_the_documented_two_hours(capfd, tmp_path):
    from sequencer.core.validate import MAX_DURATION_S
    from sequencer.score.language import MAX_DURATION_S as SCORE_LIMIT
    assert MAX_DURATION_S == SCORE_LIMIT == 7200
    p = tmp_path / "ok.txt"
    p.write_text("end 2:00:00\n0:00 toprock\n")     # exactly two hours is allowed
    code, _, err = run(capfd, "check", p, "--no-bake", "--json")
    assert code == 0, err


def test_a_speed_below_the_lowest_is_a_located_error(capfd, tmp_path):
    p = tmp_path / "slow.txt"
    p.write_text("end 0:10\n0:00 windmill speed 0.0001\n")
    code, _, err = run(capfd, "check", p, "--no-bake")
    assert code == 2 and f"{p}:2:" in err and "lowest speed" in err, err
    from sequencer.library.manifest import load_library
    lib = load_library()
    assert all(0 < s.speed_min <= s.speed_default <= s.speed_max for s in lib.states.values())


def test_the_trace_grows_linearly_with_the_requests(capfd, tmp_path):
    sizes = []
    for n in (200, 400):
        p = tmp_path / f"many{n}.txt"
        p.write_text("".join("0:00 toprock\n" if i % 2 else "0:00 windmill\n" for i in range(n)))
        code, out, err = run(capfd, "check", p, "--no-bake", "--json")
        assert code == 0, err
        sizes.append(len(out))
    assert sizes[1] < 2.3 * sizes[0], sizes         # it was n^2: 4x


# ---------------------------------------------------------------- output hygiene

def test_control_codes_in_a_title_are_escaped(capfd, tmp_path):
    p = tmp_path / "t.txt"
    p.write_text('title "\x1b[31mRED\u202e\u2028 [red]x[/red]"\n0:00 toprock\n', encoding="utf-8")
    code, out, err = run(capfd, "check", p, "--no-bake")
    assert code == 0, err
    assert "\x1b" not in out and "\u202e" not in out and "\u2028" not in out
    assert "\\x1b[31mRED\\u202e" in out and "[red]x[/red]" in out


def test_a_huge_bad_line_echoes_an_excerpt_around_the_caret(capfd, tmp_path):
    p = tmp_path / "big.txt"
    p.write_text("0:00 toprock\n0:01 " + "w" * 1_000_000 + " \x1b zz\n")
    code, _, err = run(capfd, "check", p, "--no-bake")
    assert code == 2
    assert len(err) < 2000 and "\x1b" not in err, len(err)
    assert "^" in err and "..." in err


def test_python_warnings_reach_the_user_as_one_line(capfd, tmp_path, monkeypatch):
    import warnings
    import sequencer.pipeline as pl
    real = pl.resolve_score

    def noisy(*a, **k):
        warnings.warn("a library said something", UserWarning)
        warnings.warn("overflow encountered", RuntimeWarning)
        warnings.warn("casting complex values discards the imaginary part", np.ComplexWarning)
        return real(*a, **k)
    monkeypatch.setattr(pl, "resolve_score", noisy)
    code, out, err = run(capfd, "check", ROOT / "scores" / "swipe.txt", "--no-bake")
    assert code == 0, err
    assert "warning: a library said something" in err and "warning: overflow" in err
    for raw in ("UserWarning", "RuntimeWarning", "ComplexWarning", "warnings.warn", ".py:"):
        assert raw not in err, err


def test_an_interrupt_while_printing_an_error_still_exits_130(tmp_path, monkeypatch):
    # K1: a first signal that lands inside the error printing escaped main (exit -2)
    import sequencer.cli as C
    said = []

    def say(text):
        said.append(text)
        if len(said) == 1:
            raise KeyboardInterrupt          # the signal arrives while the error is printed
    monkeypatch.setattr(C, "_say", say)
    bad = tmp_path / "bad.txt"
    bad.write_text("0:00 windmil\n")
    with pytest.raises(SystemExit) as e:
        C.main(["check", str(bad), "--no-bake"])
    assert e.value.code == 130 and said[-1] == "interrupted"


def test_a_deferred_interrupt_is_honoured_after_the_command(monkeypatch):
    # K1: a signal whose raise was deferred, with no later poll, still exits 130
    import sequencer.cli as C
    from sequencer.core import interrupt
    import sequencer.cli.check as chk
    real = chk.check.callback

    def cb(*a, **k):
        real(*a, **k)
        interrupt.requested.set()            # as the handler does inside a deferred block
    monkeypatch.setattr(chk.check, "callback", cb)
    monkeypatch.setattr(C, "_say", lambda text: None)
    try:
        with pytest.raises(SystemExit) as e:
            C.main(["check", str(ROOT / "scores" / "swipe.txt"), "--no-bake", "--json"])
        assert e.value.code == 130
    finally:
        interrupt.requested.clear()


# ---------------------------------------------------------------- clips

@pytest.mark.parametrize("damage", ["empty", "truncated", "not a zip"])
def test_a_damaged_user_clip_is_a_clear_error_not_an_interrupt(capfd, tmp_path, user_lib, damage):
    # C1: an empty clip made `check` exit 130 (click read its EOFError as an abort)
    import shutil
    lib = tmp_path / "lib"
    shutil.copytree(user_lib, lib)
    clip = lib / "clips" / "built" / "take.npz"
    data = clip.read_bytes()
    clip.write_bytes({"empty": b"", "truncated": data[: len(data) // 2], "not a zip": b"hello" * 50}[damage])
    p = tmp_path / "s.txt"
    p.write_text("0:00 toprock\n0:03 take\n")
    code, _, err = run(capfd, "check", p, "--library", lib)
    assert code == 2, err
    assert str(clip) in err and "interrupted" not in err and "pickled" not in err, err


# ---------------------------------------------------------------- I/O failures

class _FullDisk:
    """A file whose writes fail with ENOSPC after ``room`` bytes (a disk filling up)."""

    def __init__(self, f, room):
        self._f, self._room = f, room

    def write(self, b):
        if self._room - len(b) < 0:
            raise OSError(errno.ENOSPC, "No space left on device")
        self._room -= len(b)
        return self._f.write(b)

    def __getattr__(self, k):
        return getattr(self._f, k)

    def __enter__(self):
        return self

    def __exit__(self, *a):
        self._f.close()


def test_a_full_disk_during_bake_is_an_output_error_and_leaves_nothing(capfd, tmp_path, monkeypatch):
    import builtins
    from sequencer.core import files
    real_open = builtins.open
    monkeypatch.setattr(files, "open", lambda p, *a, **k: _FullDisk(real_open(p, *a, **k), 20_000),
                        raising=False)
    out = tmp_path / "out"
    code, _, err = run(capfd, "bake", ROOT / "scores" / "swipe.txt", "-o", out / "s.npz")
    assert code == 1, err
    assert "No space left" in err and str(out / "s.npz") in err
    assert "Exception ignored" not in err and "seek of closed file" not in err
    assert list(out.iterdir()) == []


def test_a_read_only_folder_is_an_output_error(capfd, tmp_path, monkeypatch):
    import tempfile
    def refuse(*a, **k):
        raise PermissionError(errno.EROFS, "Read-only file system")
    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    code, _, err = run(capfd, "bake", ROOT / "scores" / "swipe.txt", "-o", tmp_path / "s.npz")
    assert code == 1 and "Read-only file system" in err and str(tmp_path / "s.npz") in err, err
    assert list(tmp_path.iterdir()) == []


def test_an_output_name_that_is_a_folder(capfd, tmp_path):
    from sequencer.core.errors import OutputError
    from sequencer.core.files import atomic_write
    (tmp_path / "f.0003.png").mkdir()
    with pytest.raises(OutputError, match="is a directory"):
        with atomic_write(tmp_path / "f.0003.png") as f:
            f.write(b"x")
    code, _, err = run(capfd, "bake", ROOT / "scores" / "swipe.txt", "-o", tmp_path / "f.0003.png")
    assert code == 2 and "directory" in err, err       # click: -o must be a file
    no_part_files(tmp_path)


def test_a_full_disk_during_an_exr_frame_leaves_no_part(tmp_path, monkeypatch):
    OpenEXR = pytest.importorskip("OpenEXR")
    from sequencer.core.errors import OutputError
    from sequencer.render.writers import ExrSequenceWriter

    class Full:
        def __init__(self, *a):
            pass

        def __enter__(self):
            return self

        def __exit__(self, *a):
            return False

        def write(self, name):
            Path(name).write_bytes(b"half an image")
            raise RuntimeError(f'Failed to write pixel data to image file "{name}". '
                               "No space left on device.")
    w = ExrSequenceWriter(tmp_path / "f.####.exr")
    monkeypatch.setattr(OpenEXR, "File", Full)
    rgba = np.zeros((4, 4, 4), np.uint8)
    with pytest.raises(OutputError, match="No space left"):
        w.write(0, rgba=rgba, depth=np.zeros((4, 4), np.float32))
    w.abort()
    assert list(tmp_path.iterdir()) == []


def test_an_ffmpeg_disk_failure_is_an_output_error():
    from sequencer.core.errors import OutputError, RenderError
    from sequencer.render.writers import _ffmpeg_error
    assert isinstance(_ffmpeg_error("ffmpeg failed: Error writing trailer: No space left on device"),
                      OutputError)
    assert type(_ffmpeg_error("ffmpeg failed: unknown encoder")) is RenderError


def test_temporary_files_are_known_to_the_emergency_exit(tmp_path):
    # W1: every .part from atomic_write is registered until it is renamed or removed
    from sequencer.core import interrupt
    from sequencer.core.files import atomic_write
    with atomic_write(tmp_path / "a.txt", "w") as f:
        tmp = f.name
        assert tmp in interrupt._temps
        f.write("x")
    assert tmp not in interrupt._temps
    with pytest.raises(ValueError):
        with atomic_write(tmp_path / "b.txt", "w") as f:
            tmp = f.name
            raise ValueError
    assert tmp not in interrupt._temps and not Path(tmp).exists()


# ---------------------------------------------------------------- messages

HINTS = {
    "0:02 bail\n": "is internal",
    "0:02 recover\n": "is internal",
    "f-1 toprock\n": "a frame time is 'f' and a whole frame number",
    "1e309 toprock\n": "exponent notation is not a time",
}


@pytest.mark.parametrize("line", sorted(HINTS))
def test_hints_say_what_is_wrong(capfd, tmp_path, line):
    p = tmp_path / "s.txt"
    p.write_text("0:00 toprock\n" + line)
    code, _, err = run(capfd, "check", p, "--no-bake")
    assert code == 2 and HINTS[line] in err, err
    assert "put a space" not in err and "unknown directive" not in err, err


def test_a_bug_is_one_line_not_a_traceback(capfd, monkeypatch):
    import sequencer.pipeline as pl
    monkeypatch.setattr(pl, "resolve_score", lambda *a, **k: {}["boom"])
    code, _, err = run(capfd, "check", ROOT / "scores" / "swipe.txt", "--no-bake")
    assert code == 1 and "internal error" in err and "KeyError" in err, err
    monkeypatch.setenv("SEQUENCER_DEBUG", "1")
    from sequencer.cli import main
    with pytest.raises(KeyError):
        main(["check", str(ROOT / "scores" / "swipe.txt"), "--no-bake"])


def test_ffmpeg_dies_with_a_sigkilled_parent(tmp_path):
    # W3: ffmpeg runs in its own session (a terminal's Ctrl-C must not cut it mid-write), so
    # only PR_SET_PDEATHSIG stops it when we are SIGKILLed
    import signal
    import subprocess
    import sys
    import time
    code = ("import sys, time\nfrom sequencer.render.writers import Mp4Writer\n"
            f"w = Mp4Writer({str(tmp_path / 'v.mp4')!r}, (64, 36), 24)\n"
            "print(w.proc.pid, flush=True)\ntime.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    child = int(parent.stdout.readline())
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    for _ in range(100):
        try:
            with open(f"/proc/{child}/stat") as f:
                stat = f.read().rsplit(")", 1)[1].split()
        except (ProcessLookupError, FileNotFoundError):
            return                                   # gone (reaped by init)
        if stat[0] == "Z":
            # a zombie's exit code (field 52): killed by SIGKILL, not finished on EOF
            # (which would have completed the .part it was writing)
            assert int(stat[-1]) & 0x7F == signal.SIGKILL, stat[-1]
            return
        time.sleep(0.05)
    os.kill(child, signal.SIGKILL)
    pytest.fail("ffmpeg outlived its SIGKILLed parent")
