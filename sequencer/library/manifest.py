"""The move library's graph definition: states, groups, bridges and limits, from a manifest.

This is the data the state machine runs on. It holds no motion: clip lengths, exit
points and speeds are declared in the manifest (``assets/library.toml``); the linter
(sequencer.checks.lint) checks them against the built clips. ``MoveLibrary.load_clips`` loads
the sampled clips for the baker.

Manifest rules (each gives an AssetError naming the file and what is wrong):
 1. ``[library]`` has ``fps`` (int > 0) and ``entry`` (the rest and entry state); its
    optional ``crossfade_frames`` (int >= 0, default 0) is the bridges' default.
 2. Every ``[[state]]`` has a unique ``name``, ``kind`` = "loop" | "oneshot", ``clip`` and
    ``frames`` (int >= 2: a loop's cycle length, a one-shot's length).
 3. ``speed_min`` <= ``speed_default`` <= ``speed_max`` (defaults 0.25, 1.0 and 1.5), each
    within ``SPEED_RANGE`` (0.05..10); a state's ``fps`` within 1..480 (a finite number).
    ``rate_limit`` (a state's or a bridge's physical rate limit, docs/fsm.md; a state's
    defaults to its speed_max, a bridge's to the lower of its ends') lies in SPEED_RANGE,
    and a state's is at least its speed_default; a direct edge has none.
    A score asking for less than ``speed_min`` is a located error (a typo for ``speed 1``
    would otherwise play a frozen move).
 4. ``exit_frames`` (loops: frames within the cycle; one-shots: default [frames-1])
    lie in 0..frames-1 (one-shots may also exit at ``frames``).
 5. Every ``[[group]]`` names existing variant states and a ``default`` among them;
    a state belongs to at most one group, and its ``group`` field agrees.
 6. Every ``[[bridge]]`` joins two existing states, has a ``clip`` and ``frames`` >= 1
    (or ``frames`` = 0 and no clip: a direct edge), ``exit_frames`` valid in its source,
    ``entry_frame`` valid in its target, and ``crossfade_frames`` in 0..frames (a direct
    edge: 0; a bridge that gives none takes the ``[library]`` default, cut to its length).
 7. Every limit names states that exist. A state's ``min_skill`` (a move only a dancer of
    at least that skill can do) lies within the ``[skill]`` range, and its
    ``skill_fallback`` (played instead below it) is another state with no min_skill above
    it.
 8. Types: names, clips, kinds, groups and bridge ends are text; numbers are finite
    numbers (not text, not booleans); every ``[[state]]``/``[[bridge]]`` is a table. An
    error in a user manifest (``extra``) names the user's file, not the built-in one.
 9. ``[[layer]]`` (upper-body clips blended over a move) and ``[look]`` (how ``look at``
    turns the head): their rules are in sequencer/library/layers.py.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Mapping

from sequencer.core.errors import AssetError, did_you_mean
from sequencer.core.skeleton import ASSETS_DIR
from sequencer.core.files import read_toml
from sequencer.library.fields import (_SOURCE, SPEED_MIN_DEFAULT, SPEED_RANGE, _err, _ints, _num,
                                      _tables, _text, _where)
from sequencer.library.layers import LOOK_DEFAULTS, Layer, LookSetup, load_layers, load_look

__all__ = ["State", "Group", "Bridge", "FatigueLimit", "OverspeedLimit", "SkillScaling",
           "MoveLibrary", "load_library", "DEFAULT_LIBRARY_PATH"]

DEFAULT_LIBRARY_PATH = ASSETS_DIR / "library.toml"


@dataclass(frozen=True)
class State:
    """A move the dancer can be in.

    frames       : cycle length (loop) or clip length (one-shot), in the clip's frames
    fps          : the clip's frame rate (defaults to the library's)
    hold_frame   : one-shots with a held pose (freezes): the frame that is held for a
                   request's ``hold`` time
    from_any     : the state can be entered from any state without a bridge (bail: a
                   fall starts from whatever pose the dancer is in)
    posture      : "standing" or "floor" (floor work, power moves, headspins, freezes)
    floor_entry_frame : from_any states: the frame to enter at from a floor posture (a
                   bail from a windmill starts where the fall is already down, instead of
                   standing the dancer up first)
    exit_frames  : frames (within one cycle for loops) at which any bridge may start,
                   unless the bridge lists its own
    speed_min, speed_default, speed_max : play-rate multipliers at skill 1.0 (a request
                   slower than speed_min is refused: see rule 3)
    requestable  : may a score name it (bridge-like transit states may say no)
    description  : one line for ``sequence moves``
    min_skill    : the lowest dancer skill that can do the move (None: any); below it a
                   request plays ``skill_fallback`` instead, with a warning, or is refused
                   when there is none (sequencer.fsm.limits.apply_min_skill)
    skill_fallback : the state played instead below ``min_skill`` (None: refused)
    rate_limit   : the physical rate limit: the highest play rate at which the clip stays
                   within real breaking (lint check 11), at any skill; None: speed_max
    """
    name: str
    kind: str
    clip: str
    frames: int
    exit_frames: tuple[int, ...]
    speed_default: float = 1.0
    speed_max: float = 1.5
    group: str | None = None
    requestable: bool = True
    description: str = ""
    fps: float = 30.0
    hold_frame: int | None = None
    from_any: bool = False
    posture: str = "standing"
    floor_entry_frame: int | None = None
    speed_min: float = 0.25
    min_skill: float | None = None
    skill_fallback: str | None = None
    rate_limit: float | None = None

    @property
    def is_loop(self) -> bool:
        return self.kind == "loop"

    @property
    def rate_cap(self) -> float:
        """The highest rate the machine plays it at, at any skill (rule 3)."""
        return self.speed_max if self.rate_limit is None else self.rate_limit


@dataclass(frozen=True)
class Group:
    """A sub-machine, e.g. headspin with variants tick, glide and drill."""
    name: str
    default: str
    variants: tuple[str, ...]
    description: str = ""


@dataclass(frozen=True)
class Bridge:
    """An authored transition clip from ``src`` to ``dst``.

    exit_frames : frames of the source (within its cycle) where this bridge may start
    entry_frame : frame of the target at which the bridge arrives
    frames      : the bridge clip's length in its own frames (its duration); 0 means a
                  direct edge with no clip (the poses already match)
    crossfade_frames : the first frames of the bridge clip (its own frames) blend in from
                  the pose the dancer leaves; the state machine scales them like the
                  bridge's duration (docs/fsm.md)
    fps         : the bridge clip's frame rate (defaults to the library's)
    rate_limit  : the physical rate limit of the clip (lint check 11); None: the lower of
                  its two ends' (``MoveLibrary.bridge_cap``)
    """
    src: str                   # the state it leaves
    dst: str                   # the state it enters
    clip: str                  # "" for a direct edge
    frames: int
    exit_frames: tuple[int, ...]
    entry_frame: int = 0
    crossfade_frames: int = 0
    fps: float = 30.0
    rate_limit: float | None = None

    @property
    def is_direct(self) -> bool:
        """A direct edge: the source's exit pose is the target's entry pose; no clip."""
        return self.frames == 0

    @property
    def name(self) -> str:
        return f"{self.src}->{self.dst}"


@dataclass(frozen=True)
class FatigueLimit:
    """Drill fatigue: past ``max_continuous_s`` of ``state``, drop to ``rest_state`` for
    ``rest_s`` and return to ``state`` (through the graph, e.g. via glide)."""
    name: str
    state: str
    max_continuous_s: float
    rest_state: str
    rest_s: float


@dataclass(frozen=True)
class OverspeedLimit:
    """Above a state's highest speed: ``bail_state`` (entered from any pose), then the
    graph's shortest route from it to ``resume_state``; the queue carries on from there."""
    name: str
    bail_state: str
    resume_state: str


@dataclass(frozen=True)
class SkillScaling:
    """How dancer skill s scales the library: speed * s**speed_exp, fatigue * s**fatigue_exp.
    Skill must lie in [min_skill, max_skill]."""
    speed_exp: float = 1.0
    fatigue_exp: float = 1.0
    min_skill: float = 0.25
    max_skill: float = 2.0


@dataclass(frozen=True)
class MoveLibrary:
    """The graph definition. ``path`` is the manifest; clips live in ``clip_dir``."""
    fps: int
    entry: str
    states: Mapping[str, State]
    groups: Mapping[str, Group]
    bridges: tuple[Bridge, ...]
    fatigue: tuple[FatigueLimit, ...] = ()
    overspeed: OverspeedLimit | None = None
    skill: SkillScaling = field(default_factory=SkillScaling)
    path: Path | None = None
    clip_dir: Path | None = None
    user_clip_dirs: tuple[Path, ...] = ()
    layers: Mapping[str, "Layer"] = field(default_factory=dict)   # [[layer]] (library/layers.py)
    look: "LookSetup" = field(default_factory=lambda: LOOK_DEFAULTS)  # [look]

    # -- names -------------------------------------------------------------------
    @property
    def requestable_names(self) -> list[str]:
        """Every name a score may request: requestable states and group names."""
        return sorted([n for n, s in self.states.items() if s.requestable] + list(self.groups))

    @property
    def group_defaults(self) -> dict[str, str]:
        return {g.name: g.default for g in self.groups.values()}

    @property
    def one_shots(self) -> list[str]:
        return sorted(n for n, s in self.states.items() if not s.is_loop)

    @property
    def max_speeds(self) -> dict[str, float]:
        return {n: s.speed_max for n, s in self.states.items()}

    def bridge_cap(self, bridge: Bridge) -> float:
        """The highest rate a bridge's ramp plays at: its ``rate_limit``, else the lower of
        its two ends' ``State.rate_cap`` (a direct edge plays nothing: inf)."""
        if bridge.is_direct:
            return math.inf
        if bridge.rate_limit is not None:
            return bridge.rate_limit
        return min(self.states[bridge.src].rate_cap, self.states[bridge.dst].rate_cap)

    def resolve_name(self, name: str) -> str:
        """State name for a requested name (a group gives its default variant)."""
        if name in self.groups:
            return self.groups[name].default
        if name in self.states:
            return name
        raise AssetError(f"unknown move {name!r}" + did_you_mean(name, self.requestable_names))

    # -- graph -------------------------------------------------------------------
    @cached_property
    def bridges_from(self) -> dict[str, tuple[Bridge, ...]]:
        out: dict[str, list[Bridge]] = {n: [] for n in self.states}
        for b in self.bridges:
            out[b.src].append(b)
        return {k: tuple(sorted(v, key=lambda b: b.dst)) for k, v in out.items()}

    def bridge(self, src: str, dst: str) -> Bridge | None:
        for b in self.bridges_from.get(src, ()):
            if b.dst == dst:
                return b
        return None

    def is_strongly_connected(self) -> tuple[bool, list[str]]:
        """(ok, names not mutually reachable with the entry state)."""
        def reach(start: str, fwd: bool) -> set[str]:
            adj: dict[str, set[str]] = {n: set() for n in self.states}
            edges = [(b.src, b.dst) for b in self.bridges]
            edges += [(s, t) for t, st in self.states.items() if st.from_any
                      for s in self.states if s != t]
            for a, b in edges:
                (adj[a] if fwd else adj[b]).add(b if fwd else a)
            seen, stack = {start}, [start]
            while stack:
                for m in adj[stack.pop()]:
                    if m not in seen:
                        seen.add(m)
                        stack.append(m)
            return seen
        both = reach(self.entry, True) & reach(self.entry, False)
        bad = sorted(set(self.states) - both)
        return (not bad, bad)

    def load_clips(self) -> dict:
        """Load every state's and bridge's built clip: name -> Clip. User libraries'
        clip folders are searched first, then the built-in one."""
        from sequencer.core.clip import load_clip
        if self.clip_dir is None:
            raise AssetError("library has no clip directory")
        names = {s.clip for s in self.states.values()} | {b.clip for b in self.bridges if b.clip}
        names |= {layer.clip for layer in self.layers.values()}
        dirs = list(self.user_clip_dirs) + [self.clip_dir]
        out = {}
        for n in sorted(names):
            found = next((d / f"{n}.npz" for d in dirs if (d / f"{n}.npz").exists()), None)
            if found is None:
                raise AssetError(f"{self.clip_dir / (n + '.npz')}: built clip missing (run `make clips`"
                                 + (", or rebuild the user library" if self.user_clip_dirs else "") + ")")
            out[n] = load_clip(found)
        return out


def _check_user_header(ed: dict, e: Path) -> None:
    """A user manifest's own [library] table: fps a whole number 1..120 (it is not used for
    the merged library, but a wrong one must not pass silently) and entry text."""
    lib = ed.get("library", {})
    if not isinstance(lib, dict):
        raise _err(e, "[library] must be a table")
    fps = lib.get("fps")
    if fps is not None and (isinstance(fps, bool) or not isinstance(fps, int) or not 1 <= fps <= 120):
        raise _err(e, f"[library] fps must be a whole number 1..120, not {fps!r}")
    if lib.get("entry") is not None and not isinstance(lib.get("entry"), str):
        raise _err(e, f"[library] entry must be text, not {lib.get('entry')!r}")


def load_library(path: str | Path = DEFAULT_LIBRARY_PATH, clip_dir: str | Path | None = None,
                 extra: list[str | Path] | None = None) -> MoveLibrary:
    """Load and validate a manifest (see the module docstring for the rules).

    ``extra`` are user library manifests merged on top (their states, groups, bridges).
    """
    path = Path(path)
    data = _read_toml(path)
    for key in ("state", "group", "bridge", "layer"):
        _tables(data, key, path)
    for e in extra or ():
        e = Path(e)
        ed = _read_toml(e)
        _check_user_header(ed, e)
        for key in ("state", "group", "bridge", "layer"):
            rows = [{**row, _SOURCE: e} for row in _tables(ed, key, e)]
            data.setdefault(key, []).extend(rows)
    lib = data.get("library", {})
    if not isinstance(lib, dict):
        raise _err(path, "[library] must be a table")
    fps = lib.get("fps")
    if isinstance(fps, bool) or not isinstance(fps, int) or not 1 <= fps <= 120:
        raise _err(path, f"[library] fps must be a whole number 1..120, not {fps!r}")
    states = _load_states(data, path, fps)
    entry = lib.get("entry")
    if not isinstance(entry, str) or entry not in states:
        raise _err(path, f"[library] entry {entry!r} is not a state" + did_you_mean(str(entry), states))
    groups = _load_groups(data, path, states)
    crossfade = _crossfade(lib, path, "[library]")
    bridges = _load_bridges(data, path, states, fps, crossfade)
    limits, sk = data.get("limits", {}), data.get("skill", {})
    if not isinstance(limits, dict) or not isinstance(sk, dict):
        raise _err(path, "[limits] and [skill] must be tables")
    fatigue, overspeed = _load_limits(limits, path, states)
    skill = SkillScaling(_num(sk, "speed_exp", 1.0, path, "skill"), _num(sk, "fatigue_exp", 1.0, path, "skill"),
                         _num(sk, "min_skill", 0.25, path, "skill"), _num(sk, "max_skill", 2.0, path, "skill"))
    _check_state_skills(states, skill, path)
    cdir = Path(clip_dir) if clip_dir else path.parent / "clips" / "built"
    user_dirs = tuple(Path(e).parent / "clips" / "built" for e in extra or ())
    return MoveLibrary(fps=fps, entry=entry, states=states, groups=groups, bridges=bridges,
                       fatigue=fatigue, overspeed=overspeed, skill=skill, path=path, clip_dir=cdir,
                       user_clip_dirs=user_dirs,
                       layers=load_layers(data.get("layer", []), path, fps, set(states) | set(groups),
                                          _where),
                       look=load_look(data.get("look"), path))


def _load_states(data: dict, path: Path, fps: int) -> dict[str, State]:
    """Rules 2-4: every [[state]]."""
    states: dict[str, State] = {}
    top = path
    for sd in data.get("state", []):
        path = _where(sd, top)
        name = sd.get("name")
        if not isinstance(name, str) or not name:
            raise _err(path, f"a [[state]] has no name (name must be text, not {name!r})")
        if name in states:
            raise _err(path, f"state {name!r} is defined twice")
        kind = sd.get("kind")
        if not isinstance(kind, str) or kind not in ("loop", "oneshot"):
            raise _err(path, f"state {name!r}: kind must be \"loop\" or \"oneshot\", not {kind!r}")
        frames = sd.get("frames")
        if isinstance(frames, bool) or not isinstance(frames, int) or not 2 <= frames <= 1_000_000:
            raise _err(path, f"state {name!r}: frames must be an integer 2..1000000")
        ex = _ints(sd.get("exit_frames", [0] if kind == "loop" else [frames - 1]), path,
                   f"state {name!r}: exit_frames")
        hi = frames - 1 if kind == "loop" else frames
        for f in ex:
            if not 0 <= f <= hi:
                raise _err(path, f"state {name!r}: exit frame {f} outside 0..{hi}")
        what = f"state {name!r}"
        sdef = _num(sd, "speed_default", 1.0, path, what, *SPEED_RANGE)
        smax = _num(sd, "speed_max", max(1.5, sdef), path, what, *SPEED_RANGE)
        smin = _num(sd, "speed_min", min(SPEED_MIN_DEFAULT, sdef), path, what, *SPEED_RANGE)
        if not smin <= sdef <= smax:
            raise _err(path, f"{what}: need speed_min <= speed_default <= speed_max")
        cap = _rate_limit(sd, path, what, sdef)
        states[name] = State(name=name, kind=kind, clip=_text(sd, "clip", path, what, name, True),
                             frames=frames,
                             exit_frames=tuple(sorted(set(ex))), speed_default=sdef, speed_max=smax,
                             speed_min=smin,
                             group=_text(sd, "group", path, what) or None,
                             requestable=bool(sd.get("requestable", True)),
                             description=_text(sd, "description", path, what, ""),
                             fps=_num(sd, "fps", fps, path, what, 1.0, 480.0),
                             hold_frame=_hold(sd, frames, path, name),
                             from_any=bool(sd.get("from_any", False)),
                             posture=_posture(sd, path, name),
                             floor_entry_frame=_frame_or_none(sd, "floor_entry_frame", frames, path, name),
                             min_skill=(None if sd.get("min_skill") is None
                                        else _num(sd, "min_skill", None, path, what, 0.0, 100.0)),
                             skill_fallback=_text(sd, "skill_fallback", path, what), rate_limit=cap)
    return states


def _load_groups(data: dict, path: Path, states: dict[str, State]) -> dict[str, Group]:
    """Rule 5: every [[group]]; a state listed in a group without a ``group`` field gets it."""
    groups: dict[str, Group] = {}
    member: dict[str, str] = {}
    top = path
    for gd in data.get("group", []):
        path = _where(gd, top)
        name = gd.get("name")
        if not isinstance(name, str) or not name or name in groups or name in states:
            raise _err(path, f"group {name!r}: missing, duplicate or clashing with a state")
        variants = gd.get("variants", [])
        if not isinstance(variants, list) or not all(isinstance(v, str) for v in variants):
            raise _err(path, f"group {name!r}: variants must be a list of state names")
        variants = tuple(variants)
        for v in variants:
            if v not in states:
                raise _err(path, f"group {name!r}: variant {v!r} is not a state" + did_you_mean(v, states))
            if v in member:
                raise _err(path, f"state {v!r} is in two groups ({member[v]!r}, {name!r})")
            member[v] = name
            if states[v].group not in (None, name):
                raise _err(path, f"state {v!r} says group {states[v].group!r} but is listed in {name!r}")
        default = gd.get("default")
        if not isinstance(default, str) or default not in variants:
            raise _err(path, f"group {name!r}: default {default!r} is not one of its variants")
        groups[name] = Group(name, default, variants, _text(gd, "description", path, f"group {name!r}", ""))
    path = top
    for n, s in list(states.items()):
        if s.group and s.group not in groups:
            raise _err(path, f"state {n!r}: group {s.group!r} does not exist")
        if n in member and s.group is None:
            states[n] = State(**{**s.__dict__, "group": member[n]})
    return groups


def _load_bridges(data: dict, path: Path, states: dict[str, State], fps: int,
                  crossfade: int) -> tuple[Bridge, ...]:
    """Rule 6: every [[bridge]]; ``crossfade`` is the library's default crossfade_frames."""
    bridges: list[Bridge] = []
    seen_pairs = set()
    top = path
    for bd in data.get("bridge", []):
        path = _where(bd, top)
        src, dst = bd.get("from"), bd.get("to")
        for end in (src, dst):
            if not isinstance(end, str):
                raise _err(path, f"a [[bridge]]'s from and to must be state names, not {end!r}")
            if end not in states:
                raise _err(path, f"bridge {src!r}->{dst!r}: {end!r} is not a state" + did_you_mean(str(end), states))
        if (src, dst) in seen_pairs:
            raise _err(path, f"bridge {src}->{dst} is defined twice")
        seen_pairs.add((src, dst))
        frames = bd.get("frames")
        if isinstance(frames, bool) or not isinstance(frames, int) or not 0 <= frames <= 1_000_000:
            raise _err(path, f"bridge {src}->{dst}: frames must be an integer 0..1000000")
        if frames == 0 and bd.get("clip"):
            raise _err(path, f"bridge {src}->{dst}: a direct edge (frames = 0) has no clip")
        ex = _ints(bd.get("exit_frames", list(states[src].exit_frames)), path, f"bridge {src}->{dst}: exit_frames")
        hi = states[src].frames - 1 if states[src].is_loop else states[src].frames
        for f in ex:
            if not 0 <= f <= hi:
                raise _err(path, f"bridge {src}->{dst}: exit frame {f} outside {src}'s 0..{hi}")
        entry_f = bd.get("entry_frame", 0)
        if not isinstance(entry_f, int) or not 0 <= entry_f < states[dst].frames:
            raise _err(path, f"bridge {src}->{dst}: entry_frame {entry_f!r} outside {dst}'s frames")
        clip = "" if frames == 0 else _text(bd, "clip", path, f"bridge {src}->{dst}", f"{src}.to.{dst}", True)
        what = f"bridge {src}->{dst}"
        if frames == 0 and "rate_limit" in bd:
            raise _err(path, f"{what}: a direct edge (frames = 0) plays no clip: no rate_limit")
        bridges.append(Bridge(src, dst, clip, frames, tuple(sorted(set(ex))), entry_f,
                              _bridge_crossfade(bd, frames, crossfade, path, what),
                              _num(bd, "fps", fps, path, what, 1.0, 480.0),
                              _rate_limit(bd, path, what)))
    return tuple(bridges)


def _rate_limit(d: dict, path: Path, what: str, least: float = 0.0) -> float | None:
    """Rule 3: an entry's ``rate_limit`` (None when absent: the documented default)."""
    if d.get("rate_limit") is None:
        return None
    v = _num(d, "rate_limit", None, path, what, *SPEED_RANGE)
    if v < least:
        raise _err(path, f"{what}: rate_limit {v:g} is below its speed_default {least:g}")
    return v


def _crossfade(table: dict, path: Path, what: str, default: int = 0) -> int:
    v = table.get("crossfade_frames", default)
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise _err(path, f"{what}: crossfade_frames must be an integer >= 0")
    return v


def _bridge_crossfade(bd: dict, frames: int, default: int, path: Path, what: str) -> int:
    """A bridge's crossfade_frames, at most its length; one that gives none takes the
    library's default (cut to its length); a direct edge has no clip to blend into."""
    if frames == 0:
        if _crossfade(bd, path, what) > 0:
            raise _err(path, f"{what}: a direct edge (frames = 0) cannot crossfade")
        return 0
    if "crossfade_frames" not in bd:
        return min(default, frames)
    v = _crossfade(bd, path, what)
    if v > frames:
        raise _err(path, f"{what}: crossfade_frames {v} is longer than the bridge ({frames} frames)")
    return v


def _load_limits(limits: dict, path: Path, states: dict[str, State]
                 ) -> tuple[tuple[FatigueLimit, ...], OverspeedLimit | None]:
    """Rule 7: [[limits.fatigue]] and [limits.overspeed] name states that exist."""
    fatigue = []
    for fd in _tables(limits, "fatigue", path):
        for key in ("state", "rest_state"):
            if not isinstance(fd.get(key), str) or fd.get(key) not in states:
                raise _err(path, f"fatigue limit {fd.get('name')!r}: {key} {fd.get(key)!r} is not a state")
        fatigue.append(FatigueLimit(str(fd.get("name", "fatigue")), fd["state"],
                                    _num(fd, "max_continuous_s", 3.0, path, "fatigue"),
                                    fd["rest_state"], _num(fd, "rest_s", 1.0, path, "fatigue")))
    overspeed = None
    od = limits.get("overspeed")
    if od:
        if not isinstance(od, dict):
            raise _err(path, "[limits.overspeed] must be a table")
        for key in ("bail_state", "resume_state"):
            if not isinstance(od.get(key), str) or od.get(key) not in states:
                raise _err(path, f"overspeed limit: {key} {od.get(key)!r} is not a state")
        overspeed = OverspeedLimit(str(od.get("name", "overspeed")), od["bail_state"],
                                   od["resume_state"])
    return tuple(fatigue), overspeed


def _check_state_skills(states: dict[str, State], skill: SkillScaling, top: Path) -> None:
    """Rule 7, skill: a state's min_skill within the [skill] range; its skill_fallback a
    state any dancer who cannot do it can do (no min_skill above the first's)."""
    for n, s in states.items():
        if s.skill_fallback is not None and s.min_skill is None:
            raise _err(top, f"state {n!r}: skill_fallback without a min_skill")
        if s.min_skill is None:
            continue
        if not skill.min_skill <= s.min_skill <= skill.max_skill:
            raise _err(top, f"state {n!r}: min_skill {s.min_skill:g} is outside the [skill] range "
                            f"{skill.min_skill:g}..{skill.max_skill:g}")
        fb = s.skill_fallback
        if fb is None:
            continue
        if fb not in states or fb == n:
            raise _err(top, f"state {n!r}: skill_fallback {fb!r} is not another state" + did_you_mean(fb, states))
        if states[fb].min_skill is not None and states[fb].min_skill > s.min_skill - 1e-9:
            raise _err(top, f"state {n!r}: skill_fallback {fb!r} needs as much skill "
                            f"(min_skill {states[fb].min_skill:g})")


def _posture(sd, path, name) -> str:
    v = sd.get("posture", "standing")
    if v not in ("standing", "floor"):
        raise _err(path, f"state {name!r}: posture must be \"standing\" or \"floor\", not {v!r}")
    return v


def _frame_or_none(sd, key, frames, path, name):
    v = sd.get(key)
    if v is None:
        return None
    if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v < frames:
        raise _err(path, f"state {name!r}: {key} must be a frame in 0..{frames - 1}")
    return v


def _hold(sd, frames, path, name):
    h = sd.get("hold_frame")
    if h is None:
        return None
    if not isinstance(h, int) or not 0 <= h < frames:
        raise _err(path, f"state {name!r}: hold_frame must be a frame in 0..{frames - 1}")
    return h


def _read_toml(path: Path) -> dict:
    return read_toml(path, "library manifest")
