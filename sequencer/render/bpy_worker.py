"""The child-process side of the bpy renderer: build a Blender scene from a job, then
render it or save it as a .blend.

    python sequencer/render/bpy_worker.py JOB.json

This is the only module of sequencer that imports bpy, and it runs only in a child
process started by ``sequencer.render.blender`` (bpy is not thread-safe and bundles its
own libraries, OpenEXR among them). It does no choreography work: the parent computes
the camera path, the skinned character's mesh and weights, the stage mesh and the markers
(from the GL-free ``camera``, ``scene_spec`` and ``sequencer.character`` modules) and hands them over
as ``JOB.json`` plus ``JOB.npz`` (keys below, every array in the timeline's Y-up world).
It imports numpy, bpy and the GL-free ``sequencer.core.quat`` (the parent puts its own
copy of the package first on PYTHONPATH), never the render package or its OpenGL stack.

Axes. Our world is Y-up (x = the dancer's left, z = the way the rest pose faces);
Blender's is Z-up. A point converts by the fixed proper rotation (+90 degrees about X)

    AXIS = [[1, 0, 0],        blender (X, Y, Z) = (x, -z, y)
            [0, 0, -1],       so the rest pose faces Blender's -Y ("front" view)
            [0, 1, 0]]        and the dancer's left stays +X.

Rotations. Bones point from their joint towards their main child (roll 0), so each
bone's rest orientation B_j (armature space, read back from Blender after edit mode)
is not the identity. With C_j = AXIS^T B_j, the bone's rest frame expressed in our axes,
the pose-bone rotation that reproduces our local rotation q_j is the conjugate

    rotation_quaternion_j = c_j* (x) q_j (x) c_j        (w, x, y, z, as in sequencer)

and the root bone's location is C_root^T (t - rest_root), with t the root translation.
Then every bone's head lands on the timeline's joint position (tests check 1 mm).

Frames. Blender frame k shows timeline frame k (frame_start = 0, frame_end = F - 1),
at the timeline's fps, so times agree (k / fps) and markers sit on plan frames.

Protocol. Progress goes to stdout as ``@@SEQ frame <blender frame> <done> <total>``;
a finished job prints ``@@SEQ done``. Errors print ``@@SEQ error <message>`` and exit 3.
Everything else on stdout/stderr is Blender's own log.

JOB.npz keys:
    rest_positions (J, 3), parents (J,), rotations (F, J, 4), root_translation (F, 3)
    cam_poses (F, 4, 4) camera-to-world (looking down -Z, +Y up: Blender's camera axes)
    char_verts (V, 3) rest pose, char_faces (T, 3), char_joints (V, 4) joint indices,
    char_weights (V, 4) (rows sum to 1), char_fmat (T,), char_vcol (V, 3) linear;
    floor_verts, floor_faces, floor_vcol (linear)

Character. One mesh in the rest pose (= the armature's rest, so no bind step), one
vertex group per bone with the mesh's four weights a vertex, an Armature modifier with
preserve volume on (Blender's dual-quaternion skinning, as the pyrender path's DQS).
"""
from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from sequencer.core import quat as Q

AXIS = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
AXIS4 = np.eye(4)
AXIS4[:3, :3] = AXIS


def say(*words) -> None:
    print("@@SEQ", *words, flush=True)


# ------------------------------------------------------------------ scene building

def to_blender(v: np.ndarray) -> np.ndarray:
    return np.asarray(v, dtype=np.float64) @ AXIS.T


def bone_tails(rest: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Tail per bone (our axes): towards the child with the longest offset, else along
    the bone's own offset (leaves), never shorter than 2 cm."""
    J = len(parents)
    tails = np.empty_like(rest)
    for j in range(J):
        kids = [k for k in range(J) if parents[k] == j]
        if kids:
            k = max(kids, key=lambda k: np.linalg.norm(rest[k] - rest[j]))
            d = rest[k] - rest[j]
        else:
            p = parents[j]
            d = (rest[j] - rest[p]) * 0.5 if p >= 0 else np.array([0.0, 0.1, 0.0])
        n = np.linalg.norm(d)
        if n < 0.02:
            d = (d / n * 0.02) if n > 1e-9 else np.array([0.0, 0.02, 0.0])
        tails[j] = rest[j] + d
    return tails


def new_mesh(bpy, name, verts, faces, smooth: bool):
    me = bpy.data.meshes.new(name)
    me.from_pydata(to_blender(verts).tolist(), [], np.asarray(faces, dtype=np.int64).tolist())
    me.polygons.foreach_set("use_smooth", [smooth] * len(me.polygons))
    me.update()
    return me


def colour_attribute(me, vcol: np.ndarray) -> None:
    attr = me.color_attributes.new("Col", "FLOAT_COLOR", "POINT")
    rgba = np.concatenate([np.asarray(vcol, float), np.ones((len(vcol), 1))], axis=1)
    attr.data.foreach_set("color", rgba.ravel().tolist())
    me.color_attributes.active_color = attr
    me.color_attributes.render_color_index = 0


def principled(bpy, name, rgb=None, roughness=0.62, use_vertex_colour=False):
    """A Principled BSDF (metallic 0, IOR 1.5: f0 = 0.04, as pyrender's metallic-roughness
    material). rgb is linear; with use_vertex_colour the base colour is the 'Col' attribute."""
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    bsdf = nt.nodes["Principled BSDF"]
    bsdf.inputs["Metallic"].default_value = 0.0
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["IOR"].default_value = 1.5
    if use_vertex_colour:
        attr = nt.nodes.new("ShaderNodeVertexColor")
        attr.layer_name = "Col"
        nt.links.new(attr.outputs["Color"], bsdf.inputs["Base Color"])
        mat.diffuse_color = (0.5, 0.5, 0.5, 1.0)
    else:
        bsdf.inputs["Base Color"].default_value = (*rgb, 1.0)
        mat.diffuse_color = (*rgb, 1.0)
    mat.roughness = roughness
    return mat


def fcurves_for(action, obj, data_path: str, n: int, group: str):
    """n F-curves for data_path on obj's slot, created through the 4.4+ slotted-action
    API when present, else the legacy one."""
    if hasattr(action, "fcurve_ensure_for_datablock"):
        return [action.fcurve_ensure_for_datablock(obj, data_path, index=i)
                for i in range(n)]
    return [action.fcurves.new(data_path, index=i, action_group=group) for i in range(n)]


def set_keys(fc, frames: np.ndarray, values: np.ndarray) -> None:
    fc.keyframe_points.add(len(frames))
    co = np.empty((len(frames), 2))
    co[:, 0] = frames
    co[:, 1] = values
    fc.keyframe_points.foreach_set("co", co.ravel().tolist())
    # interpolation: every key is a frame, so LINEAR between them (enum value 1)
    fc.keyframe_points.foreach_set("interpolation", [1] * len(frames))
    fc.update()


def build_scene(bpy, job: dict, data) -> dict:
    """The whole scene from the job: settings, armature and its action, character,
    stage, lights, world, camera and markers. Returns {"scene", "arm"}."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    F = int(data["rotations"].shape[0])
    _scene_settings(scene, job, F)
    frames = np.arange(F, dtype=np.float64)
    names = job["joint_names"]
    arm, C = _armature(bpy, scene, names, np.asarray(data["parents"], dtype=np.int64),
                       np.asarray(data["rest_positions"], dtype=np.float64))
    _animate(bpy, arm, job, data, C, frames)
    if job.get("character", True) and len(data["char_verts"]):
        _character(bpy, scene, arm, job, data)
    if len(data["floor_verts"]):
        _stage(bpy, scene, data, job)
    _lights(bpy, scene, job)
    _world(bpy, scene, job)
    _camera(bpy, scene, job, data, frames)
    for frame, name in job["markers"]:   # markers at every segment boundary
        scene.timeline_markers.new(str(name), frame=int(frame))
    scene.frame_set(0)
    return {"scene": scene, "arm": arm}


def _scene_settings(scene, job: dict, F: int) -> None:
    """Name, frame range and rate, units, size, and the Standard view transform."""
    scene.name = "sequencer"
    num, den = job["fps"] if isinstance(job["fps"], list) else (int(job["fps"]), 1)
    # Blender's rate is fps / fps_base: 29.97 is 30 / 1.001, as Blender's own presets have it
    scene.render.fps = -(-num // den)
    scene.render.fps_base = scene.render.fps * den / num
    scene.frame_start = 0
    scene.frame_end = max(F - 1, 0)
    scene.unit_settings.system = "METRIC"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.display_settings.display_device = "sRGB"
    w, h = job.get("size", [1280, 720])
    scene.render.resolution_x, scene.render.resolution_y = int(w), int(h)
    scene.render.resolution_percentage = 100


def _armature(bpy, scene, names, parents: np.ndarray, rest: np.ndarray):
    """The armature "dancer", bone heads at the rest joint positions (Blender axes);
    returns (object, C (J, 3, 3): each bone's rest frame in our axes, AXIS^T B_j)."""
    arm_data = bpy.data.armatures.new("dancer")
    arm_data.display_type = "OCTAHEDRAL"
    arm = bpy.data.objects.new("dancer", arm_data)
    scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    heads = to_blender(rest)
    tails = to_blender(bone_tails(rest, parents))
    ebs = []
    for j, n in enumerate(names):
        eb = arm_data.edit_bones.new(n)
        eb.head = heads[j].tolist()
        eb.tail = tails[j].tolist()
        eb.roll = 0.0
        eb.use_connect = False
        if parents[j] >= 0:
            eb.parent = ebs[parents[j]]
        ebs.append(eb)
    bpy.ops.object.mode_set(mode="OBJECT")
    B = np.array([np.array(arm_data.bones[n].matrix_local)[:3, :3] for n in names])  # (J,3,3)
    return arm, np.einsum("ji,njk->nik", AXIS, B)


def _animate(bpy, arm, job: dict, data, C: np.ndarray, frames: np.ndarray) -> None:
    """The baked animation: one action on the armature (see the module docstring)."""
    names = job["joint_names"]
    F = len(frames)
    rest = np.asarray(data["rest_positions"], dtype=np.float64)
    c = Q.canonical(Q.from_matrix(C))                                 # (J, 4), w >= 0
    rot = np.asarray(data["rotations"], dtype=np.float64)            # (F, J, 4)
    basis = Q.multiply(Q.multiply(Q.inverse(c)[None], rot), c[None])
    basis = Q.hemisphere_continuous(Q.normalize(basis))
    root_t = np.asarray(data["root_translation"], dtype=np.float64)  # (F, 3)
    loc = (root_t - rest[0]) @ C[0]                                    # C_root^T (t - rest)
    arm.animation_data_create()
    action = bpy.data.actions.new(job.get("action_name", "choreography"))
    arm.animation_data.action = action
    for j, n in enumerate(names):
        pb = arm.pose.bones[n]
        pb.rotation_mode = "QUATERNION"
        fcs = fcurves_for(action, arm, f'pose.bones["{n}"].rotation_quaternion', 4, n)
        for i, fc in enumerate(fcs):
            set_keys(fc, frames, basis[:, j, i])
    for i, fc in enumerate(fcurves_for(action, arm, f'pose.bones["{names[0]}"].location', 3, names[0])):
        set_keys(fc, frames, loc[:, i])
    action.use_frame_range = True
    action.frame_start, action.frame_end = 0, max(F - 1, 0)
    if hasattr(arm.animation_data, "action_slot") and arm.animation_data.action_slot is None \
            and len(getattr(action, "slots", [])):
        arm.animation_data.action_slot = action.slots[0]


def _character(bpy, scene, arm, job: dict, data) -> None:
    """The skinned character: weighted vertex groups on the armature, DQS deformation."""
    names = job["joint_names"]
    me = new_mesh(bpy, "dancer_body", data["char_verts"], data["char_faces"], smooth=True)
    for m in job["materials"]:
        me.materials.append(principled(bpy, m["name"], tuple(m["rgb"]), m.get("roughness", 0.62),
                                       use_vertex_colour=bool(m.get("vertex_colour"))))
    me.polygons.foreach_set("material_index", np.asarray(data["char_fmat"], int).tolist())
    colour_attribute(me, data["char_vcol"])
    body = bpy.data.objects.new("dancer_body", me)
    scene.collection.objects.link(body)
    vj = np.asarray(data["char_joints"], dtype=np.int64)
    vw = np.asarray(data["char_weights"], dtype=np.float64)
    live = vw > 0
    for j in np.unique(vj[live]):
        vg = body.vertex_groups.new(name=names[j])
        rows, cols = np.nonzero((vj == j) & live)
        for i, w in zip(rows.tolist(), vw[rows, cols].tolist()):
            vg.add([i], w, "REPLACE")
    body.parent = arm
    mod = body.modifiers.new("armature", "ARMATURE")
    mod.object = arm
    mod.use_vertex_groups = True
    mod.use_deform_preserve_volume = True      # dual quaternions, as the pyrender path


def _stage(bpy, scene, data, job: dict) -> None:
    """The stage: mat, border, grid lines and the floor around them (vertex colours, as
    the pyrender path), with the floor's fade (``stage_fade``) in its material."""
    fme = new_mesh(bpy, "stage", data["floor_verts"], data["floor_faces"], smooth=False)
    colour_attribute(fme, data["floor_vcol"])
    mat = principled(bpy, "stage", roughness=0.85, use_vertex_colour=True)
    if job.get("stage_fade"):
        _fade_material(mat, job["stage_fade"])
    fme.materials.append(mat)
    stage = bpy.data.objects.new("stage", fme)
    scene.collection.objects.link(stage)


def _fade_material(mat, fade: dict) -> None:
    """The pyrender shader's floor fade (shaders/lean_mesh.frag) as nodes (Cycles, EEVEE):
    coverage = smoothstep in 1 / distance from the stage centre (1 at ``start`` metres,
    0 at ``end``) times smoothstep(0, ``haze``, sine of the view's angle below the
    horizon: the Z of Geometry's Incoming, toward the eye); the surface is mixed with a
    Transparent BSDF by it, so the transparent film shows the backdrop through the far
    floor, as pyrender's premultiplied alpha does. Workbench has no node materials: there
    the floor stays opaque to its rim."""
    nt = mat.node_tree
    out = nt.nodes["Material Output"]
    bsdf = nt.nodes["Principled BSDF"]
    geo = nt.nodes.new("ShaderNodeNewGeometry")
    rel = nt.nodes.new("ShaderNodeVectorMath")
    rel.operation = "SUBTRACT"
    cx, cy = to_blender(np.asarray(fade["centre"], dtype=np.float64))[:2]
    rel.inputs[1].default_value = (float(cx), float(cy), 0.0)
    flat = nt.nodes.new("ShaderNodeVectorMath")
    flat.operation = "MULTIPLY"
    flat.inputs[1].default_value = (1.0, 1.0, 0.0)
    dist = nt.nodes.new("ShaderNodeVectorMath")
    dist.operation = "LENGTH"
    inv = nt.nodes.new("ShaderNodeMath")
    inv.operation = "DIVIDE"
    inv.inputs[0].default_value = 1.0
    far = _smoothstep(nt, 1.0 / float(fade["end"]), 1.0 / float(fade["start"]))
    nt.links.new(geo.outputs["Position"], rel.inputs[0])
    nt.links.new(rel.outputs["Vector"], flat.inputs[0])
    nt.links.new(flat.outputs["Vector"], dist.inputs[0])
    nt.links.new(dist.outputs["Value"], inv.inputs[1])
    nt.links.new(inv.outputs["Value"], far.inputs["Value"])
    up = nt.nodes.new("ShaderNodeSeparateXYZ")
    haze = _smoothstep(nt, 0.0, float(fade["haze"]))
    nt.links.new(geo.outputs["Incoming"], up.inputs["Vector"])
    nt.links.new(up.outputs["Z"], haze.inputs["Value"])
    cover = nt.nodes.new("ShaderNodeMath")
    cover.operation = "MULTIPLY"
    nt.links.new(far.outputs["Result"], cover.inputs[0])
    nt.links.new(haze.outputs["Result"], cover.inputs[1])
    clear = nt.nodes.new("ShaderNodeBsdfTransparent")
    mix = nt.nodes.new("ShaderNodeMixShader")
    nt.links.new(cover.outputs["Value"], mix.inputs["Fac"])
    nt.links.new(clear.outputs["BSDF"], mix.inputs[1])
    nt.links.new(bsdf.outputs["BSDF"], mix.inputs[2])
    nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
    if hasattr(mat, "surface_render_method"):
        mat.surface_render_method = "BLENDED"     # EEVEE: the alpha is blended, not dithered
    elif hasattr(mat, "blend_method"):
        mat.blend_method = "BLEND"


def _smoothstep(nt, lo: float, hi: float):
    """A Map Range node: smoothstep of its Value from lo to hi, clamped to 0..1."""
    node = nt.nodes.new("ShaderNodeMapRange")
    node.interpolation_type = "SMOOTHSTEP"
    node.clamp = True
    node.inputs["From Min"].default_value = lo
    node.inputs["From Max"].default_value = hi
    node.inputs["To Min"].default_value = 0.0
    node.inputs["To Max"].default_value = 1.0
    return node


def _lights(bpy, scene, job: dict) -> None:
    """The key is a sun (shines down its local -Z); fill and rim are point lights placed
    as the pyrender scene places them (distance_m from the stage centre, 1 m up), with
    the power that gives the same irradiance at the centre: P = E * 4 pi d^2."""
    from mathutils import Matrix
    for L in job["lights"]:
        if L.get("kind") == "point":
            d = float(L["distance_m"])
            ld = bpy.data.lights.new(L["name"], "POINT")
            ld.color = tuple(L["rgb"])
            ld.energy = float(L["strength"]) * 4.0 * math.pi * d * d
            ld.use_shadow = bool(L["shadows"])
            ld.shadow_soft_size = 0.25
            lo = bpy.data.objects.new(L["name"], ld)
            centre = np.asarray(job.get("stage_centre", [0, 0, 0]), dtype=np.float64) + [0.0, 1.0, 0.0]
            lo.location = tuple(to_blender(centre - np.asarray(L["direction"], dtype=np.float64) * d))
            scene.collection.objects.link(lo)
            continue
        ld = bpy.data.lights.new(L["name"], "SUN")
        ld.color = tuple(L["rgb"])
        ld.energy = float(L["strength"])   # W/m^2: Cycles' diffuse = albedo/pi * E, as pyrender's
        ld.angle = math.radians(L.get("angle_deg", 1.0))
        ld.use_shadow = bool(L["shadows"])
        lo = bpy.data.objects.new(L["name"], ld)
        m = np.eye(4)   # the parent's light frame (-Z along the light), in Blender's axes
        m[:3, :3] = AXIS @ np.asarray(L["rotation"], dtype=np.float64)
        m[:3, 3] = m[:3, 2] * 10.0 + to_blender(np.asarray(job.get("stage_centre", [0, 0, 0])))
        lo.matrix_world = Matrix(m.tolist())
        scene.collection.objects.link(lo)


def _world(bpy, scene, job: dict) -> None:
    """Ambient light for every ray; the camera sees the gradient backdrop."""
    world = bpy.data.worlds.new("stage_world")
    scene.world = world
    amb = tuple(job["ambient_rgb"])
    world.color = amb
    world.use_nodes = True
    nt = world.node_tree
    bg = nt.nodes["Background"]
    bg.inputs["Color"].default_value = (*amb, 1.0)
    bg.inputs["Strength"].default_value = 1.0
    tc = nt.nodes.new("ShaderNodeTexCoord")
    sep = nt.nodes.new("ShaderNodeSeparateXYZ")
    ramp = nt.nodes.new("ShaderNodeValToRGB")
    ramp.color_ramp.interpolation = "EASE"
    ramp.color_ramp.elements[0].color = (*job["bg_bottom_rgb"], 1.0)
    ramp.color_ramp.elements[1].color = (*job["bg_top_rgb"], 1.0)
    cam_bg = nt.nodes.new("ShaderNodeBackground")
    lp = nt.nodes.new("ShaderNodeLightPath")
    mix = nt.nodes.new("ShaderNodeMixShader")
    nt.links.new(tc.outputs["Window"], sep.inputs["Vector"])
    nt.links.new(sep.outputs["Y"], ramp.inputs["Fac"])
    nt.links.new(ramp.outputs["Color"], cam_bg.inputs["Color"])
    nt.links.new(lp.outputs["Is Camera Ray"], mix.inputs["Fac"])
    nt.links.new(bg.outputs["Background"], mix.inputs[1])
    nt.links.new(cam_bg.outputs["Background"], mix.inputs[2])
    nt.links.new(mix.outputs["Shader"], nt.nodes["World Output"].inputs["Surface"])


def _camera(bpy, scene, job: dict, data, frames: np.ndarray) -> None:
    """The GL-free camera path, one key per frame."""
    cam_data = bpy.data.cameras.new("camera")
    cam_data.sensor_fit = "VERTICAL"
    cam_data.angle_y = float(job["yfov"])
    cam_data.clip_start = float(job["znear"])
    cam_data.clip_end = float(job["zfar"])
    cam = bpy.data.objects.new("camera", cam_data)
    scene.collection.objects.link(cam)
    scene.camera = cam
    poses = np.einsum("ij,fjk->fik", AXIS4, np.asarray(data["cam_poses"], dtype=np.float64))
    cam.rotation_mode = "QUATERNION"
    cq = Q.hemisphere_continuous(Q.canonical(Q.from_matrix(poses[:, :3, :3])))
    cam.animation_data_create()
    cact = bpy.data.actions.new("camera_path")
    cam.animation_data.action = cact
    for i, fc in enumerate(fcurves_for(cact, cam, "location", 3, "camera")):
        set_keys(fc, frames, poses[:, i, 3])
    for i, fc in enumerate(fcurves_for(cact, cam, "rotation_quaternion", 4, "camera")):
        set_keys(fc, frames, cq[:, i])


def configure_engine(bpy, scene, job: dict) -> None:
    eng = job["engine"]
    r = scene.render
    r.film_transparent = bool(job.get("transparent", True))
    if eng == "CYCLES":
        r.engine = "CYCLES"
        cy = scene.cycles
        cy.device = "CPU"
        cy.samples = int(job.get("samples", 16))
        cy.use_adaptive_sampling = True
        cy.max_bounces = 6
        cy.use_denoising = bool(job.get("denoise", True))
        if cy.use_denoising:
            import _cycles
            if getattr(_cycles, "with_openimagedenoise", False):
                cy.denoiser = "OPENIMAGEDENOISE"
                # OIDN at full quality costs ~4 s a 640x360 frame on two cores, far more
                # than a few samples; BALANCED with the fast prefilter is ~4x cheaper
                cy.denoising_prefilter = "FAST" if cy.samples < 64 else "ACCURATE"
                if hasattr(cy, "denoising_quality"):
                    cy.denoising_quality = "BALANCED" if cy.samples < 64 else "HIGH"
            else:
                say("warning", "this bpy build has no OpenImageDenoise: rendering without denoising")
                cy.use_denoising = False
        r.use_persistent_data = True
    elif eng == "BLENDER_WORKBENCH":
        r.engine = "BLENDER_WORKBENCH"
        sh = scene.display.shading
        sh.light = "STUDIO"
        sh.color_type = "VERTEX"     # the linear 'Col' attribute on the dancer and the stage
        sh.show_shadows = True
        sh.show_cavity = False
        sh.use_world_space_lighting = True   # light from above, not from the viewer
        scene.display.shadow_focus = 0.2
        scene.display.render_aa = "8" if int(job.get("samples", 8)) >= 8 else "5"
        key = next((L for L in job["lights"] if L["shadows"]), None)
        if key is not None:
            d = -to_blender(np.asarray(key["direction"], dtype=np.float64))
            scene.display.light_direction = tuple(d / np.linalg.norm(d))
    elif eng == "BLENDER_EEVEE_NEXT":
        r.engine = "BLENDER_EEVEE_NEXT"
        scene.eevee.taa_render_samples = int(job.get("samples", 16))
    else:
        raise ValueError(f"unknown engine {eng!r}")


def render(bpy, scene, job: dict) -> None:
    a, b = job["frames"]
    out_dir = Path(job["out_dir"])
    fmt = job["fmt"]
    im = scene.render.image_settings
    if fmt == "exr":
        # multilayer float: Combined (premultiplied linear RGBA) and the Z pass; the parent
        # rewrites it with the pyrender path's channel layout (RGBA half, Z float)
        im.file_format = "OPEN_EXR_MULTILAYER"
        im.color_depth = "32"
        im.exr_codec = "ZIP"
        bpy.context.view_layer.use_pass_z = True
    else:
        im.file_format = "PNG"
        im.color_mode = "RGBA"
        im.color_depth = "8"
        im.compression = 15
    scene.render.use_file_extension = True
    scene.render.filepath = str(out_dir / "frame_")
    # runs [first, end (exclusive), step]: a frame selection; default the one range a-b
    runs = job.get("runs") or [[a, b, 1]]
    total = sum(len(range(int(r0), int(r1), int(st))) for r0, r1, st in runs)
    parent = int(job.get("parent_pid", 0))
    done = [0]

    def on_write(sc, *_):
        done[0] += 1
        say("frame", sc.frame_current, done[0], total, sc.render.frame_path(frame=sc.frame_current))
        if parent and os.getppid() != parent:      # the parent died: stop, leave no frames
            os._exit(4)

    bpy.app.handlers.render_write.append(on_write)
    for r0, r1, st in runs:
        scene.frame_start, scene.frame_end, scene.frame_step = int(r0), int(r1) - 1, int(st)
        bpy.ops.render.render(animation=True)


def main(argv) -> int:
    job_path = Path(argv[1])
    job = json.loads(job_path.read_text(encoding="utf-8"))
    with np.load(job_path.with_suffix(".npz"), allow_pickle=False) as z:
        data = {k: z[k] for k in z.files}
    import bpy
    built = build_scene(bpy, job, data)
    scene = built["scene"]
    configure_engine(bpy, scene, job)
    if job["mode"] == "blend":
        scene.render.film_transparent = False
        bpy.ops.wm.save_as_mainfile(filepath=job["blend_path"], compress=True, check_existing=False)
    else:
        render(bpy, scene, job)
    say("done")
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main(sys.argv))
    except Exception as e:  # noqa: BLE001 (report to the parent, which raises RenderError)
        import traceback
        traceback.print_exc()
        say("error", f"{type(e).__name__}: {e}".replace("\n", " "))
        sys.stdout.flush()
        os._exit(3)
