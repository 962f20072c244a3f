"""Viewer-free MP4 video: offscreen frames from MuJoCo, encoded by imageio-ffmpeg.

imageio-ffmpeg ships its own ffmpeg binary, so no system ffmpeg is needed. Frames
come from the side camera with the (normally hidden) target site shown and, for
T-DRL, an inset of the predicted finger pose against the hand's current one.
"""

import dataclasses
import warnings

import dm_env
import imageio.v2 as imageio
import numpy as np

from tdrl_suite import atomic, tasks
from tdrl_suite.agents import EnvLoopObserver
from tdrl_suite.tasks import joints

# (height, width); llvmpipe's time for a frame this size: bench/README.md, 'Figures
# formerly in code comments'.
VIDEO_SIZE = (240, 320)
FRAME_STRIDE = 4  # Render every 4th control step: 25 frames/s for Relocate's 0.01 s steps.


INSET_BAR_WIDTH, INSET_HEIGHT, INSET_MARGIN = 4, 48, 6  # Pixels.


def draw_pose_inset(frame: np.ndarray, target_pose, finger_positions) -> np.ndarray:
    """Draws a bar per finger joint in the top-right corner: the current angle as a
    green bar, the episode's target (T-DRL's predicted pose) as a white tick, both
    scaled to the joint's range."""
    low, high = joints.FINGER_JOINT_RANGES[:, 0], joints.FINGER_JOINT_RANGES[:, 1]

    def heights(angles):
        fraction = np.clip((np.asarray(angles) - low) / (high - low), 0.0, 1.0)
        return np.round(fraction * (INSET_HEIGHT - 1)).astype(int)

    frame = frame.copy()
    width = INSET_BAR_WIDTH * len(low)
    top, left = INSET_MARGIN, frame.shape[1] - width - INSET_MARGIN
    panel = frame[top:top + INSET_HEIGHT, left:left + width]
    panel[:] = panel // 3  # Darkened backdrop.
    for i, (current, target) in enumerate(zip(heights(finger_positions), heights(target_pose))):
        x = slice(i * INSET_BAR_WIDTH, (i + 1) * INSET_BAR_WIDTH - 1)
        panel[INSET_HEIGHT - 1 - current:, x] = (60, 200, 90)
        panel[INSET_HEIGHT - 1 - target, x] = (255, 255, 255)
    return frame


class FrameRenderer:
    """Renders frames: the side camera with the target marked for Relocate tasks (and,
    once the episode has a target pose, its inset), camera 0 for other environments."""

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
        physics = self._environment.physics
        frame = physics.render(height, width, camera_id=self._camera, scene_option=self._scene_option)
        task = self._environment.task
        if self._scene_option is not None and task.target_pose is not None:
            frame = draw_pose_inset(frame, task.target_pose, task.finger_positions(physics))
        return frame


class FrameRecorder(EnvLoopObserver):
    """Appends an episode's frames to ``frames``: the first, every ``FRAME_STRIDE``-th step's
    and the last."""

    def __init__(self, renderer: FrameRenderer, frames: list):
        self._renderer = renderer
        self._frames = frames
        self._steps = 0

    def observe_first(self, environment, timestep):
        self._steps = 0
        self._frames.append(self._renderer())

    def observe(self, environment, timestep, action):
        self._steps += 1
        if self._steps % FRAME_STRIDE == 0 or timestep.last():
            self._frames.append(self._renderer())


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
    # macro_block_size=1 keeps sizes that are not multiples of 16 unpadded. JAX warns
    # of any fork, but subprocess's fork is followed by exec of ffmpeg at once.
    with atomic.atomic_path(path, suffix=".mp4") as temporary, warnings.catch_warnings():
        warnings.filterwarnings("ignore", "os.fork", RuntimeWarning)
        with imageio.get_writer(temporary, format="FFMPEG", fps=fps, codec="libx264",
                                pixelformat="yuv420p", macro_block_size=1) as writer:
            for frame in frames:
                writer.append_data(np.asarray(frame, np.uint8))
