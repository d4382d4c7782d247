"""Deterministic synthetic tracks with known beats: a click track and a drum breakbeat.

Tests and the showreel need music whose beat and downbeat times are known exactly, and
the repository must not depend on third-party audio, so the showreel track is generated
here (``python -m sequencer.music.synth --showreel assets/music/showreel.flac``).

Written by hand rather than with a library: the drum voices are a few lines of numpy
each (an exponentially decaying sine sweep for the kick, filtered noise plus a tone for
the snare, high-passed noise for the hats), and what matters is that every hit lands at
a sample index computed from the tempo curve, which no synth library exposes more simply.

Tempo curve: ``bpm`` at t=0 moving linearly to ``ramp_to`` at the end of the track; the
beat phase is the integral of the tempo, and beat k falls where the phase reaches k. Swing
delays every off-beat eighth by ``swing`` beats (1/6 is a triplet feel) and every odd
sixteenth by half that. Randomness (noise, velocity humanisation) comes from
``numpy.random.default_rng(seed)``, so the same arguments give the same samples.
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass

import numpy as np

__all__ = ["SynthTrack", "beat_times", "click_track", "drum_track", "showreel_track",
           "write_track", "SHOWREEL_BPM", "SHOWREEL_BARS", "SHOWREEL_FIRST_BEAT"]

SHOWREEL_BPM = 95.0
SHOWREEL_BARS = 46
SHOWREEL_FIRST_BEAT = 0.5
SHOWREEL_SR = 22050


@dataclass(frozen=True, eq=False)
class SynthTrack:
    """samples: mono float32; beats, downbeats: the true times (s); tempo: the mean bpm."""
    samples: np.ndarray
    sr: int
    beats: np.ndarray
    downbeats: np.ndarray
    tempo: float

    @property
    def duration_s(self) -> float:
        return len(self.samples) / self.sr


def _phase_time(k: np.ndarray, bpm: float, ramp_to: float | None, duration: float,
                first_beat: float) -> np.ndarray:
    """Time at which the beat phase reaches k (k beats after ``first_beat``)."""
    f0 = bpm / 60.0
    if ramp_to is None or abs(ramp_to - bpm) < 1e-12:
        return first_beat + k / f0
    # tempo(t) = f0 + a t (beats/s), phase(t) = f0 (t - t0) + a/2 ((t^2 - t0^2))
    a = (ramp_to - bpm) / 60.0 / duration
    t0 = first_beat
    c = -(k + f0 * t0 + 0.5 * a * t0 * t0)
    return (-f0 + np.sqrt(f0 * f0 - 2.0 * a * c)) / a


def beat_times(bpm: float, duration: float, first_beat: float = 0.5,
               ramp_to: float | None = None, subdivision: int = 1) -> np.ndarray:
    """Times of every 1/subdivision beat from ``first_beat`` up to ``duration`` s."""
    n = int(math.ceil(duration * max(bpm, ramp_to or bpm) / 60.0 * subdivision)) + 2
    t = _phase_time(np.arange(n) / subdivision, bpm, ramp_to, duration, first_beat)
    return t[t < duration]


def _click(sr: int, freq: float, length_s: float = 0.03) -> np.ndarray:
    n = int(sr * length_s)
    t = np.arange(n) / sr
    return (np.sin(2 * np.pi * freq * t) * np.exp(-t / 0.005)).astype(np.float32)


def _kick(sr: int, rng) -> np.ndarray:
    n = int(sr * 0.35)
    t = np.arange(n) / sr
    f = 45.0 + 95.0 * np.exp(-t / 0.04)
    phase = 2 * np.pi * np.cumsum(f) / sr
    body = np.sin(phase) * np.exp(-t / 0.12)
    click = rng.standard_normal(n) * np.exp(-t / 0.002) * 0.3
    return (body + click).astype(np.float32)


def _noise_hit(sr: int, rng, length_s: float, decay_s: float, highpass: bool) -> np.ndarray:
    from scipy.signal import butter, sosfilt
    n = int(sr * length_s)
    t = np.arange(n) / sr
    x = rng.standard_normal(n)
    sos = butter(4, 6000 if highpass else 1500, "highpass" if highpass else "lowpass",
                 fs=sr, output="sos") if sr > 13000 else None
    if sos is not None:
        x = sosfilt(sos, x)
    return (x * np.exp(-t / decay_s)).astype(np.float32)


def _snare(sr: int, rng) -> np.ndarray:
    n = int(sr * 0.25)
    t = np.arange(n) / sr
    tone = np.sin(2 * np.pi * 185.0 * t) * np.exp(-t / 0.05)
    return (0.6 * tone + 0.8 * _noise_hit(sr, rng, 0.25, 0.06, False)).astype(np.float32)


def _mix(out: np.ndarray, hit: np.ndarray, t: float, sr: int, gain: float) -> None:
    i = int(round(t * sr))
    if i >= len(out) or i < 0:
        return
    j = min(len(out), i + len(hit))
    out[i:j] += gain * hit[: j - i]


def _normalise(x: np.ndarray, peak: float = 0.8) -> np.ndarray:
    m = float(np.max(np.abs(x))) if len(x) else 0.0
    return (x * (peak / m)).astype(np.float32) if m > 0 else x.astype(np.float32)


def _grid(bpm, duration, first_beat, ramp_to, beats_per_bar):
    beats = beat_times(bpm, duration, first_beat, ramp_to)
    return beats, beats[::beats_per_bar]


def click_track(bpm: float, duration: float, sr: int = 22050, first_beat: float = 0.5,
                ramp_to: float | None = None, beats_per_bar: int = 4) -> SynthTrack:
    """A metronome: a 30 ms click on every beat, the downbeat click louder and higher."""
    beats, down = _grid(bpm, duration, first_beat, ramp_to, beats_per_bar)
    out = np.zeros(int(round(duration * sr)), np.float32)
    hi, lo = _click(sr, 1500.0), _click(sr, 1000.0)
    for i, t in enumerate(beats):
        _mix(out, hi if i % beats_per_bar == 0 else lo, t, sr, 1.0 if i % beats_per_bar == 0
             else 0.6)
    mean_bpm = bpm if ramp_to is None else 0.5 * (bpm + ramp_to)
    return SynthTrack(_normalise(out), sr, beats, down, mean_bpm)


# 16 steps per bar. Kick on 1, 3 and the "and" of 3; snare on 2 and 4 with ghost notes on
# the "a" of 2 and of 4; closed hats on the eighths, an open hat on the "and" of 4.
_KICK = {0: 1.0, 8: 0.8, 10: 0.6}
_SNARE = {4: 1.0, 12: 1.0, 7: 0.2, 15: 0.25}
_HAT = {s: (0.5 if s % 4 == 0 else 0.35) for s in range(0, 16, 2)}


def drum_track(bpm: float, duration: float, sr: int = 22050, first_beat: float = 0.5,
               swing: float = 0.0, ramp_to: float | None = None, seed: int = 0,
               humanise_s: float = 0.0, bass: bool = False) -> SynthTrack:
    """A 4/4 breakbeat (kick, snare, hats; optionally a bass line on the roots).

    swing: off-beat eighths delayed by that fraction of a beat (0 to 0.3); humanise_s:
    the standard deviation of random timing jitter on hats and ghost notes (the kick and
    the snare backbeat stay exact, so the true beats stay true).
    """
    if not 0.0 <= swing <= 0.3:
        raise ValueError("swing must be in [0, 0.3] beats")
    rng = np.random.default_rng(seed)
    beats, down = _grid(bpm, duration, first_beat, ramp_to, 4)
    n_steps = int(math.ceil(duration * max(bpm, ramp_to or bpm) / 60.0 * 4)) + 8
    steps = _phase_time(np.arange(n_steps) / 4.0, bpm, ramp_to, duration, first_beat)
    out = np.zeros(int(round(duration * sr)), np.float32)
    kick, snare = _kick(sr, rng), _snare(sr, rng)
    hats = [_noise_hit(sr, rng, 0.08, 0.015, True) for _ in range(4)]
    ohat = _noise_hit(sr, rng, 0.3, 0.12, True)
    roots = (55.0, 55.0, 65.41, 49.0)  # A1 A1 C2 G1, one per bar
    for i, t in enumerate(steps[:-1]):
        s = i % 16
        step_len = steps[i + 1] - t
        shift = 0.0
        if s % 4 == 2:
            shift = swing * 4 * step_len
        elif s % 2 == 1:
            shift = swing * 2 * step_len
        tt = t + shift
        if s in _KICK:
            _mix(out, kick, tt, sr, _KICK[s])
        if s in _SNARE:
            jit = rng.normal(0, humanise_s) if (humanise_s > 0 and _SNARE[s] < 0.5) else 0.0
            _mix(out, snare, tt + jit, sr, _SNARE[s] * 0.8)
        if s in _HAT:
            jit = rng.normal(0, humanise_s) if humanise_s > 0 else 0.0
            hit = ohat if s == 14 else hats[rng.integers(0, 4)]
            _mix(out, hit, tt + jit, sr, _HAT[s] * (0.8 + 0.2 * rng.random()))
        if bass and s in (0, 10):
            n = int(sr * min(0.6, 6 * step_len))
            ts = np.arange(n) / sr
            note = np.sin(2 * np.pi * roots[(i // 16) % 4] * ts) * np.minimum(1, ts / 0.005) \
                * np.exp(-ts / 0.3)
            _mix(out, note.astype(np.float32), tt, sr, 0.5)
    mean_bpm = bpm if ramp_to is None else 0.5 * (bpm + ramp_to)
    return SynthTrack(_normalise(out), sr, beats, down, mean_bpm)


def showreel_track(sr: int = SHOWREEL_SR) -> SynthTrack:
    """The showreel's breakbeat: 95 bpm, 46 bars (about 118 s: the showreel is about 1:50), slight swing, a bass line,
    bar 1 beat 1 at 0.5 s."""
    dur = SHOWREEL_FIRST_BEAT + SHOWREEL_BARS * 4 * 60.0 / SHOWREEL_BPM + 1.0
    return drum_track(SHOWREEL_BPM, dur, sr, SHOWREEL_FIRST_BEAT, swing=0.08, seed=95,
                      humanise_s=0.004, bass=True)


def write_track(track: SynthTrack, path) -> None:
    """Write a synthetic track as WAV or FLAC (by suffix), atomically, mode 0644."""
    from sequencer.music.audio import write_audio
    write_audio(path, track.samples, track.sr)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sequencer.music.synth",
                                 description="write a deterministic synthetic track")
    ap.add_argument("output", nargs="?", help="WAV or FLAC to write")
    ap.add_argument("--showreel", metavar="OUT", help="write the showreel breakbeat")
    ap.add_argument("--bpm", type=float, default=100.0)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--click", action="store_true", help="a click track instead of drums")
    ap.add_argument("--swing", type=float, default=0.0)
    ap.add_argument("--ramp-to", type=float, default=None)
    a = ap.parse_args(argv)
    from sequencer.core.errors import SequencerError
    try:
        if a.showreel:
            write_track(showreel_track(), a.showreel)
            print(f"wrote {a.showreel}")
        if a.output:
            tr = (click_track(a.bpm, a.seconds, ramp_to=a.ramp_to) if a.click else
                  drum_track(a.bpm, a.seconds, swing=a.swing, ramp_to=a.ramp_to))
            write_track(tr, a.output)
            print(f"wrote {a.output}")
    except (SequencerError, ValueError) as e:
        print(e.format() if hasattr(e, "format") else f"error: {e}", file=sys.stderr)
        return 2
    if not (a.showreel or a.output):
        ap.print_usage(sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
