"""Child-process script: FBX <-> BVH conversion with Blender (bpy). Run, never imported:

    python -m sequencer.render.bpy_convert fbx2bvh SRC DST
    python -m sequencer.render.bpy_convert bvh2fbx SRC DST

It lives in the render package because only render code may import bpy; the mocap
importer (sequencer.mocap.fbx) starts it in a subprocess.
"""
import sys


def fbx2bvh(src, dst):
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.fbx(filepath=src, automatic_bone_orientation=False)
    arms = [o for o in bpy.context.scene.objects if o.type == "ARMATURE"]
    if not arms:
        print("no armature in the FBX file", file=sys.stderr)
        sys.exit(3)
    arm = max(arms, key=lambda o: len(o.data.bones))
    start, end = 1, 1
    ad = arm.animation_data
    if ad and ad.action:
        start, end = (int(round(v)) for v in ad.action.frame_range)
    bpy.ops.object.select_all(action="DESELECT")
    arm.select_set(True)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.export_anim.bvh(filepath=dst, frame_start=start, frame_end=end, global_scale=100.0,
                            rotate_mode="NATIVE", root_transform_only=False)



def bvh2fbx(src, dst):
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_anim.bvh(filepath=src, global_scale=0.01, update_scene_fps=True,
                            update_scene_duration=True)
    bpy.ops.export_scene.fbx(filepath=dst, object_types={"ARMATURE"}, bake_anim=True,
                             add_leaf_bones=False)



if __name__ == "__main__":
    mode, src, dst = sys.argv[1:4]
    {"fbx2bvh": fbx2bvh, "bvh2fbx": bvh2fbx}[mode](src, dst)
