"""The table-top arena: table (top at z = 0), lights, cameras and global settings."""

import numpy as np
from dm_control import composer

# Sites in this group are hidden from the default renderer (so the transparent target
# never shows up in perception's depth images); videos enable it to mark the target.
TARGET_SITE_GROUP = 3
PERCEPTION_CAMERA = "perception"
SIDE_CAMERA = "side"
CAMERA_NAMES = (PERCEPTION_CAMERA, SIDE_CAMERA, "overhead", "fixed")


def look_at_xyaxes(position, target, up=(0.0, 0.0, 1.0)):
    """MJCF `xyaxes` of a camera at `position` looking at `target` (camera looks along -z)."""
    forward = np.asarray(target, float) - np.asarray(position, float)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, up)
    right /= np.linalg.norm(right)
    camera_up = np.cross(right, forward)
    return tuple(np.round(np.r_[right, camera_up], 6))


class TableArena(composer.Arena):
    """DAPG's table (0.9 m square, top at z = 0) with named cameras.

    Cameras: `perception` looks at the workspace from the side opposite the hand (so
    the hand rarely hides the object at the start of an episode); `side` frames the
    whole reach for videos; `overhead` looks straight down; `fixed` is DAPG's view.
    """

    def _build(self, name="table_arena", shadows=False):
        super()._build(name=name)
        root = self._mjcf_root
        # DAPG's solver settings: they keep grasps from slipping.
        root.option.iterations = 20
        root.option.noslip_iterations = 20
        root.option.timestep = 0.002
        # MuJoCo's Euler integrates the gyroscopic forces of a free body explicitly:
        # an elongated object (hammer, banana, bottle, camera) that a contact spins
        # past a few tens of rad/s then speeds up on its own until MuJoCo aborts the
        # step (bench/stability.py). implicitfast keeps its spin bounded, and treats
        # the joint damping implicitly as Euler does.
        root.option.integrator = "implicitfast"
        # The shadow map makes RGB rendering several times slower on Mesa llvmpipe
        # (bench/README.md, 'Figures formerly in code comments').
        root.visual.quality.shadowsize = 2048 if shadows else 0
        # No multisampling: a multisampled depth buffer resolves to the depth of its
        # first sample (off the pixel centre by (-1/8, 3/8) of a pixel on Mesa), so
        # an oblique surface back-projects millimetres off; one sample is the centre.
        root.visual.quality.offsamples = 0
        root.visual.get_children("global").offwidth = 1280
        root.visual.get_children("global").offheight = 960
        root.visual.map.znear = 0.01
        root.visual.headlight.ambient = (0.3, 0.3, 0.3)
        root.visual.headlight.diffuse = (0.5, 0.5, 0.5)

        # composer.Arena adds a skybox and a ground plane; keep the skybox only.
        for geom in root.worldbody.find_all("geom"):
            geom.remove()
        root.asset.add("texture", name="table_texture", type="2d", builtin="checker",
                       rgb1=(0.75, 0.72, 0.68), rgb2=(0.7, 0.67, 0.63), width=64, height=64)
        root.asset.add("material", name="table_material", texture="table_texture",
                       texrepeat=(4, 4))
        root.asset.add("material", name="floor_material", rgba=(0.3, 0.32, 0.35, 1))
        table = root.worldbody.add("body", name="table")
        self._table_top = table.add(
            "geom", name="table_top", type="box", size=(0.45, 0.45, 0.025), pos=(0, 0, -0.025),
            material="table_material", friction=(1, 0.5, 0.01))
        for index, (x, y) in enumerate([(0.4, 0.4), (-0.4, 0.4), (0.4, -0.4), (-0.4, -0.4)]):
            table.add("geom", name=f"table_leg_{index}", type="cylinder", size=(0.03, 0.45),
                      pos=(x, y, -0.5), contype=0, conaffinity=0, material="table_material")
        root.worldbody.add("geom", name="floor", type="plane", size=(2, 2, 0.1), pos=(0, 0, -0.95),
                           material="floor_material", contype=0, conaffinity=0)

        root.worldbody.add("light", name="top_light", pos=(0, 0, 2.0), dir=(0, 0, -1),
                           directional=True, diffuse=(0.6, 0.6, 0.6), castshadow=shadows)
        root.worldbody.add("light", name="front_light", pos=(-1, -1, 3), dir=(1, 1, -3),
                           diffuse=(0.3, 0.3, 0.3), castshadow=False)

        cameras = {
            PERCEPTION_CAMERA: ((0.0, 0.6, 0.5), (0.0, 0.05, 0.0)),
            SIDE_CAMERA: ((0.8, -0.05, 0.45), (0.0, -0.05, 0.12)),
            "overhead": ((0.0, 0.05, 1.1), (0.0, 0.0501, 0.0)),
            "fixed": ((0.0, -0.7, 0.7), (0.0, 0.0, 0.15)),
        }
        fovy = {PERCEPTION_CAMERA: 45, SIDE_CAMERA: 50, "overhead": 45, "fixed": 60}
        self._cameras = {}
        for camera_name, (position, target) in cameras.items():
            up = (0, 1, 0) if camera_name == "overhead" else (0, 0, 1)
            self._cameras[camera_name] = root.worldbody.add(
                "camera", name=camera_name, pos=position,
                xyaxes=look_at_xyaxes(position, target, up), fovy=fovy[camera_name])

        self._target_site = root.worldbody.add(
            "site", name="target", type="sphere", size=(0.035,), pos=(0, 0, 0.2),
            rgba=(0.1, 0.9, 0.2, 0.35), group=TARGET_SITE_GROUP)

    @property
    def table_top(self):
        return self._table_top

    @property
    def target_site(self):
        """Marks the goal; its position is set per episode (a model field, no recompile)."""
        return self._target_site

    @property
    def cameras(self):
        return self._cameras
