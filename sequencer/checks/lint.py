"""The move-library linter: measures every built clip against the physical checks of issue 3.

``lint_library(library, clips, skeleton)`` runs, per clip, the checks below (the kernels
are in sequencer.checks.measures; the thresholds, named constants of this module, the yaw
bands, the expected contacts and the contact rule are data in assets/lint_bands.toml) and returns a ``LintReport``: one row per clip and a
list of ``Violation`` records, each naming the clip, frame, joint and figure. The
library-wide checks (2, 2b, 7) are in sequencer.checks.bridges.

Checks
 0. data: no NaN / infinity; every quaternion has | |q| - 1 | <= QUAT_NORM_TOL.
 1. seam (loops): with the cycle's root delta applied, the largest joint jump from the
    last frame to frame 0 is <= SEAM_RATIO x the clip's SEAM_PERCENTILE-th percentile of
    per-frame joint motion (never below SEAM_FLOOR_M).
 2. bridge endpoints: after floor alignment (``kinematics.align_on_floor`` on the root and
    spine_2, as the baker does) every joint of a bridge's first sample is within
    BRIDGE_MAX_M of the source's pose at *each* exit frame listed for that bridge, and every
    joint of its last sample within BRIDGE_MAX_M of the target's pose at ``entry_frame``.
    A direct edge (frames = 0) compares the source's exit poses with the target's entry.
 2b. bridge velocity: across each cut the baker makes (source exit -> bridge, bridge ->
    target entry, and source exit -> target entry for a direct edge) the step after the
    cut matches the step before it (``measures.step_mismatch``, after floor alignment,
    at the bridge's frame rate) within BRIDGE_VELOCITY_MAX_M per joint, plus the natural
    step change of the clip that plays on through the cut (the source at its exit, the
    target at its entry; 0 where a one-shot has no frame beyond the cut).
 3. planted effectors (per frame, as the clip declares): surface gap |y - radius| <=
    PLANT_MAX_HEIGHT_M; horizontal slide between consecutive planted frames <=
    PLANT_MAX_SLIDE_M (position-based, so the crown may pivot; loops include the seam
    step). Contact names must be joints of the skeleton.
 4. floor: no joint's body surface (y - radius) below -FLOOR_MAX_DEPTH_M.
 4b. grounded: on every frame the lowest body surface (``measures.lowest_surface``) is
    within GROUNDED_MAX_M of the floor, except on frames a clip declares airborne
    (``airborne = [[first, last], ...]`` in its key file, assets/clips/keys/<clip>.toml;
    ``load_airborne``). Breaking is floor work: something is always on the floor.
 5. joints: no knee or elbow hyperextends by more than HYPEREXTENSION_MAX_DEG (see
    ``HINGES`` and sequencer.checks.measures for the definition).
 6. speed: each loop state's mean yaw rate over one cycle (cycle delta included) lies in
    its band from assets/lint_bands.toml (magnitude: either direction passes).
 8. contacts: each state's expected contacts (the ``[expect]`` tables of
    assets/lint_bands.toml, ``load_expectations``) are in its motion: contacts are
    *measured* (``core.contacts.touching`` with the ``[contacts.measured]`` rule of
    assets/lint_bands.toml), not read from the clip's declared masks.
 9. joint speed and acceleration (``sequencer.checks.motion``): every joint at most
    joint_speed_max_m_s and joint_accel_max_m_s2 (per second), a loop across its seam
    too, a clip of another fps also resampled at the library's (``checks.resampled``, the
    worse reading counts); a frame the clip declares an impact (``impact`` in its key
    file, with a reason) is exempt, only that frame.
 10. skating (``sequencer.checks.motion``): contacts found from the motion (any watched
    effector within the [contacts.skate] gap on two or more frames) sliding faster than
    skate_speed_max_m_s, on at most skate_ratio_max of the contact frames; a declared
    ``sweep`` (effector, frames, reason) is not counted there.
 11. play rates (``sequencer.checks.rates``): every state's speed_max x its clip's
    fastest joint <= joint_speed_max_m_s and speed_max^2 x its largest acceleration <=
    joint_accel_max_m_s2 (check 9's figures, declared impacts exempt), as the machine may
    play it that fast; a violation names the state and the highest speed_max that passes.
 7. graph: strongly connected; every bridge's exit frames exist in its source's clip and
    its entry frame in its target's; every limit and group names states that exist;
    every state and bridge has a built clip whose kind, fps and sample count match the
    manifest (a loop has ``frames`` samples, a one-shot or bridge ``frames + 1``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from sequencer.checks import measures as M
from sequencer.checks import motion as MO
from sequencer.checks import rates as RA
from sequencer.checks import resampled as RS
from sequencer.checks.bridges import (BRIDGE_MAX_M, BRIDGE_VELOCITY_MAX_M, bridge_endpoints,
                                      bridge_velocities, graph_violations, next_first)
from sequencer.checks.thresholds import FLOOR_MAX_DEPTH_M, QUAT_NORM_TOL, THRESHOLDS
from sequencer.core.contacts import RULES_PATH, contact_rule, touching
from sequencer.core.errors import AssetError
from sequencer.core.files import read_toml
from sequencer.core.ik import CHAINS, HINGE_AXIS
from sequencer.core.kinematics import forward_kinematics, heading_joint

__all__ = [
    "lint_library", "lint_clip", "LintReport", "ClipRow", "Band", "load_bands",
    "load_available_clips", "load_expectations", "Expectation", "check_expectation",
    "DEFAULT_BANDS_PATH", "SEAM_RATIO", "SEAM_PERCENTILE",
    "SEAM_FLOOR_M", "BRIDGE_MAX_M", "BRIDGE_VELOCITY_MAX_M", "PLANT_MAX_HEIGHT_M", "PLANT_MAX_SLIDE_M",
    "FLOOR_MAX_DEPTH_M", "GROUNDED_MAX_M", "load_airborne", "airborne_mask", "HYPEREXTENSION_MAX_DEG", "QUAT_NORM_TOL", "HINGES",
]

DEFAULT_BANDS_PATH = RULES_PATH

# -------------------------------------------------------------------- thresholds
# the [thresholds] table of assets/lint_bands.toml (sequencer.checks.thresholds)
SEAM_RATIO = THRESHOLDS["seam_ratio"]                  # x the clip's per-frame joint motion percentile
SEAM_PERCENTILE = THRESHOLDS["seam_percentile"]
SEAM_FLOOR_M = THRESHOLDS["seam_floor_m"]              # an almost still loop may still jump this much
PLANT_MAX_HEIGHT_M = THRESHOLDS["plant_max_height_m"]  # |y - radius| of a planted effector
PLANT_MAX_SLIDE_M = THRESHOLDS["plant_max_slide_m"]    # per frame, horizontal
HYPEREXTENSION_MAX_DEG = THRESHOLDS["hyperextension_max_deg"]  # past straight, the wrong way
GROUNDED_MAX_M = THRESHOLDS["grounded_max_m"]          # lowest body surface at most this above the floor
AIRBORNE_M = GROUNDED_MAX_M     # the report's "air" column counts frames above this

# Hinges: joint -> (child joint, flexion axis in the parent joint's frame): the IK's hinges
# (core.ik.HINGE_AXIS). On the generic skeleton's rest T-pose (facing +Z, left is +X) a
# knee flexes by rotating the shin about +X (the ankle goes back, to -Z); an elbow flexes by
# bringing the forearm forward (+Z): about -Y on the left arm (+X), about +Y on the right.
HINGES: dict[str, tuple[str, tuple[float, float, float]]] = {
    mid: (end, HINGE_AXIS[mid]) for _, mid, end, _ in CHAINS.values()}


# -------------------------------------------------------------------- bands
@dataclass(frozen=True)
class Band:
    """A yaw-rate band, rev/s (magnitude). ``lo is None`` means no band (not checked)."""
    lo: float | None
    hi: float | None
    text: str = ""

    @property
    def checked(self) -> bool:
        return self.lo is not None

    def contains(self, rate: float) -> bool:
        return not self.checked or (self.lo - 1e-9 <= abs(rate) <= self.hi + 1e-9)


def load_bands(path: str | Path = DEFAULT_BANDS_PATH) -> dict[str, Band]:
    """Read the yaw bands (see the comment at the top of assets/lint_bands.toml)."""
    path = Path(path)
    data = read_toml(path, "yaw band file")
    out: dict[str, Band] = {}

    def pair(name, key, v):
        if not (isinstance(v, list) and len(v) == 2 and all(isinstance(x, (int, float))
                                                            and not isinstance(x, bool) and x > 0 for x in v)
                and v[0] <= v[1]):
            raise AssetError(f"{path}: [{name}] {key} must be [lo, hi], two positive numbers, lo <= hi")
        return float(v[0]), float(v[1])

    for name, d in data.items():
        if name in ("expect", "contacts", "thresholds", "skating"):
            continue                      # load_expectations, core.contacts, load_thresholds, checks.motion
        if not isinstance(d, dict):
            raise AssetError(f"{path}: {name!r} must be a table (quote dotted state names)")
        if d.get("none") is True:
            out[name] = Band(None, None, "none")
        elif "rev_per_s" in d:
            lo, hi = pair(name, "rev_per_s", d["rev_per_s"])
            out[name] = Band(lo, hi, f"{lo:g}-{hi:g} rev/s")
        elif "s_per_rev" in d:
            lo, hi = pair(name, "s_per_rev", d["s_per_rev"])
            out[name] = Band(1.0 / hi, 1.0 / lo, f"{lo:g}-{hi:g} s/rev")
        elif "deg_per_cycle" in d:
            try:
                deg, n, fps = float(d["deg_per_cycle"]), float(d["cycle_frames"]), float(d["fps"])
                tol = float(d.get("tolerance", 0.0))
            except (KeyError, TypeError, ValueError):
                raise AssetError(f"{path}: [{name}] needs deg_per_cycle, cycle_frames, fps "
                                 "(and tolerance) as numbers") from None
            if n <= 0 or fps <= 0 or not 0 <= tol < 1:
                raise AssetError(f"{path}: [{name}] cycle_frames and fps must be > 0, 0 <= tolerance < 1")
            rate = abs(deg) / 360.0 / (n / fps)
            out[name] = Band(rate * (1 - tol), rate * (1 + tol),
                             f"{deg:g} deg/{n:g} fr@{fps:g} ±{tol * 100:g}%")
        else:
            raise AssetError(f"{path}: [{name}] needs one of none, rev_per_s, s_per_rev, deg_per_cycle")
    return out


# -------------------------------------------------------------------- expected contacts
@dataclass(frozen=True)
class Expectation:
    """What a state must have on the floor (check 8). Fractions are of the window's frames.

    window : (first, last) inclusive frames, or None for the whole clip
    each   : effector -> fraction it must touch
    any    : ((effectors, fraction), ...) one of the group touches on that fraction
    near   : joint -> metres: surface at most this high on every window frame
    braced : ((joint, others, metres), ...) surface gap to one of the others at most this
    """
    window: tuple[int, int] | None = None
    each: tuple[tuple[str, float], ...] = ()
    any: tuple[tuple[tuple[str, ...], float], ...] = ()
    near: tuple[tuple[str, float], ...] = ()
    braced: tuple[tuple[str, tuple[str, ...], float], ...] = ()


def load_expectations(path: str | Path = DEFAULT_BANDS_PATH) -> dict[str, Expectation]:
    """state -> Expectation, from the ``[expect]`` tables (see assets/lint_bands.toml)."""
    path = Path(path)
    data = read_toml(path, "band file").get("expect", {})
    out = {}

    def frac(state, key, v):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 <= v <= 1:
            raise AssetError(f"{path}: [expect.{state!r}] {key} must be a fraction 0..1")
        return float(v)

    for state, d in data.items():
        if not isinstance(d, dict):
            raise AssetError(f"{path}: [expect] {state!r} must be a table")
        win = d.get("window")
        if win is not None and not (isinstance(win, list) and len(win) == 2
                                    and all(isinstance(x, int) for x in win) and win[0] <= win[1]):
            raise AssetError(f"{path}: [expect.{state!r}] window must be [first, last] frames")
        each, anys, near, braced = [], [], [], []
        for k, v in d.items():
            if k == "window":
                continue
            if k == "any":
                for g in v:
                    if not (isinstance(g, list) and len(g) == 2 and isinstance(g[0], list)):
                        raise AssetError(f"{path}: [expect.{state!r}] any entries are [[effectors], fraction]")
                    anys.append((tuple(str(e) for e in g[0]), frac(state, "any", g[1])))
            elif k == "near":
                near += [(str(j), float(m)) for j, m in dict(v).items()]
            elif k == "braced":
                for b in v:
                    if not (isinstance(b, list) and len(b) == 3 and isinstance(b[1], list)):
                        raise AssetError(f"{path}: [expect.{state!r}] braced entries are [joint, [others], metres]")
                    braced.append((str(b[0]), tuple(str(o) for o in b[1]), float(b[2])))
            else:
                each.append((k, frac(state, k, v)))
        out[state] = Expectation(tuple(win) if win else None, tuple(each), tuple(anys),
                                 tuple(near), tuple(braced))
    return out


def check_expectation(clip, skeleton, exp: Expectation, label: str | None = None,
                      ) -> tuple[str, list[M.Violation]]:
    """Check 8 on one clip: (a short summary for the report, records)."""
    names = skeleton.names
    label = label or clip.name
    pos = clip.positions(skeleton)
    nf = next_first(clip, skeleton)[0] if clip.loop else None
    F = pos.shape[0]
    a, b = exp.window or (0, F - 1)
    a, b = max(0, a), min(F - 1, b)
    sel = slice(a, b + 1)
    recs: list[M.Violation] = []
    cache: dict[str, np.ndarray] = {}

    def touch(e):
        if e not in cache:
            if e not in names:
                raise AssetError(f"expected contact {e!r} is not a joint of skeleton {skeleton.name!r}")
            cache[e] = touching(pos, skeleton.radius, names.index(e), contact_rule("measured"),
                                nf)[sel]
        return cache[e]

    def need(what, got, want):
        if got + 1e-9 < want:
            recs.append(M.Violation("contact", label, None, None, got * 100, want * 100, "%",
                                    f"{what} touches the floor on {got * 100:.0f}% of frames "
                                    f"{a}-{b}, expected at least {want * 100:.0f}%", (a, b)))

    parts = []
    for e, f in exp.each:
        got = float(touch(e).mean())
        parts.append(f"{e} {got * 100:.0f}%")
        need(e, got, f)
    for group, f in exp.any:
        got = float(np.any([touch(e) for e in group], axis=0).mean())
        parts.append(f"{'|'.join(group)} {got * 100:.0f}%")
        need("one of " + ", ".join(group), got, f)
    for j, m in exp.near:
        h = M.effector_height(pos[sel], skeleton.radius, [names.index(j)])[:, 0]
        worst = int(np.argmax(h))
        parts.append(f"{j} <= {h.max() * 100:.0f} cm")
        if h[worst] > m:
            recs.append(M.Violation("contact", label, a + worst, j, float(h[worst]) * 100, m * 100,
                                    "cm", "expected near the floor", (a, b)))
    for j, others, m in exp.braced:
        ji = names.index(j)
        d = np.min([np.linalg.norm(pos[sel, ji] - pos[sel, names.index(o)], axis=-1)
                    - skeleton.radius[ji] - skeleton.radius[names.index(o)] for o in others], axis=0)
        worst = int(np.argmax(d))
        parts.append(f"{j} braced {d.max() * 100:.0f} cm")
        if d[worst] > m:
            recs.append(M.Violation("contact", label, a + worst, j, float(d[worst]) * 100, m * 100,
                                    "cm", f"expected braced against {', '.join(others)} "
                                    "(surface gap)", (a, b)))
    return ", ".join(parts), recs


# -------------------------------------------------------------------- report
@dataclass
class ClipRow:
    """The measured figures of one clip (None where a check does not apply)."""
    clip: str
    role: str                      # "loop", "oneshot", "bridge" or "clip" (unreferenced)
    samples: int
    fps: float
    seam_cm: float | None = None
    seam_limit_cm: float | None = None
    bridge_cm: float | None = None
    velocity_cm: float | None = None   # worst step mismatch beyond the natural change
    plant_gap_cm: float | None = None
    slide_cm: float | None = None
    floor_cm: float = 0.0
    hyper_deg: float = 0.0
    yaw_rev_s: float | None = None
    band: str = ""
    contacts: str = ""             # check 8's measured figures
    air_cm: float = 0.0            # highest lowest-body-surface over the clip (informational)
    air_frames: int = 0            # frames with nothing within AIRBORNE_M of the floor
    declared_air: int = 0          # of those, frames the clip declares airborne
    speed_m_s: float = 0.0         # check 9: the fastest joint
    accel_m_s2: float = 0.0        # check 9: the largest one-frame acceleration
    skate_pct: float = 0.0         # check 10: skating contact frames, % of contact frames
    contact_frames: int = 0        # check 10: contact frames (all watched effectors)
    low_cm: float = 0.0            # the lowest body surface over the clip
    speed_peak: RA.Peak | None = None  # check 9's fastest joint outside declared impacts
    accel_peak: RA.Peak | None = None  # ... and largest acceleration (check 11 scales them)
    violations: int = 0


@dataclass
class LintReport:
    rows: list[ClipRow] = field(default_factory=list)
    violations: list[M.Violation] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.violations

    def by_check(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for v in self.violations:
            out[v.check] = out.get(v.check, 0) + 1
        return out

    def table(self):
        from rich.table import Table

        def f(v, fmt="{:.2f}"):
            return "-" if v is None else fmt.format(v)

        t = Table(title="library lint", show_lines=False)
        for col, just in [("clip", "left"), ("role", "left"), ("n", "right"), ("fps", "right"),
                          ("seam cm (limit)", "right"), ("bridge cm", "right"),
                          ("Δstep cm", "right"),
                          ("plant gap cm", "right"), ("slide cm/fr", "right"),
                          ("floor cm", "right"), ("hyperext °", "right"), ("yaw rev/s", "right"),
                          ("band", "left"), ("air cm (fr)", "right"),
                          ("m/s", "right"), ("m/s²", "right"), ("skate %", "right"),
                          ("viol.", "right")]:
            t.add_column(col, justify=just)
        for r in self.rows:
            seam = "-" if r.seam_cm is None else f"{r.seam_cm:.2f} ({r.seam_limit_cm:.2f})"
            viol = f"[red]{r.violations}[/red]" if r.violations else "[green]0[/green]"
            t.add_row(r.clip, r.role, str(r.samples), f"{r.fps:g}", seam, f(r.bridge_cm),
                      f(r.velocity_cm),
                      f(r.plant_gap_cm), f(r.slide_cm), f(r.floor_cm), f(r.hyper_deg, "{:.1f}"),
                      f(r.yaw_rev_s, "{:.3f}"), r.band,
                      (f"{r.air_cm:.1f} ({r.air_frames}"
                       + (f", {r.declared_air} declared" if r.declared_air else "") + ")")
                      if r.air_frames else "-", f"{r.speed_m_s:.1f}", f"{r.accel_m_s2:.0f}",
                      f"{r.skate_pct:.1f}", viol)
        return t

    def print(self, console=None) -> None:
        from rich.console import Console
        console = console or Console()
        console.print(self.table())
        for r in self.rows:
            if r.contacts:
                console.print(f"  contacts {r.clip}: {r.contacts}", markup=False, highlight=False)
        if self.violations:
            console.print(f"[bold red]{len(self.violations)} violation(s)[/bold red] "
                          + ", ".join(f"{k}: {n}" for k, n in sorted(self.by_check().items())))
            for v in self.violations:
                console.print("  " + v.format(), markup=False, highlight=False, soft_wrap=True)
        else:
            console.print("[bold green]clean[/bold green]: no violations")

    def format(self) -> str:
        """Plain text of the violation list (for test failures and logs)."""
        return "\n".join(v.format() for v in self.violations) or "clean"


# -------------------------------------------------------------------- per clip
def _hinges(skeleton):
    tri, axes = [], []
    for k, (c, ax) in HINGES.items():
        if k in skeleton.names and c in skeleton.names:
            kj = skeleton.index(k)
            tri.append((int(skeleton.parents[kj]), kj, skeleton.index(c)))
            axes.append(ax)
    return tri, np.array(axes, dtype=np.float64).reshape(-1, 3)


def load_airborne(keys_dir: str | Path | None) -> dict[str, np.ndarray]:
    """clip -> list of (first, last) inclusive frame ranges declared airborne, read from the
    ``airborne`` field of each key file in ``keys_dir`` (empty when there is none)."""
    out: dict[str, list] = {}
    if keys_dir is None or not Path(keys_dir).is_dir():
        return out
    for p in sorted(Path(keys_dir).glob("*.toml")):
        data = read_toml(p, "key file")
        air = data.get("airborne")
        if air is None:
            continue
        if not (isinstance(air, list) and all(isinstance(r, list) and len(r) == 2
                                              and all(isinstance(x, int) for x in r) for r in air)):
            raise AssetError(f"{p}: airborne must be a list of [first, last] frame pairs")
        out[p.stem] = [(int(a), int(b)) for a, b in air]
    return out


def airborne_mask(ranges, n: int) -> np.ndarray:
    """(n,) bool: True on the frames inside the (first, last) inclusive ranges a clip
    declares airborne (``load_airborne``); the grounded check (4b) skips them."""
    m = np.zeros(n, bool)
    for a, b in ranges or ():
        m[max(a, 0):min(b, n - 1) + 1] = True
    return m


def lint_clip(clip, skeleton, role: str | None = None, band: Band | None = None,
              airborne=None, exemptions: MO.Exemptions | None = None,
              play_fps: float | None = None) -> tuple[ClipRow, list[M.Violation]]:
    """Checks 0, 1, 3, 4, 4b, 5, 6, 9 and 10 on one clip (2 and 7 need the library).
    ``airborne``: (first, last) frame ranges the clip declares airborne (check 4b);
    ``exemptions``: its impacts and sweeps (9, 10); ``play_fps``: the library's (9, resampled)."""
    names = skeleton.names
    role = role or ("loop" if clip.loop else "oneshot")
    row = ClipRow(clip.name, role, clip.num_frames, clip.fps)
    recs: list[M.Violation] = M.quat_violations(clip.rotations, QUAT_NORM_TOL, names, clip.name)
    pos, wrot = forward_kinematics(skeleton, clip.rotations, clip.root_translation)
    nf = nw = None
    if clip.loop:
        nf, nw = next_first(clip, skeleton)
        worst, limit, r = M.seam_violations(pos, nf, SEAM_RATIO, SEAM_PERCENTILE, SEAM_FLOOR_M,
                                            names, clip.name)
        row.seam_cm, row.seam_limit_cm = worst * 100, limit * 100
        recs += r
    contacts = {}
    for eff, mask in clip.contacts.items():
        if eff in names:
            contacts[names.index(eff)] = mask
        else:
            recs.append(M.Violation("plant.height", clip.name, None, eff, math.nan, 0.0, "",
                                    f"contact {eff!r} is not a joint of skeleton {skeleton.name!r}"))
    if contacts:
        gap, slide, r = M.planted_violations(pos, skeleton.radius, contacts, PLANT_MAX_HEIGHT_M,
                                             PLANT_MAX_SLIDE_M, nf, names, clip.name)
        row.plant_gap_cm, row.slide_cm = gap * 100, slide * 100
        recs += r
    depth, r = M.floor_violations(pos, skeleton.radius, FLOOR_MAX_DEPTH_M, names, clip.name)
    row.floor_cm = depth * 100
    recs += r
    low = M.lowest_surface(pos, skeleton.radius)
    row.air_cm, row.air_frames = float(low.max()) * 100, int((low > AIRBORNE_M).sum())
    declared = airborne_mask(airborne, len(low))
    row.declared_air = int((declared & (low > AIRBORNE_M)).sum())
    bad = (low > GROUNDED_MAX_M) & ~declared
    for a, b in M.runs(bad):
        f = a + int(np.argmax(low[a:b + 1]))
        recs.append(M.Violation("grounded", clip.name, f, None, float(low[f]) * 100,
                                GROUNDED_MAX_M * 100, "cm",
                                f"nothing on the floor on {b - a + 1} frame(s) (lowest body "
                                "surface; declare real airborne frames in the key file)", (a, b)))
    tri, axes = _hinges(skeleton)
    if tri:
        hx, r = M.hyperextension_violations(pos, wrot, tri, axes,
                                            np.radians(HYPEREXTENSION_MAX_DEG), names, clip.name)
        row.hyper_deg = float(np.degrees(hx))
        recs += r
    if clip.loop and role != "bridge":
        root = 0
        spine = heading_joint(skeleton)
        h = M.headings(np.concatenate([pos, nf[None]]), root, spine,
                       np.concatenate([wrot[:, root], nw[None, root]]))
        row.yaw_rev_s = M.yaw_rate(h, clip.fps)
        if band is not None:
            row.band = band.text
            if not band.contains(row.yaw_rev_s):
                lim = band.lo if abs(row.yaw_rev_s) < band.lo else band.hi
                recs.append(M.Violation("speed", clip.name, None, None, abs(row.yaw_rev_s), lim,
                                        "rev/s", f"yaw rate outside its band {band.text} "
                                        f"({band.lo:.3f}-{band.hi:.3f} rev/s)"))
    recs += _motion_checks(clip, skeleton, row, exemptions or MO.Exemptions())
    recs += RS.resampled_checks(clip, skeleton, row, play_fps, exemptions)
    row.violations = len(recs)
    return row, recs


def _motion_checks(clip, skeleton, row: ClipRow, ex: MO.Exemptions) -> list[M.Violation]:
    """Checks 9 and 10 on one clip; fills the row's figures. A loop is sampled two frames
    past its end (the next cycle, delta applied), so its seam is judged like any frame."""
    F = clip.num_frames
    n = F + 2 if clip.loop else F
    r, t = clip.sample(np.arange(n, dtype=np.float64))
    pos, wrot = forward_kinematics(skeleton, r, t)
    frames = np.arange(n) % F
    rd = MO.read_motion(pos, clip.fps, frames, ex.impact_mask(frames), skeleton.names,
                        clip.name)
    recs = rd.records
    row.speed_m_s, row.accel_m_s2 = rd.speed_raw, rd.accel_raw
    row.speed_peak, row.accel_peak = RA.Peak(*rd.speed_peak), RA.Peak(*rd.accel_peak)
    row.low_cm = float(M.lowest_surface(pos[:F], skeleton.radius).min()) * 100
    m = F + 1 if clip.loop else F
    sk = MO.skating(pos[:m], wrot[:m], skeleton, clip.fps, counted=F, frames=frames[:m],
                    sweep=ex.sweep_masks(frames[:m]))
    row.skate_pct, row.contact_frames = sk.ratio * 100, sk.contact_frames
    return recs + MO.skate_violations(sk, clip.name)


# -------------------------------------------------------------------- library
def lint_library(library, clips: Mapping[str, object], skeleton,
                 bands: Mapping[str, Band] | None = None,
                 airborne: Mapping[str, list] | None = None,
                 expectations: Mapping[str, Expectation] | None = None,
                 exemptions: Mapping[str, MO.Exemptions] | None = None) -> LintReport:
    """Run every check on a library and its built clips (name -> Clip; missing clips are
    reported by the graph check). ``bands`` defaults to assets/lint_bands.toml;
    ``airborne`` (clip -> frame ranges) to the key files next to the library's built clips
    (``<clip_dir>/../keys``, see ``load_airborne``); ``expectations`` to the ``[expect]``
    tables of assets/lint_bands.toml (pass {} to skip check 8); ``exemptions`` (clip ->
    declared impacts and sweeps, checks 9 and 10) to the same key files
    (``motion.load_exemptions``)."""
    if bands is None:
        bands = load_bands()
    if expectations is None:
        expectations = load_expectations()
    if airborne is None:
        cd = getattr(library, "clip_dir", None)
        airborne = load_airborne(Path(cd).parent / "keys") if cd is not None else {}
    if exemptions is None:
        cd = getattr(library, "clip_dir", None)
        exemptions = MO.load_exemptions(Path(cd).parent / "keys") if cd is not None else {}
    role: dict[str, tuple[str, str | None]] = {}
    for s in library.states.values():
        role.setdefault(s.clip, ("loop" if s.is_loop else "oneshot", s.name))
    for b in library.bridges:
        if b.clip:
            role.setdefault(b.clip, ("bridge", None))
    report = LintReport()
    rows: dict[str, ClipRow] = {}
    for name in sorted(clips, key=lambda n: (list(role).index(n) if n in role else len(role), n)):
        clip = clips[name]
        r, state = role.get(name, ("clip", None))
        row, recs = lint_clip(clip, skeleton, r, bands.get(state) if state else None,
                              airborne.get(name), exemptions.get(name),
                              getattr(library, "fps", None))
        if state in expectations:
            row.contacts, crecs = check_expectation(clip, skeleton, expectations[state])
            row.violations += len(crecs)
            recs = recs + crecs
        rows[name] = row
        report.rows.append(row)
        report.violations += recs
    bridge_recs = bridge_endpoints(library, clips, skeleton, rows)
    bridge_recs += bridge_velocities(library, clips, skeleton, rows)
    for v in bridge_recs:
        if v.clip in rows:
            rows[v.clip].violations += 1
    report.violations += bridge_recs
    rate_recs = RA.rate_violations(library, {n: (r.speed_peak, r.accel_peak)
                                             for n, r in rows.items() if r.speed_peak})
    report.violations += rate_recs
    graph = graph_violations(library, clips, skeleton)
    clip_of = {s.name: s.clip for s in library.states.values()}
    clip_of.update({b.name: b.clip for b in library.bridges if b.clip})
    for v in graph + rate_recs:
        row = rows.get(clip_of.get(v.clip, ""))
        if row is not None:
            row.violations += 1
    report.violations += graph
    return report


def load_available_clips(library) -> dict:
    """Every built clip the library names that exists in its clip directory (name -> Clip).
    Missing ones are left out for the graph check to report; unreadable ones raise
    AssetError."""
    from sequencer.core.clip import load_clip
    if library.clip_dir is None:
        return {}
    names = {s.clip for s in library.states.values()} | {b.clip for b in library.bridges if b.clip}
    out = {}
    for n in sorted(names):
        p = Path(library.clip_dir) / f"{n}.npz"
        if p.exists():
            out[n] = load_clip(p)
    return out
