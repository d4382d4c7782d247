"""Beat tracking: a track's tempo, beats and downbeats, with librosa.

Method (librosa 0.11):

1. Onset strength: ``librosa.onset.onset_strength`` on a mel spectrogram at 22 050 Hz,
   1024-sample FFT, 128-sample hop (5.8 ms frames).
2. Tempo: ``librosa.feature.tempo`` (autocorrelation tempogram, no prior, computed once
   on a 512-sample hop envelope), globally and frame by frame (``aggregate=None``, 8 s
   windows, median-filtered over 4 s) so that a ramp is followed. The global tempo is then folded by octaves into ``TEMPO_OCTAVE``
   = [72, 144) bpm: breaking is danced to breaks of about 80-140 bpm, and a break's
   kick/snare pattern repeats every two beats, so trackers often report half the tempo.
   The frame-by-frame curve is folded into [0.7, 1.4) times the global tempo.
3. Beats: ``librosa.beat.beat_track`` (Ellis' dynamic programme) given the time-varying
   tempo; each beat is then moved to the strongest onset within +-40 ms of a finer onset
   envelope (256-point FFT, 32-sample hop = 1.5 ms, parabolic interpolation), because
   the coarse envelope lags the hits by about 10 ms (its 46 ms window) and the dynamic
   programme places beats on its frames.
   The ends, where the dynamic programme is least constrained, are then tidied: an end
   beat with no onset near it (weaker than half the median beat's onset) or off the
   local period by more than 10 % is dropped, and each end is extended one local
   period at a time while a strong onset is there.
   Then the beat phase is checked against the low band (``_beat_phase``): when the
   kick, the bass or a low drum hits clearly harder (``PHASE_GAIN`` = 1.3 times) a
   sixteenth or an eighth away from the chosen beats, the beats move there. The dynamic
   programme follows the loudest onsets, and where the busiest voice plays between the
   beats it locks off the pulse with the tempo right: on the Candombe recording in
   tests/data/music it sat one sixteenth late (F-measure 0.00); moved, F is 1.00. On
   breakbeats the kick is on the beat and nothing moves (docs/benchmarks.md).
   A track with no pulse is refused (``AudioError``, "no steady beat"): when the onset
   strength at the beats is under ``MIN_SALIENCE`` = 1.5 times its mean over the track
   (noise scores about 1.5, drums 20 and more), or the median onset strength at the
   beats is under ``MIN_ONSET`` = 0.5 (librosa's dB-flux units; a sustained tone scores
   0.1). Both are heuristics.
4. Tempo reported: 60 / the median beat interval.
5. Downbeats: 4/4 assumed. For each of the 4 beat phases, the mean low-band energy
   (30-120 Hz: the kick drum and the bass; a 4096-point STFT) in the 60 ms after its
   beats, plus half the mean full-band onset strength at them (for tracks without a
   kick, such as a click track with an accented "one"), each scaled to its maximum over
   the beats; the phase with the largest score holds the downbeats. The "one" of a break
   is where the kick and the bass land hardest. This is a heuristic: a track whose
   heaviest kick is on "three" gets its bars shifted by two beats (say so in the score
   with a known grid, ``tempo 96 offset 0.35s``).

The beat tracker returns a ``BeatGrid`` in track time, ``source="audio"``, offset 0
(the caller applies the score's offset with ``grid.with_offset``).
"""
from __future__ import annotations

import os

import numpy as np

from sequencer.music.audio import Audio, AudioError, load
from sequencer.music.grid import BeatGrid
from sequencer.music.numba_lock import numba_cache_lock

__all__ = ["analyse", "SR", "HOP", "TEMPO_OCTAVE"]

SR = 22050
HOP = 128
TEMPO_HOP = 512
N_FFT = 1024
FINE_HOP = 32
FINE_N_FFT = 256
TEMPO_OCTAVE = (72.0, 144.0)
SNAP_S = 0.04
WEAK_END = 0.5
END_TOLERANCE = 0.1
MIN_SALIENCE = 1.5
MIN_ONSET = 0.5
LOW_HZ = 120.0
PHASE_GAIN = 1.3


def _onsets(y: np.ndarray, sr: int):
    import librosa
    full = librosa.onset.onset_strength(y=y, sr=sr, hop_length=HOP, n_fft=N_FFT, n_mels=128)
    fine = librosa.onset.onset_strength(y=y, sr=sr, hop_length=FINE_HOP, n_fft=FINE_N_FFT,
                                        n_mels=24)
    # low band energy (kick, bass): power below LOW_HZ, 4096-point FFT for the resolution
    spec = np.abs(librosa.stft(y, n_fft=4096, hop_length=HOP)) ** 2
    freqs = librosa.fft_frequencies(sr=sr, n_fft=4096)
    low = spec[(freqs > 30) & (freqs < LOW_HZ)].sum(axis=0)
    return full.astype(np.float64), fine.astype(np.float64), low.astype(np.float64)


def _tempo_curve(y: np.ndarray, sr: int, n_frames: int) -> tuple[float, np.ndarray]:
    """Global tempo (folded into TEMPO_OCTAVE) and a per-frame tempo curve on the HOP
    frame grid, from one autocorrelation tempogram at the coarser TEMPO_HOP."""
    import librosa
    from scipy.ndimage import median_filter
    env = librosa.onset.onset_strength(y=y, sr=sr, hop_length=TEMPO_HOP)
    tg = librosa.feature.tempogram(onset_envelope=env, sr=sr, hop_length=TEMPO_HOP,
                                   win_length=int(round(8.0 * sr / TEMPO_HOP)))
    glob = float(librosa.feature.tempo(tg=tg, sr=sr, hop_length=TEMPO_HOP)[0])
    lo, hi = TEMPO_OCTAVE
    while glob < lo:
        glob *= 2
    while glob >= hi:
        glob /= 2
    local = np.asarray(librosa.feature.tempo(tg=tg, sr=sr, hop_length=TEMPO_HOP,
                                             aggregate=None), dtype=np.float64).reshape(-1)
    for _ in range(3):
        local = np.where(local >= 1.4 * glob, local / 2, local)
        local = np.where(local < 0.7 * glob, local * 2, local)
    local = median_filter(local, size=int(4.0 * sr / TEMPO_HOP) | 1, mode="nearest")
    t_fine = np.arange(n_frames) * HOP / sr
    t_coarse = np.arange(len(local)) * TEMPO_HOP / sr
    return glob, np.interp(t_fine, t_coarse, local)


def _snap(frames: np.ndarray, fine: np.ndarray, sr: int) -> tuple[np.ndarray, np.ndarray]:
    """Beat frames (HOP) -> seconds at the strongest fine-envelope onset within +-SNAP_S,
    refined between frames by parabolic interpolation; and that onset's strength."""
    w = int(round(SNAP_S * sr / FINE_HOP))
    out, strength = [], []
    for f in frames:
        c = int(round(f * HOP / FINE_HOP))
        lo, hi = max(0, c - w), min(len(fine), c + w + 1)
        k = lo + int(np.argmax(fine[lo:hi]))
        delta = 0.0
        if 0 < k < len(fine) - 1:
            a, b, cc = fine[k - 1], fine[k], fine[k + 1]
            den = a - 2 * b + cc
            if den < 0:
                delta = float(np.clip(0.5 * (a - cc) / den, -0.5, 0.5))
        out.append((k + delta) * FINE_HOP / sr)
        strength.append(fine[k])
    return np.array(out, dtype=np.float64), np.array(strength, dtype=np.float64)


def _peak_near(fine: np.ndarray, t: float, sr: int) -> tuple[float, float]:
    """(time, strength) of the strongest fine-envelope onset within +-SNAP_S of t."""
    t_s, st = _snap(np.array([int(round(t * sr / HOP))]), fine, sr)
    return float(t_s[0]), float(st[0])


def _fix_ends(beats: np.ndarray, strength: np.ndarray, fine: np.ndarray, sr: int,
              duration: float) -> np.ndarray:
    """Tidy the two ends, where the dynamic programme is least constrained.

    Drop an end beat with no onset near it (strength under ``WEAK_END`` of the median
    beat's) or whose interval to its neighbour is off the local period (median of the
    next 4 intervals) by more than ``END_TOLERANCE``; then extend each end by one local
    period at a time while a strong onset (``WEAK_END`` of the median) is there.
    """
    ref = float(np.median(strength))
    b, st = list(beats), list(strength)

    def bad_end(i_end, i_in):
        if st[i_end] < WEAK_END * ref:
            return True
        sl = slice(1, 5) if i_in == 1 else slice(-5, -1)
        period = float(np.median(np.abs(np.diff(b[sl])))) if len(b) > 5 else None
        return period is not None and abs(abs(b[i_end] - b[i_in]) - period) > END_TOLERANCE * period

    while len(b) > 5 and bad_end(0, 1):
        b.pop(0), st.pop(0)
    while len(b) > 5 and bad_end(-1, -2):
        b.pop(), st.pop()
    if len(b) < 5:
        return np.array(b)
    for direction in (1, -1):
        for _ in range(64):
            edge = b[-1] if direction == 1 else b[0]
            period = float(np.median(np.diff(b[-5:] if direction == 1 else b[:5])))
            guess = edge + direction * period
            if not (SNAP_S <= guess <= duration - SNAP_S):
                break
            t, strength_t = _peak_near(fine, guess, sr)
            if strength_t < WEAK_END * ref or abs(t - guess) > END_TOLERANCE * period:
                break
            if direction == 1:
                b.append(t)
            else:
                b.insert(0, t)
    return np.array(b)


def _beat_phase(beats: np.ndarray, fine: np.ndarray, low: np.ndarray, sr: int) -> np.ndarray:
    """The beats moved by a sixteenth (k = -1, +1 or +2 quarters of the local beat) when
    the low band (kick, bass, a low drum) hits there clearly harder than on the beats the
    dynamic programme chose (``PHASE_GAIN`` times the mean low-band peak), then snapped
    again to the fine envelope.

    Why: the dynamic programme follows the strongest full-band onsets, and in music whose
    busiest, loudest voice plays between the beats (Candombe's chico drum, many
    syncopated patterns) it locks a sixteenth off the pulse while the tempo is right. The
    beat is where the low voices land; a break's kick is on the beat, so on breakbeats
    the chosen phase stays where it is."""
    if len(beats) < 4:
        return beats
    period = np.diff(beats)
    period = np.append(period, period[-1])
    after = int(round(0.06 * sr / HOP))

    def low_at(t):
        idx = np.clip(np.round(t * sr / HOP).astype(int), 0, len(low) - 1)
        return float(np.mean([low[i:i + after + 1].max() for i in idx]))

    base = low_at(beats)
    best_k, best = 0, base
    for k in (-1, 1, 2):
        v = low_at(beats + k * period / 4)
        if v > best:
            best_k, best = k, v
    if best_k == 0 or best < PHASE_GAIN * base:
        return beats
    moved = beats + best_k * period / 4
    moved = moved[(moved > 0) & (moved < (len(fine) - 1) * FINE_HOP / sr)]
    snapped, _ = _snap(np.round(moved * sr / HOP).astype(int), fine, sr)
    return np.unique(np.round(snapped, 6))


def _downbeat_phase(beats: np.ndarray, full: np.ndarray, low: np.ndarray, sr: int,
                    beats_per_bar: int) -> int:
    """The beat phase (0..beats_per_bar-1) with the most low-band energy in the 60 ms
    after its beats (relative to the track's mean) plus half its mean full-band onset."""
    idx = np.clip(np.round(beats * sr / HOP).astype(int), 0, len(full) - 1)
    after = int(round(0.06 * sr / HOP))
    lo = np.array([low[i:i + after + 1].max() for i in idx]) / (low.mean() + 1e-12)
    fu = np.array([full[max(0, i - 2):i + 3].max() for i in idx]) / (full.mean() + 1e-12)
    lo = lo / (lo.max() + 1e-12)
    fu = fu / (fu.max() + 1e-12)
    scores = [lo[p::beats_per_bar].mean() + 0.5 * fu[p::beats_per_bar].mean()
              for p in range(min(beats_per_bar, len(beats)))]
    return int(np.argmax(scores))


def analyse(source: str | os.PathLike | Audio | np.ndarray, sr: int | None = None,
            beats_per_bar: int = 4) -> BeatGrid:
    """Track the beats of a file, an ``Audio`` or a mono sample array (give ``sr``).

    Raises ``AudioError`` when the file cannot be used or when fewer than 2 bars of beats
    are found (no steady pulse).
    """
    import librosa
    if isinstance(source, Audio):
        y, rate, name = source.samples, source.sr, source.path or "<samples>"
    elif isinstance(source, np.ndarray):
        if sr is None:
            raise ValueError("give sr with a sample array")
        y, rate, name = np.asarray(source, dtype=np.float32), int(sr), "<samples>"
    else:
        a = load(source, SR)
        y, rate, name = a.samples, a.sr, str(source)
    if rate != SR:
        import soxr
        y = soxr.resample(y, rate, SR, quality="HQ").astype(np.float32)
    with numba_cache_lock():    # librosa's numba cache: one process at a time (numba_lock.py)
        full, fine, low = _onsets(y, SR)
        glob, local = _tempo_curve(y, SR, len(full))
        _, frames = librosa.beat.beat_track(onset_envelope=full, sr=SR, hop_length=HOP,
                                            bpm=local, units="frames", trim=False)
    frames = np.asarray(frames, dtype=int)
    if len(frames) < 2 * beats_per_bar:
        raise AudioError(name, f"no steady beat found ({len(frames)} beats)")
    at_beats = np.array([full[max(0, i - 2):i + 3].max() for i in frames])
    salience = float(at_beats.mean() / (full.mean() + 1e-12))
    if salience < MIN_SALIENCE or float(np.median(at_beats)) < MIN_ONSET:
        raise AudioError(name, f"no steady beat found (beat salience {salience:.2f}, "
                               f"onset strength {float(np.median(at_beats)):.2f}); give the "
                               "grid with 'tempo BPM offset S' instead")
    beats, strength = _snap(frames, fine, SR)
    beats = _fix_ends(beats, strength, fine, SR, len(y) / SR)
    beats = np.unique(np.round(beats, 6))
    if len(beats) < 2 * beats_per_bar:
        raise AudioError(name, "no steady beat found")
    beats = _beat_phase(beats, fine, low, SR)
    phase = _downbeat_phase(beats, full, low, SR, beats_per_bar)
    tempo = 60.0 / float(np.median(np.diff(beats)))
    return BeatGrid(tempo, beats, beats[phase::beats_per_bar], "audio", 0.0, beats_per_bar)
