"""Write assets/clips/keys/freeze.headstand.toml (run from the repository root: `python
scripts/freeze_headstand_keys.py`, then `python -m sequencer.authoring.build --only
freeze.headstand`): the headstand freeze's phase poses (crouch, tripod, tuck, hold), sampled
on every frame the crown is down with the hips placed so the keyed pose's crown sits on its
spot (forward kinematics of the pose), so the crown holds its spot without a plant.

Why a script: a keyed clip's ``anchor`` holds a joint on every frame, and the crown must
only be held while it is down; keying those frames by hand would be 33 root keys."""
import numpy as np
from scipy.interpolate import PchipInterpolator
from sequencer.core.skeleton import load_skeleton
from sequencer.core import quat as Q
from sequencer.core.kinematics import forward_kinematics
sk = load_skeleton()
CROWN = np.array([0.02, 0.01, 0.62])
CH = ["root_rot", "spine_3", "neck", "head", "pelvis_l", "pelvis_r", "knee_l", "knee_r", "ankle_l", "ankle_r"]
crouch = dict(root_rot=[0, 0, 30], spine_3=[10, 0, 0], neck=[-15, 0, 0], head=[0, 0, 0],
              pelvis_l=[-95, 0, 12], pelvis_r=[-95, 0, -12], knee_l=[120, 0, 0], knee_r=[120, 0, 0],
              ankle_l=[0, 0, 0], ankle_r=[0, 0, 0])
tripod = dict(root_rot=[0, 0, 125], spine_3=[15, 0, 0], neck=[5, 0, 0], head=[5, 0, 0],
              pelvis_l=[-135, 0, 15], pelvis_r=[-135, 0, -15], knee_l=[125, 0, 0], knee_r=[125, 0, 0],
              ankle_l=[20, 0, 0], ankle_r=[20, 0, 0])
tuck = dict(root_rot=[0, 0, 165], spine_3=[5, 0, 0], neck=[-15, 0, 0], head=[-5, 0, 0],
            pelvis_l=[-115, 0, 10], pelvis_r=[-115, 0, -10], knee_l=[130, 0, 0], knee_r=[130, 0, 0],
            ankle_l=[30, 0, 0], ankle_r=[30, 0, 0])
hold = dict(root_rot=[0, 0, 178], spine_3=[-3, 0, 0], neck=[-25, 0, 0], head=[-10, 0, 0],
            pelvis_l=[-5, 0, 8], pelvis_r=[-5, 0, -8], knee_l=[5, 0, 0], knee_r=[5, 0, 0],
            ankle_l=[40, 0, 0], ankle_r=[40, 0, 0])
phases = [(0, crouch), (2, crouch), (10, tripod), (18, tuck), (23, hold), (29, hold), (34, tuck),
          (42, tripod), (50, crouch), (52, crouch)]
FR = 52
xs = np.array([f for f, _ in phases], float)
samp = {}
for ch in CH:
    ys = np.array([p[ch] for _, p in phases], float)
    xx = np.concatenate([[xs[0] - 1], xs, [xs[-1] + 1]]); yy = np.vstack([ys[:1], ys, ys[-1:]])
    samp[ch] = PchipInterpolator(xx, yy, axis=0)(np.arange(FR + 1))
def _pose(f):
    rot = Q.identity((1, sk.num_joints))
    rot[0, 0] = Q.from_euler(samp["root_rot"][f][None], "YZX")[0]
    for ch in CH[1:]:
        rot[0, sk.index(ch)] = Q.from_euler(samp[ch][f][None], "XYZ")[0]
    return rot


def knee_poles(f, root):
    """The legs' poles that keep the keyed knees where they are (the IK's own bulge rule)."""
    pos = forward_kinematics(sk, _pose(f), root[None])[0][0]
    out = {}
    for side in "lr":
        a, b, c = (pos[sk.index(f"{j}_{side}")] for j in ("pelvis", "knee", "ankle"))
        line = (c - a) / max(np.linalg.norm(c - a), 1e-9)
        bulge = (b - a) - np.dot(b - a, line) * line
        out[f"pole_leg_{side}"] = b + bulge * 4.0
    return out


CROUCH_POLES = {"pole_leg_l": [0.4, 0.8, 0.9], "pole_leg_r": [-0.4, 0.8, 0.9]}   # the chair's


def pose_root(f):
    rot = Q.identity((1, sk.num_joints))
    rot[0, 0] = Q.from_euler(samp["root_rot"][f][None], "YZX")[0]
    for ch in CH[1:]:
        rot[0, sk.index(ch)] = Q.from_euler(samp[ch][f][None], "XYZ")[0]
    pos = forward_kinematics(sk, rot, np.zeros((1, 3)))[0][0]
    return pos[sk.index("crown")]
down = range(10, 43)          # the crown on its spot
lines = ['''# freeze.headstand: the headstand freeze. From the chair's crouch (f0-2, f50-52: the chair's
# bridge clips join it to footwork and the get-up) the crown goes down on the floor in front
# of the hands (a tripod, f10), the hips rise over it with the knees tucked (f18) and the
# legs straighten up into the headstand (f23-29, held at f26), then the same way down.
# The hands stay planted where the crouch has them; the crown is held on its spot: from f10
# to f42 every frame is keyed, the hips placed so the keyed pose's crown sits there
# (written by scripts/freeze_headstand_keys.py from its phase poses: edit those, not the frames).
kind = "oneshot"
frames = 52
hold_frame = 26
root_order = "YZX"            # root_rot = [yaw, roll about the leaning torso, lean forward]
''']
def fmt(v): return "[" + ", ".join(f"{x:.3f}".rstrip("0").rstrip(".") if abs(x) > 1e-9 else "0" for x in v) + "]"
keys = []
for f in [0, 2] + list(down) + [50, 52]:
    k = {ch: samp[ch][f] for ch in CH}
    if f in down:
        root = CROWN - pose_root(f)
    elif f in (5, 39):           # coming down onto / lifting off the spot: 4 cm above it
        root = CROWN + [0, 0.04, 0] - pose_root(f)
    else:
        root = np.array([0.0, 0.45, 0.0])
    k.update(knee_poles(f, root) if f in down else CROUCH_POLES)
    keys.append((f, root, k))
for f, root, k in keys:
    lines.append(f"[[key]]\nframe = {f}\nroot = {fmt(root)}\n" + "".join(f"{ch} = {fmt(v)}\n" for ch, v in k.items()))
lines.append('''[[plant]]
effector = "palm_l"
start = 0
end = 52
at = [0.20, 0.03, 0.40]
[[plant]]
effector = "palm_r"
start = 0
end = 52
at = [-0.16, 0.03, 0.40]
[[plant]]
effector = "foot_l"
start = 0
end = 10
ease = 6
at = [0.20, 0.03, 0.20]
[[plant]]
effector = "foot_r"
start = 0
end = 10
ease = 6
at = [-0.20, 0.03, 0.20]
[[plant]]
effector = "foot_l"
start = 42
end = 52
ease = 6
at = [0.20, 0.03, 0.20]
[[plant]]
effector = "foot_r"
start = 42
end = 52
ease = 6
at = [-0.20, 0.03, 0.20]
''')
open("assets/clips/keys/freeze.headstand.toml", "w", encoding="utf-8").write("\n".join(lines))
print("ok")
