"""Viewer-free MP4 video: offscreen frames from MuJoCo, encoded by imageio-ffmpeg.

imageio-ffmpeg ships its own ffmpeg binary, so no system ffmpeg is needed. Frames
come from the side camera with the (normally hidden) target site shown.
"""

import dataclasses
import os
import tempfile
import warnings

import dm_env
import imageio.v2 as imageio
import numpy as np

from tdrl_suite import tasks

VIDEO_SIZE = (240, 320)  # (height, width); llvmpipe renders this in ~0.1-0.3 s.
FRAME_STRIDE = 4  # Render every 4th control step: 25 frames/s for Relocate's 0.01 s steps.


class FrameRenderer:
    """Renders frames: the side camera with the target marked for Relocate tasks,
    camera 0 for other environments."""

    def __init__(self, environment: dm_env.Environment, size=VIDEO_SIZE):
        from dm_control.mujoco import wrapper

        self._environment = environment
        self._size = size
        self._scene_option = None
        self._camera = 0
        if isinstance(getattr(environment, "task", None), tasks.Relocate):
            self._camera = tasks.SIDE_CAMERA
            self._scene_option = wrapper.MjvOption()
            self._scene_option.sitegroup[tasks.TARGET_SITE_GROUP] = 1

    def __call__(self) -> np.ndarray:
        height, width = self._size
        return self._environment.physics.render(
            height, width, camera_id=self._camera, scene_option=self._scene_option
        )


@dataclasses.dataclass(frozen=True)
class Clip:
    """Frames to play at ``fps``."""

    frames: list
    fps: float

    def write(self, path: str):
        write_mp4(path, self.frames, self.fps)


def frames_per_second(environment: dm_env.Environment, stride: int = FRAME_STRIDE) -> float:
    """Real-time playback rate of frames rendered every ``stride`` control steps."""
    return 1.0 / (environment.control_timestep() * stride)


def write_mp4(path: str, frames, fps: float):
    """Encodes RGB frames (H, W, 3) as H.264 MP4, atomically (temporary file, rename)."""
    frames = list(frames)
    if not frames:
        raise ValueError(f"no frames to write to {path}")
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    fd, temporary = tempfile.mkstemp(dir=directory, prefix=".tmp-", suffix=".mp4")
    os.close(fd)
    try:
        # macro_block_size=1 keeps sizes that are not multiples of 16 unpadded. JAX warns
        # of any fork, but subprocess's fork is followed by exec of ffmpeg at once.
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", "os.fork", RuntimeWarning)
            with imageio.get_writer(temporary, format="FFMPEG", fps=fps, codec="libx264",
                                    pixelformat="yuv420p", macro_block_size=1) as writer:
                for frame in frames:
                    writer.append_data(np.asarray(frame, np.uint8))
        os.replace(temporary, path)
    except BaseException:
        os.unlink(temporary)
        raise
