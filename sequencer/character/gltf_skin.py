"""A timeline as a glTF 2.0 binary (.glb) with the skinned character on a real skin.

Layout:
- nodes 0..J-1: the skeleton's joints, named as in the timeline, a parent-before-child
  hierarchy; rest translations are the skeleton offsets (the root's is its bind
  position), rest rotations the identity (the bind pose is the rest T-pose);
- node J ("dancer"): the mesh, with skin 0; at the scene root, as glTF asks of skinned
  meshes (their node transform is ignored);
- skin 0: joints 0..J-1, skeleton 0, inverseBindMatrices (the inverse of each joint's
  bind world matrix), the mesh's JOINTS_0 (u16) / WEIGHTS_0 (f32, four per vertex);
- node J + 1 ("director", when a camera path is given): the director's camera, a
  perspective camera (yfov, aspectRatio, znear, zfar of the path) at the scene root; its
  node transform is the path's camera-to-world pose (glTF's camera looks down its -Z
  axis with +Y up, the convention of sequencer.core.camera's poses, so the pose is the
  node's transform as it is), frame 0's pose at rest, and the shots in its ``extras``
  ({"shots": [[first frame, "close on head"], ...]});
- one animation "choreography": root translation + every joint's rotation, LINEAR,
  one key per timeline frame, and the camera node's translation + rotation on the same
  keys (LINEAR as the .blend's camera: a cut is a jump between two frame keys).

Time convention (the project's, as BVH and .blend): timeline frame k is keyed at
t = k / fps seconds, so at the timeline's fps frame k lands on frame k, the first key at
frame 0. The frame rate and range are recorded in ``extras`` of the asset, the scene
and the animation: {"fps": fps, "frame_start": 0, "frame_end": F - 1}. glTF itself has
no frame rate: an importer must be set to that fps (Blender: scene.render.fps before
import) for key k to fall on frame k.

glTF viewers skin by linear blending (LBS); the video uses dual quaternions, so the two
differ slightly where a limb twists. Written with pygltflib.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sequencer.core.errors import SequencerError
from sequencer.core.files import atomic_write
from sequencer.character.mesh import DEFAULT_CHARACTER_NPZ, load_character

__all__ = ["export_skinned_glb", "export_user_glb", "read_skinned_glb", "GltfCamera"]


class GltfCamera:
    """A camera path (sequencer.core.camera.CameraPath: camera-to-world poses looking down
    -Z, +Y up, in the timeline's world) as a glTF camera node: ``translation`` (F, 3),
    ``rotation_xyzw`` (F, 4) unit quaternions on one hemisphere from key to key (an
    importer that interpolates them component-wise, as Blender's f-curves do, turns the
    short way), the perspective ``yfov`` (radians), ``aspect``, ``znear``, ``zfar``."""

    def __init__(self, path, aspect: float, name: str = "director"):
        from sequencer.core import quat as Q
        poses = np.asarray(path.poses, dtype=np.float64)
        q = Q.hemisphere_continuous(Q.canonical(Q.from_matrix(poses[:, :3, :3])))
        self.translation = poses[:, :3, 3].copy()
        self.rotation_xyzw = Q.normalize(q)[:, [1, 2, 3, 0]]
        self.yfov, self.aspect = float(path.yfov), float(aspect)
        self.znear, self.zfar, self.name = float(path.znear), float(path.zfar), str(name)
        starts = ([] if path.shot is None or not len(path.shot) else
                  [0] + [int(k) for k in np.flatnonzero(np.diff(path.shot)) + 1])
        self.shots = [[k, str(path.labels[int(path.shot[k])])] for k in starts]

    def gltf_camera(self, G):
        return G.Camera(name=self.name, type="perspective", perspective=G.Perspective(
            yfov=self.yfov, aspectRatio=self.aspect, znear=self.znear, zfar=self.zfar))

    def node(self, G, camera_index: int):
        """The camera's node at frame 0's pose, the shots in its extras."""
        return G.Node(name=self.name, camera=camera_index,
                      translation=[float(x) for x in self.translation[0]],
                      rotation=[float(x) for x in self.rotation_xyzw[0]],
                      extras={"shots": self.shots} if self.shots else {})


class _Buffer:
    """Accumulates accessors into one binary buffer (4-byte aligned views)."""

    def __init__(self, G):
        self.G, self.blobs, self.views, self.accessors, self.size = G, [], [], [], 0

    def add(self, arr, comp, type_, target=None, minmax=False, normalized=None) -> int:
        G = self.G
        arr = np.ascontiguousarray(arr)
        data = arr.tobytes()
        self.views.append(G.BufferView(buffer=0, byteOffset=self.size, byteLength=len(data),
                                       target=target))
        pad = (-len(data)) % 4
        self.blobs.append(data + b"\0" * pad)
        self.size += len(data) + pad
        kw = {}
        if minmax:
            flat = arr.reshape(arr.shape[0], -1).astype(np.float64)
            kw = {"min": flat.min(axis=0).tolist(), "max": flat.max(axis=0).tolist()}
        if normalized is not None:
            kw["normalized"] = normalized
        self.accessors.append(G.Accessor(bufferView=len(self.views) - 1, componentType=comp,
                                         count=int(arr.shape[0]), type=type_, **kw))
        return len(self.accessors) - 1


def export_skinned_glb(tl, path, character=DEFAULT_CHARACTER_NPZ, camera=None) -> Path:
    """Write ``tl`` with the skinned ``character`` (.npz path or CharacterMesh on the
    timeline's skeleton) to ``path`` atomically (a temporary name in the same folder,
    renamed into place, mode 0644). ``camera``: a ``GltfCamera`` (the director's camera
    node and its keys) or None (no camera)."""
    mesh = load_character(character) if isinstance(character, (str, Path)) else character
    sk = tl.skeleton
    names = list(sk.names)
    missing = [n for n in mesh.joint_names if n not in names]
    if missing:
        raise SequencerError(f"character {mesh.name!r}: joints {missing[:5]} are not in the "
                             "timeline's skeleton")
    if tl.num_frames < 1:
        raise SequencerError("the timeline has no frames to export")
    remap = np.array([names.index(n) for n in mesh.joint_names], dtype=np.int64)
    J = sk.num_joints
    bind = sk.rest_positions()
    bind[remap] = mesh.bind_positions
    ibm = np.tile(np.eye(4), (J, 1, 1))
    ibm[:, :3, 3] = -bind
    rest_t = np.array([bind[0] if sk.parents[j] < 0 else sk.offsets[j] for j in range(J)])
    rot = np.asarray(tl.rotations, np.float64)
    rot = rot / np.linalg.norm(rot, axis=-1, keepdims=True)
    return _write(path, mesh, remap, names, sk.parents, ibm, rest_t, None, None, rot,
                  {0: np.asarray(tl.root_translation, np.float64)}, tl.fps, camera)


def export_user_glb(tl, path, character, joint_map: dict, rig=None, camera=None) -> Path:
    """Write ``tl`` retargeted onto a user character (import_gltf/import_fbx) as a .glb of
    the character's own rig: its joint names, bind pose and inverse bind matrices, one
    animation of its joints' local rotations (and its root joints' translations). With
    ``rig`` (its rig.Character) the planted feet and hands are held by the contact IK,
    as in the render. ``camera``: as export_skinned_glb's (the rig is posed in the
    timeline's world, so the director's camera frames it as in the render)."""
    from scipy.spatial.transform import Rotation
    from sequencer.character.retarget import retarget_joint_matrices
    if tl.num_frames < 1:
        raise SequencerError("the timeline has no frames to export")
    if rig is not None:
        from sequencer.core import quat as Q
        from sequencer.core.kinematics import forward_kinematics
        from sequencer.character.proportions import timeline_contacts
        pos, wrot = forward_kinematics(tl.skeleton, tl.rotations, tl.root_translation)
        gm = np.zeros(pos.shape[:2] + (4, 4))
        gm[..., :3, :3], gm[..., :3, 3], gm[..., 3, 3] = Q.to_matrix(wrot), pos, 1.0
        w = rig.pose(tl.skeleton, gm, timeline_contacts(tl))
    else:
        w = retarget_joint_matrices(tl.skeleton, tl.rotations, tl.root_translation, character,
                                    joint_map)
    parents = np.asarray(character.joint_parents)
    ibm = character.inverse_bind_matrices()
    bind = np.linalg.inv(ibm)

    def local(m):                                 # (..., J, 4, 4) world -> parent-local
        out = m.copy()
        has = parents >= 0
        out[..., has, :, :] = np.linalg.inv(m[..., parents[has], :, :]) @ m[..., has, :, :]
        return out

    def trs(m):
        a = m[..., :3, :3]
        scale = np.cbrt(np.linalg.det(a))
        r = Rotation.from_matrix((a / scale[..., None, None]).reshape(-1, 3, 3)).as_quat()
        return m[..., :3, 3], r.reshape(a.shape[:-2] + (4,))[..., [3, 0, 1, 2]], scale

    rest_t, rest_q, rest_s = trs(local(bind))
    _, anim_q, _ = trs(local(w))
    roots = {int(j): local(w)[:, j, :3, 3] for j in np.flatnonzero(parents < 0)}
    J = len(character.joint_names)
    return _write(path, character, np.arange(J), list(character.joint_names), parents, ibm,
                  rest_t, rest_q, rest_s, anim_q, roots, tl.fps, camera)


def _write(path, mesh, remap, names, parents, ibm, rest_t, rest_q, rest_s, anim_q,
           anim_t: dict, fps: int, camera=None) -> Path:
    """The glb: joint nodes (rest TRS), the skinned mesh node, the skin, one animation of
    rotations anim_q (F, J, 4 w,x,y,z) for every joint and translations anim_t {joint: (F, 3)};
    with ``camera`` (GltfCamera) its node and keys."""
    import pygltflib as G
    F, J = anim_q.shape[0], len(names)
    buf = _Buffer(G)
    attrs = G.Attributes(
        POSITION=buf.add(mesh.vertices.astype(np.float32), G.FLOAT, G.VEC3, G.ARRAY_BUFFER, True),
        NORMAL=buf.add(mesh.normals.astype(np.float32), G.FLOAT, G.VEC3, G.ARRAY_BUFFER),
        COLOR_0=buf.add(mesh.colours_linear(), G.FLOAT, G.VEC4, G.ARRAY_BUFFER),
        JOINTS_0=buf.add(remap[mesh.joints].astype(np.uint16), G.UNSIGNED_SHORT, G.VEC4,
                         G.ARRAY_BUFFER),
        WEIGHTS_0=buf.add(mesh.weights.astype(np.float32), G.FLOAT, G.VEC4, G.ARRAY_BUFFER))
    idx = buf.add(mesh.faces.astype(np.uint32).reshape(-1), G.UNSIGNED_INT, G.SCALAR,
                  G.ELEMENT_ARRAY_BUFFER)
    ibm32 = np.asarray(ibm, np.float32)
    ibm_acc = buf.add(np.ascontiguousarray(ibm32.transpose(0, 2, 1)).reshape(J, 16),
                      G.FLOAT, G.MAT4)                       # glTF matrices: column-major
    nodes = []
    for j in range(J):
        kw = {}
        if rest_q is not None:
            kw["rotation"] = [float(x) for x in np.asarray(rest_q[j])[[1, 2, 3, 0]]]
        if rest_s is not None and abs(float(rest_s[j]) - 1.0) > 1e-9:
            kw["scale"] = [float(rest_s[j])] * 3
        nodes.append(G.Node(name=names[j], translation=[float(x) for x in rest_t[j]],
                            children=[], **kw))
    for j in range(J):
        if parents[j] >= 0:
            nodes[int(parents[j])].children.append(j)
    nodes.append(G.Node(name="dancer", mesh=0, skin=0))
    times = np.arange(F, dtype=np.float64) / float(fps)
    t_acc = buf.add(times.astype(np.float32), G.FLOAT, G.SCALAR, minmax=True)
    samplers, channels = [], []

    def channel(node, path_, values):
        samplers.append(G.AnimationSampler(input=t_acc, interpolation="LINEAR",
                                           output=buf.add(np.ascontiguousarray(values, np.float32),
                                                          G.FLOAT, G.VEC3 if path_ == "translation" else G.VEC4)))
        channels.append(G.AnimationChannel(sampler=len(samplers) - 1,
                                           target=G.AnimationChannelTarget(node=node, path=path_)))
    for j, tr in sorted(anim_t.items()):
        channel(j, "translation", tr)
    for j in range(J):
        channel(j, "rotation", anim_q[:, j][:, [1, 2, 3, 0]])           # glTF: x, y, z, w
    cameras = []
    if camera is not None:
        if len(camera.translation) != F:
            raise SequencerError(f"the camera path has {len(camera.translation)} frames, "
                                 f"the timeline {F}")
        cameras.append(camera.gltf_camera(G))
        nodes.append(camera.node(G, 0))
        samplers.append(G.AnimationSampler(input=t_acc, interpolation="LINEAR", output=buf.add(
            camera.translation.astype(np.float32), G.FLOAT, G.VEC3, minmax=True)))
        channels.append(G.AnimationChannel(sampler=len(samplers) - 1,
                                           target=G.AnimationChannelTarget(node=J + 1, path="translation")))
        channel(J + 1, "rotation", camera.rotation_xyzw)
    extras = {"fps": fps if isinstance(fps, int) else float(fps), "frame_start": 0, "frame_end": F - 1,
              "time_convention": "timeline frame k is keyed at t = k / fps"}
    material = G.Material(name="dancer", pbrMetallicRoughness=G.PbrMetallicRoughness(
        baseColorFactor=[1.0, 1.0, 1.0, 1.0], metallicFactor=0.0, roughnessFactor=0.6))
    blob = b"".join(buf.blobs)
    roots = [j for j in range(J) if parents[j] < 0]
    gltf = G.GLTF2(
        asset=G.Asset(generator="sequencer", version="2.0", extras=dict(extras)),
        scene=0, scenes=[G.Scene(name="sequencer", nodes=roots + [J] + ([J + 1] if cameras else []),
                                 extras=dict(extras))], cameras=cameras,
        nodes=nodes, meshes=[G.Mesh(name="dancer", primitives=[
            G.Primitive(attributes=attrs, indices=idx, material=0)])],
        skins=[G.Skin(name="dancer", joints=list(range(J)), skeleton=roots[0],
                      inverseBindMatrices=ibm_acc)],
        materials=[material], accessors=buf.accessors, bufferViews=buf.views,
        buffers=[G.Buffer(byteLength=len(blob))],
        animations=[G.Animation(name="choreography", samplers=samplers, channels=channels,
                                extras=dict(extras))])
    gltf.set_binary_blob(blob)
    path = Path(path)
    with atomic_write(path, mode=None) as tmp:
        gltf.save_binary(str(tmp))
    return path


def read_skinned_glb(path, frame: int) -> dict:
    """Read a .glb written by ``export_skinned_glb`` back with pygltflib and pose it at a
    frame, by the glTF rules (node hierarchy, animation keys, skin, LBS). Returns
    {"fps", "frames", "joint_names", "vertices" (V, 3) skinned, "joint_world" (J, 4, 4)}.
    Used by the tests as an independent reading of the file."""
    import pygltflib as G
    from scipy.spatial.transform import Rotation

    g = G.GLTF2().load_binary(str(path))
    blob = g.binary_blob()
    ncomp = {G.SCALAR: 1, G.VEC3: 3, G.VEC4: 4, G.MAT4: 16}
    dtypes = {G.FLOAT: np.float32, G.UNSIGNED_SHORT: np.uint16, G.UNSIGNED_INT: np.uint32}

    def read(ai):
        a = g.accessors[ai]
        bv = g.bufferViews[a.bufferView]
        n = ncomp[a.type]
        arr = np.frombuffer(blob, dtype=dtypes[a.componentType], count=a.count * n,
                            offset=(bv.byteOffset or 0) + (a.byteOffset or 0))
        return arr.reshape(a.count, n) if n > 1 else arr

    skin = g.skins[0]
    joints = list(skin.joints)
    local = {i: np.eye(4) for i in range(len(g.nodes))}
    trs = {i: (np.array(n.translation or [0, 0, 0], float), np.array(n.rotation or [0, 0, 0, 1], float))
           for i, n in enumerate(g.nodes)}
    scale = {i: np.array(n.scale or [1, 1, 1], float) for i, n in enumerate(g.nodes)}
    anim = g.animations[0]
    times = None
    for ch in anim.channels:
        s = anim.samplers[ch.sampler]
        times = read(s.input)
        val = read(s.output)[frame].astype(float)
        t, r = trs[ch.target.node]
        trs[ch.target.node] = (val, r) if ch.target.path == "translation" else (t, val)
    for i, (t, r) in trs.items():
        local[i][:3, :3] = Rotation.from_quat(r).as_matrix() * scale[i][None, :]
        local[i][:3, 3] = t
    parent = {c: i for i, n in enumerate(g.nodes) for c in (n.children or [])}
    world = {}

    def w(i):
        if i not in world:
            world[i] = local[i] if i not in parent else w(parent[i]) @ local[i]
        return world[i]

    jw = np.stack([w(j) for j in joints])
    ibm = read(skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1).astype(float)
    prim = g.meshes[0].primitives[0]
    pos = read(prim.attributes.POSITION).astype(float)
    jt = read(prim.attributes.JOINTS_0).astype(np.int64)
    wt = read(prim.attributes.WEIGHTS_0).astype(float)
    sm = jw @ ibm
    blend = np.einsum("vk,vkij->vij", wt, sm[jt])
    verts = np.einsum("vij,vj->vi", blend[:, :3, :3], pos) + blend[:, :3, 3]
    ex = g.animations[0].extras or {}
    return {"fps": ex.get("fps"), "frames": len(times), "joint_names": [g.nodes[j].name for j in joints],
            "vertices": verts, "joint_world": jw, "times": np.asarray(times, float),
            "scene_extras": g.scenes[0].extras, "faces": read(prim.indices).reshape(-1, 3)}
