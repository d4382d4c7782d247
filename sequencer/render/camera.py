"""The render's camera paths: sequencer.core.camera (numpy only, in core because the
bake's ``look at camera`` follows the director's track, sequencer.core.shot_track, which
frames with it). Re-exported here for the renderers and older callers."""
from sequencer.core.camera import (CAMERA_KINDS, RENDER_CAMERAS, CameraPath, camera_path,
                                   fit_distance, gaussian_smooth, look_at, running_max)

__all__ = ["CameraPath", "CAMERA_KINDS", "RENDER_CAMERAS", "camera_path", "fit_distance",
           "look_at", "gaussian_smooth", "running_max"]
