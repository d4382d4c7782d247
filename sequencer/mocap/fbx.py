"""FBX import through Blender: a child process runs bpy's FBX importer and BVH exporter.

bpy is imported only in the child (``python -c``), never in this process, so the package
stays importable without Blender. The BVH that comes out is Blender's: Z-up, with the
armature's rest pose as its OFFSETs; ``retarget`` detects the up axis and the scale.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from ..errors import AssetError

__all__ = ["fbx_to_bvh", "bvh_to_fbx"]

_FBX_TO_BVH = r"""
import sys
import bpy
src, dst = sys.argv[1], sys.argv[2]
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
"""

_BVH_TO_FBX = r"""
import sys
import bpy
src, dst = sys.argv[1], sys.argv[2]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=src, global_scale=0.01, update_scene_fps=True,
                        update_scene_duration=True)
bpy.ops.export_scene.fbx(filepath=dst, object_types={"ARMATURE"}, bake_anim=True,
                         add_leaf_bones=False)
"""


def _run(script: str, src: Path, dst: Path, timeout_s: float) -> Path:
    dst.parent.mkdir(parents=True, exist_ok=True)
    try:
        r = subprocess.run([sys.executable, "-c", script, str(src), str(dst)],
                           capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        raise AssetError(f"{src}: Blender did not finish within {timeout_s:.0f} s") from None
    if r.returncode != 0 or not dst.exists():
        tail = (r.stderr or r.stdout).strip().splitlines()[-5:]
        hint = " (is bpy installed? `python -c \"import bpy\"`)" if "No module named 'bpy'" in r.stderr else ""
        raise AssetError(f"{src}: Blender could not convert the file{hint}: " + " | ".join(tail))
    return dst


def fbx_to_bvh(fbx: str | Path, bvh: str | Path, timeout_s: float = 300.0) -> Path:
    """Convert an FBX take into a BVH file with Blender (in a child process)."""
    fbx = Path(fbx)
    if not fbx.exists():
        raise AssetError(f"{fbx}: FBX file not found")
    return _run(_FBX_TO_BVH, fbx, Path(bvh), timeout_s)


def bvh_to_fbx(bvh: str | Path, fbx: str | Path, timeout_s: float = 300.0) -> Path:
    """Convert a BVH file into FBX with Blender (used by the tests to make an FBX take)."""
    return _run(_BVH_TO_FBX, Path(bvh), Path(fbx), timeout_s)
