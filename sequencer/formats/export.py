"""Exporters for baked timelines: BVH (sequencer.formats.bvh) and glTF 2.0 binary (.glb).

The glTF holds the skinned character on a real skin (``sequencer.character.gltf_skin``):
one node per joint (rest offsets as translations), the character's mesh with JOINTS_0 /
WEIGHTS_0, skin 0 with its inverse bind matrices, and one animation "choreography"
sampled at the score's fps (root translation + every joint's rotation, LINEAR), the fps
and frame range in ``extras``. Blender's glTF importer makes one armature with one action
of it. The character is the render's (assets/character/default.npz), or a user's rig
(``--character``: its own joints, bind pose and weights, the timeline retargeted onto
it). ``markers=True`` exports the skeleton alone, a small marker mesh on each joint.

The glTF also carries the director's camera (``camera=True``, the default): a perspective
camera node "director" keyed on every frame in the same animation, the track the render
and the .blend use (``director_camera``: the plan's shots through
sequencer.core.shot_track, the follow camera for a plan without shots, as
sequencer.render.camera_track.camera_for("score") picks), framed at the render's default
aspect (16:9) with its lens (yfov 38 degrees). Its conventions: docs/exports.md.

Frames: timeline frame k is at t = k / fps in the glTF, line k of the BVH's MOTION, and
Blender frame k of a .blend (docs/exports.md). Written with pygltflib (a well-kept glTF
library) rather than by hand.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sequencer.core.errors import AssetError
from sequencer.core.files import atomic_write

__all__ = ["export_glb", "export_bvh", "read_glb_positions", "director_camera"]

EXPORT_ASPECT = 16 / 9
"""The aspect the exported camera frames at: the render's default (1280x720), as the
.blend export's camera."""


def director_camera(tl, aspect: float = EXPORT_ASPECT):
    """The director's camera over ``tl`` (core.camera.CameraPath): the plan's shots
    (core.shot_track.shot_track) or, for a plan without shots (an old timeline), the
    follow camera: core.shot_track.director_track, the track render.camera_track.camera_for
    ("score") renders through."""
    from sequencer.core.shot_track import director_track
    return director_track(tl, aspect)


def export_bvh(tl, path, character=None) -> None:
    """Write the timeline as BVH on its own skeleton (sequencer.formats.bvh), atomically.
    A BVH carries no mesh: ``character`` must be None or the default one."""
    if character is not None and character.is_user_rig:
        raise AssetError(f"{character.source}: a BVH holds the generic skeleton only; "
                         "export a --character as .glb")
    from sequencer.formats.bvh import write_timeline_bvh
    write_timeline_bvh(path, tl)


def _marker_mesh(size: float = 0.025):
    """An octahedron, (positions (6,3) float32, indices (24,) uint16)."""
    v = np.array([[size, 0, 0], [-size, 0, 0], [0, size, 0], [0, -size, 0], [0, 0, size], [0, 0, -size]],
                 dtype=np.float32)
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]],
                 dtype=np.uint16)
    return v, f.reshape(-1)


def export_glb(tl, path, character=None, markers: bool = False, camera: bool = True) -> None:
    """Write the timeline as a binary glTF 2.0 file, atomically. ``character``: a
    ``sequencer.character.rig.Character`` (None: the default skinned dancer); markers:
    the skeleton alone, a marker mesh per joint; camera: the director's camera node
    "director" and its keys (not with markers)."""
    if not markers:
        from sequencer.character.gltf_skin import GltfCamera, export_skinned_glb, export_user_glb
        from sequencer.character.rig import default_character
        ch = character or default_character()
        cam = GltfCamera(director_camera(tl), EXPORT_ASPECT) if camera and tl.num_frames else None
        if ch.is_user_rig:
            export_user_glb(tl, path, ch.mesh, ch.joint_map, rig=ch, camera=cam)
        else:
            export_skinned_glb(tl, path, ch.mesh, camera=cam)
        return
    _export_markers(tl, path)


def _export_markers(tl, path) -> None:
    import pygltflib as G

    path = Path(path)
    sk = tl.skeleton
    F, J = tl.num_frames, sk.num_joints
    blobs: list[bytes] = []
    views: list = []
    accessors: list = []

    def add(arr: np.ndarray, target=None, minmax=False, comp=G.FLOAT, type_=None) -> int:
        arr = np.ascontiguousarray(arr)
        offset = sum(len(b) for b in blobs)
        data = arr.tobytes()
        pad = (-len(data)) % 4
        blobs.append(data + b"\0" * pad)
        views.append(G.BufferView(buffer=0, byteOffset=offset, byteLength=len(data), target=target))
        kw = {}
        if minmax:
            flat = arr.reshape(arr.shape[0], -1)
            kw = {"min": flat.min(axis=0).tolist(), "max": flat.max(axis=0).tolist()}
        ncomp = 1 if arr.ndim == 1 else arr.shape[1]
        accessors.append(G.Accessor(bufferView=len(views) - 1, componentType=comp, count=arr.shape[0],
                                    type=type_ or {1: G.SCALAR, 3: G.VEC3, 4: G.VEC4}[ncomp], **kw))
        return len(accessors) - 1

    materials = [G.Material(name="joint", pbrMetallicRoughness=G.PbrMetallicRoughness(
        baseColorFactor=[0.9, 0.45, 0.1, 1.0], metallicFactor=0.0, roughnessFactor=0.7))]
    mv, mi = _marker_mesh()
    pos_acc = add(mv, target=G.ARRAY_BUFFER, minmax=True)
    idx_acc = add(mi, target=G.ELEMENT_ARRAY_BUFFER, comp=G.UNSIGNED_SHORT, type_=G.SCALAR)
    meshes = [G.Mesh(name="joint_marker", primitives=[
        G.Primitive(attributes=G.Attributes(POSITION=pos_acc), indices=idx_acc, material=0)])]
    mesh_of = {n: 0 for n in sk.names}
    nodes = []
    for j in range(J):
        off = sk.offsets[j] if sk.parents[j] >= 0 else np.asarray(tl.root_translation[0], float)
        nodes.append(G.Node(name=sk.names[j], translation=[float(x) for x in off],
                            mesh=mesh_of.get(sk.names[j]), children=[]))
    for j in range(J):
        p = int(sk.parents[j])
        if p >= 0:
            nodes[p].children.append(j)
    times = (np.arange(F, dtype=np.float32) / np.float32(tl.fps)).astype(np.float32)
    t_acc = add(times, minmax=True)
    samplers, channels = [], []
    tr_acc = add(np.asarray(tl.root_translation, np.float32))
    samplers.append(G.AnimationSampler(input=t_acc, output=tr_acc, interpolation="LINEAR"))
    channels.append(G.AnimationChannel(sampler=0, target=G.AnimationChannelTarget(node=0, path="translation")))
    rot = np.asarray(tl.rotations, np.float32)
    for j in range(J):
        q = np.ascontiguousarray(rot[:, j][:, [1, 2, 3, 0]])  # glTF is x, y, z, w
        acc = add(q)
        samplers.append(G.AnimationSampler(input=t_acc, output=acc, interpolation="LINEAR"))
        channels.append(G.AnimationChannel(sampler=len(samplers) - 1,
                                           target=G.AnimationChannelTarget(node=j, path="rotation")))
    blob = b"".join(blobs)
    gltf = G.GLTF2(
        asset=G.Asset(generator="sequencer", version="2.0"),
        scene=0, scenes=[G.Scene(name="sequencer", nodes=[0])], nodes=nodes, meshes=meshes,
        materials=materials, accessors=accessors, bufferViews=views,
        buffers=[G.Buffer(byteLength=len(blob))],
        animations=[G.Animation(name="choreography", samplers=samplers, channels=channels)],
    )
    gltf.set_binary_blob(blob)
    with atomic_write(path, mode=None) as tmp:
        gltf.save_binary(str(tmp))


def read_glb_positions(path) -> tuple[list[str], np.ndarray, float]:
    """Read back a .glb written by export_glb: (joint names, world positions (F, J, 3), fps)
    of the skin's joints (every node when there is no skin: the marker export), computed
    from its node hierarchy and animation with pygltflib. Used by tests."""
    import pygltflib as G
    from sequencer.core import quat as Q

    g = G.GLTF2().load_binary(str(path))
    blob = g.binary_blob()

    def read(ai):
        a = g.accessors[ai]
        bv = g.bufferViews[a.bufferView]
        n = {G.SCALAR: 1, G.VEC3: 3, G.VEC4: 4}[a.type]
        dt = {G.FLOAT: np.float32, G.UNSIGNED_SHORT: np.uint16, G.UNSIGNED_INT: np.uint32}[a.componentType]
        arr = np.frombuffer(blob, dtype=dt, count=a.count * n, offset=(bv.byteOffset or 0) + (a.byteOffset or 0))
        return arr.reshape(a.count, n) if n > 1 else arr

    J = len(g.nodes)
    parents = [-1] * J
    for i, n in enumerate(g.nodes):
        for c in n.children or []:
            parents[c] = i
    anim = g.animations[0]
    times = None
    local_t = np.array([n.translation or [0.0, 0.0, 0.0] for n in g.nodes], float)
    rots = {}
    trans = {}
    for ch in anim.channels:
        s = anim.samplers[ch.sampler]
        times = read(s.input)
        out = read(s.output).astype(float)
        if ch.target.path == "rotation":
            rots[ch.target.node] = out[:, [3, 0, 1, 2]]
        elif ch.target.path == "translation":
            trans[ch.target.node] = out
    F = len(times)
    pos = np.zeros((F, J, 3))
    wrot = np.zeros((F, J, 4))
    order = sorted(range(J), key=lambda j: _depth(parents, j))
    for j in order:
        r = rots.get(j, Q.identity((F,)))
        t = trans.get(j, np.broadcast_to(local_t[j], (F, 3)))
        p = parents[j]
        if p < 0:
            wrot[:, j], pos[:, j] = r, t
        else:
            wrot[:, j] = Q.multiply(wrot[:, p], r)
            pos[:, j] = pos[:, p] + Q.rotate(wrot[:, p], t)
    fps = 1.0 / float(times[1] - times[0]) if F > 1 else 0.0
    joints = list(g.skins[0].joints) if g.skins else list(range(J))
    return [g.nodes[j].name for j in joints], pos[:, joints], fps


def _depth(parents, j) -> int:
    d = 0
    while parents[j] >= 0:
        j, d = parents[j], d + 1
    return d
