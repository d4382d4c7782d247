"""Beat analyses take turns in librosa's numba kernels (sequencer/music/numba_lock.py):
two processes filling numba's compile cache at once can leave a pair of files that makes
every later process segfault (numba/numba#10128)."""
from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

from sequencer.music import synth
from sequencer.music.numba_lock import LOCK_NAME, lock_path, numba_cache_lock

ROOT = Path(__file__).resolve().parent.parent


def test_the_lock_lives_in_numbas_cache_folder(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    assert lock_path() == tmp_path / "cache" / LOCK_NAME
    with numba_cache_lock():
        assert lock_path().is_file()          # made on first use, the folder too
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    assert lock_path().name == LOCK_NAME and lock_path().parent != tmp_path / "cache"


def test_an_analysis_waits_while_another_process_holds_the_lock():
    """Another process holds the lock: the analysis in this one waits for it, then runs."""
    holder = subprocess.Popen(
        [sys.executable, "-c",
         "import sys\n"
         "from sequencer.music.numba_lock import numba_cache_lock\n"
         "print('ready', flush=True)\n"
         "sys.stdin.readline()\n"
         "with numba_cache_lock():\n"
         "    print('held', flush=True)\n"
         "    sys.stdin.readline()\n"],
        cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, stdin=subprocess.PIPE,
        stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "ready"
        from sequencer.music.track import analyse
        tr = synth.click_track(duration=8.0, bpm=120)
        analyse(tr.samples, sr=tr.sr)       # not waiting yet: the holder has not started
        t0 = time.monotonic()
        analyse(tr.samples, sr=tr.sr)
        took = time.monotonic() - t0         # (compiled now) how long one analysis takes
        holder.stdin.write("hold\n")
        holder.stdin.flush()
        assert holder.stdout.readline().strip() == "held"
        out = {}

        def run():
            out["grid"] = analyse(tr.samples, sr=tr.sr)
            out["done"] = time.monotonic()

        th = threading.Thread(target=run, daemon=True)
        th.start()
        time.sleep(max(3.0, 4 * took))       # far longer than an analysis takes
        assert th.is_alive() and "grid" not in out      # waiting for the lock
        released = time.monotonic()
        holder.stdin.write("\n")
        holder.stdin.flush()
        th.join(timeout=300)
        assert not th.is_alive() and out["done"] > released
        assert abs(out["grid"].tempo - 120.0) < 1.2
        assert len(out["grid"].beats) >= 14
    finally:
        holder.kill()
        holder.wait(timeout=30)


def test_without_a_usable_lock_file_the_analysis_still_runs(monkeypatch, tmp_path):
    """A cache folder that cannot hold the lock file (a file where the folder should be):
    no lock, the block runs."""
    blocker = tmp_path / "not-a-folder"
    blocker.write_text("")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(blocker))
    ran = []
    with numba_cache_lock():
        ran.append(True)
    assert ran == [True]
