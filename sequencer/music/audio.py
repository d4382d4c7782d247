"""Audio files in and out: load a track to mono float32 at a chosen rate, write WAV/FLAC.

Decoding goes through soundfile (libsndfile: WAV, FLAC, OGG/Vorbis, MP3 and more). A file
libsndfile cannot open (AAC/M4A, an odd MP3) falls back to the ffmpeg binary that
imageio-ffmpeg ships, decoding to raw float32 through a pipe. Resampling is soxr (the
resampler librosa uses), so a given file always gives the same samples.

Every problem is an ``AudioError`` (an ``AssetError``) that names the file. The score
parser, which knows where ``music "x.wav"`` stands, calls ``err.located(...)`` to get the
same error as a ``path:line:col`` diagnostic.

Limits, checked before the samples are decoded (from the file size and the header):

- ``MAX_BYTES``: the file may be at most 512 MiB.
- ``MAX_DURATION_S``: at most 30 minutes of audio (a battle set is minutes long; 30 min
  of mono float32 at 48 kHz is 350 MB). Multichannel files are downmixed block by block,
  so only the mono signal is ever held in memory.
- ``SILENCE_DBFS``: a track whose RMS level over the whole file is below -60 dBFS
  (``SILENCE_RMS`` = 0.001 of full scale) is "silent" and refused: a music directive that
  points at silence is a mistake (a wrong export, a muted stem).
"""
from __future__ import annotations

import os
import re
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sequencer.core.errors import AssetError, Diagnostic

__all__ = ["AudioError", "Audio", "AudioInfo", "probe", "load", "write_audio",
           "MAX_BYTES", "MAX_DURATION_S", "SILENCE_DBFS", "SILENCE_RMS", "DEFAULT_SR"]

MAX_BYTES = 512 * 1024 * 1024
MAX_DURATION_S = 1800.0
SILENCE_DBFS = -60.0
SILENCE_RMS = 10.0 ** (SILENCE_DBFS / 20.0)
DEFAULT_SR = 22050
_MIN_SR, _MAX_SR = 8000, 192000


class AudioError(AssetError):
    """A track that cannot be used. ``path`` is the audio file, ``reason`` the bare cause."""

    def __init__(self, path: str | os.PathLike, reason: str, diagnostics=()):
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}", diagnostics)

    def located(self, score_path: str, line: int, col: int, length: int = 1,
                source_line: str | None = None) -> "AudioError":
        """The same error as a diagnostic at ``score_path:line:col`` (1-based), for the
        score parser: ``raise err.located(path, tok.line, tok.col, len(tok.text), text)``
        or collect ``err.located(...).diagnostics[0]`` into its report."""
        d = Diagnostic(score_path, line, col, f"music {self.path}: {self.reason}", "error",
                       max(1, length), source_line)
        return AudioError(self.path, self.reason, [d])


@dataclass(frozen=True)
class AudioInfo:
    """What the header says, before decoding: duration (s), native rate, channels."""
    path: str
    duration_s: float
    sr: int
    channels: int
    format: str


@dataclass(frozen=True, eq=False)
class Audio:
    """Decoded mono audio: float32 samples in [-1, 1] at ``sr`` Hz."""
    samples: np.ndarray
    sr: int
    path: str | None = None

    @property
    def duration_s(self) -> float:
        return len(self.samples) / float(self.sr)

    def rms(self) -> float:
        if len(self.samples) == 0:
            return 0.0
        x = self.samples.astype(np.float64)
        return float(np.sqrt(np.mean(x * x)))


def _ffmpeg() -> str:
    import imageio_ffmpeg
    return imageio_ffmpeg.get_ffmpeg_exe()


_DURATION_RE = re.compile(r"Duration:\s*(\d+):(\d+):(\d+(?:\.\d+)?)")
_STREAM_RE = re.compile(r"Audio:.*?(\d+) Hz(?:, ([^,]+))?")


def _probe_ffmpeg(path: Path) -> AudioInfo:
    """Header of a file libsndfile cannot read, from `ffmpeg -i` (it prints and exits 1)."""
    try:
        proc = subprocess.run([_ffmpeg(), "-hide_banner", "-nostdin", "-i", str(path)],
                              capture_output=True, text=True, errors="replace", timeout=60)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise AudioError(path, f"cannot read audio: {e}") from None
    m, s = _DURATION_RE.search(proc.stderr), _STREAM_RE.search(proc.stderr)
    if m is None or s is None:
        raise AudioError(path, "cannot read audio: not a sound file this build can decode "
                               "(WAV, FLAC, OGG and MP3 are supported)")
    dur = int(m.group(1)) * 3600 + int(m.group(2)) * 60 + float(m.group(3))
    layout = (s.group(2) or "").strip()
    channels = 1 if layout == "mono" else 2
    return AudioInfo(str(path), dur, int(s.group(1)), channels, "ffmpeg")


def _check_file(path: Path, max_bytes: int) -> None:
    if not path.exists():
        raise AudioError(path, "no such audio file")
    if not path.is_file():
        raise AudioError(path, "not a file")
    size = path.stat().st_size
    if size == 0:
        raise AudioError(path, "cannot read audio: the file is empty")
    if size > max_bytes:
        raise AudioError(path, f"audio file too large: {size} bytes, the limit is {max_bytes}")


def probe(path: str | os.PathLike, *, max_bytes: int = MAX_BYTES) -> AudioInfo:
    """The file's duration, rate and channels without decoding it; AudioError if unusable."""
    import soundfile as sf
    path = Path(path)
    _check_file(path, max_bytes)
    try:
        i = sf.info(str(path))
    except (sf.LibsndfileError, RuntimeError, TypeError):
        info = _probe_ffmpeg(path)
    else:
        info = AudioInfo(str(path), float(i.duration), int(i.samplerate), int(i.channels),
                         str(i.format))
    if not (info.duration_s > 0):
        raise AudioError(path, "cannot read audio: it holds no samples")
    return info


def _decode_ffmpeg(path: Path, sr: int) -> np.ndarray:
    cmd = [_ffmpeg(), "-hide_banner", "-nostdin", "-loglevel", "error", "-i", str(path),
           "-vn", "-ac", "1", "-ar", str(sr), "-f", "f32le", "pipe:1"]
    try:
        proc = subprocess.run(cmd, capture_output=True, timeout=600)
    except (OSError, subprocess.TimeoutExpired) as e:
        raise AudioError(path, f"cannot decode audio: {e}") from None
    if proc.returncode != 0:
        msg = proc.stderr.decode("utf-8", "replace").strip().splitlines()
        raise AudioError(path, "cannot decode audio: " + (msg[-1] if msg else "ffmpeg failed"))
    return np.frombuffer(proc.stdout, dtype="<f4").astype(np.float32)


def _resample(x: np.ndarray, sr_in: int, sr_out: int) -> np.ndarray:
    if sr_in == sr_out:
        return x
    import soxr
    return soxr.resample(x, sr_in, sr_out, quality="HQ").astype(np.float32)


def _read_mono(path: Path, block: int = 1 << 20) -> np.ndarray:
    import soundfile as sf
    parts = []
    try:
        with sf.SoundFile(str(path)) as f:
            while True:
                data = f.read(block, dtype="float32", always_2d=True)
                if len(data) == 0:
                    break
                parts.append(data.mean(axis=1, dtype=np.float32))
    except (sf.LibsndfileError, RuntimeError) as e:
        raise AudioError(path, f"cannot decode audio: {e}") from None
    return np.concatenate(parts) if parts else np.zeros(0, np.float32)


def load(path: str | os.PathLike, sr: int = DEFAULT_SR, *,
         max_duration_s: float = MAX_DURATION_S, max_bytes: int = MAX_BYTES,
         allow_silent: bool = False) -> Audio:
    """Decode ``path`` to mono float32 at ``sr`` Hz (channels averaged).

    Raises ``AudioError`` for a missing, empty, oversized, too long, unreadable or (unless
    ``allow_silent``) silent file. Size and duration are checked before decoding.
    """
    path = Path(path)
    if not (_MIN_SR <= int(sr) <= _MAX_SR):
        raise AudioError(path, f"sample rate {sr} is out of range ({_MIN_SR} to {_MAX_SR} Hz)")
    info = probe(path, max_bytes=max_bytes)
    if info.duration_s > max_duration_s:
        raise AudioError(path, f"track too long: {info.duration_s:.1f} s, the limit is "
                               f"{max_duration_s:g} s")
    if info.format == "ffmpeg":
        x = _decode_ffmpeg(path, int(sr))
    else:
        x = _resample(_read_mono(path), info.sr, int(sr))
    if x.size == 0:
        raise AudioError(path, "cannot read audio: it holds no samples")
    if not np.all(np.isfinite(x)):
        raise AudioError(path, "cannot read audio: it holds NaN or infinite samples")
    audio = Audio(np.ascontiguousarray(x, dtype=np.float32), int(sr), str(path))
    if not allow_silent:
        level = audio.rms()
        if level < SILENCE_RMS:
            db = -np.inf if level == 0 else 20 * np.log10(level)
            raise AudioError(path, f"the track is silent (RMS {db:.1f} dBFS, below "
                                   f"{SILENCE_DBFS:g} dBFS)")
    return audio


OGG_BLOCK_FRAMES = 1 << 15   # frames per write to the Vorbis encoder (see write_audio)


def write_audio(path: str | os.PathLike, samples: np.ndarray, sr: int,
                subtype: str | None = None) -> Path:
    """Write mono or (n, channels) samples as WAV, FLAC or OGG Vorbis (by suffix), atomically.

    The file appears under its final name only once complete (temp file in the same
    folder, then ``os.replace``), mode 0644; the temp file is removed on any failure.
    WAV defaults to 16-bit PCM, FLAC to 16-bit, OGG to Vorbis at quality 0.4 (libsndfile
    gives each Ogg stream a random serial number, so an .ogg is not byte-deterministic:
    the showreel's is built once and committed).
    """
    import soundfile as sf
    path = Path(path)
    fmt = {".wav": "WAV", ".flac": "FLAC", ".ogg": "OGG"}.get(path.suffix.lower())
    if fmt is None:
        raise AudioError(path, "audio output must be .wav, .flac or .ogg")
    x = np.asarray(samples, dtype=np.float32)
    if not np.all(np.isfinite(x)):
        raise AudioError(path, "refusing to write NaN or infinite samples")
    x = np.clip(x, -1.0, 1.0)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix="." + path.name + ".", suffix=".part")
    os.close(fd)
    try:
        if fmt == "OGG":
            # in blocks: libsndfile's Vorbis encoder crashes the process (SIGSEGV) when
            # handed a long track in one write (a 118 s mono track at 22.05 kHz did)
            with sf.SoundFile(tmp, "w", int(sr), 1 if x.ndim == 1 else x.shape[1],
                              format=fmt, subtype=subtype or "VORBIS",
                              compression_level=0.6) as out:
                for start in range(0, len(x), OGG_BLOCK_FRAMES):
                    out.write(x[start:start + OGG_BLOCK_FRAMES])
        else:
            sf.write(tmp, x, int(sr), format=fmt, subtype=subtype or "PCM_16")
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException as e:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(e, (sf.LibsndfileError, OSError)):
            raise AudioError(path, f"cannot write audio: {e}") from None
        raise
    return path
