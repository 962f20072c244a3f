"""The six objects to relocate, as composer entities built from primitives.

Sizes follow the ContactPose objects; those are 3D-printed replicas, so the light
masses below (0.05-0.25 kg) are faithful. Collision geometry is a few primitives
per object so contacts stay cheap. Each prop has a free joint, a site at its centre
of mass, and a `rest_pose`: the height of its frame and its orientation when it lies
on the table (z = 0) before a random yaw is applied. Elongated objects (banana,
hammer, bottle) lie on their side with the long axis along the prop's local x.
"""

import dataclasses

import mujoco
import numpy as np
from dm_control import composer, mjcf
from dm_control.composer.observation import observable

_FRICTION = (1.0, 0.5, 0.01)


@dataclasses.dataclass(frozen=True)
class PropSpec:
    """What a prop is made of.

    Attributes:
      name: the object's name, used in task names (`relocate_<name>`).
      mass: total mass in kg.
      rgba: colour of its visual geoms.
      geoms: primitives as dicts of MJCF geom attributes (type, size, pos, euler).
      rest_height: z of the prop's frame when it rests on the table.
      long_axis: unit vector of the long axis in the prop frame, or None (round).
      rest_quaternion: orientation (w, x, y, z) in which it rests, before the yaw.
    """

    name: str
    mass: float
    rgba: tuple
    geoms: tuple
    rest_height: float
    long_axis: tuple | None = None
    rest_quaternion: tuple = (1.0, 0.0, 0.0, 0.0)

    def resting_quaternion(self, yaw: float) -> np.ndarray:
        """The rest orientation turned by ``yaw`` about world z (how a reset places the prop)."""
        quaternion = np.empty(4)
        mujoco.mju_mulQuat(quaternion, np.array([np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]),
                           np.array(self.rest_quaternion, float))
        return quaternion

    def resting_yaw(self, quaternion) -> float:
        """The yaw that ``resting_quaternion`` turns the rest orientation by to reach ``quaternion``."""
        turn, rest_inverse = np.empty(4), np.empty(4)
        mujoco.mju_negQuat(rest_inverse, np.array(self.rest_quaternion, float))
        mujoco.mju_mulQuat(turn, np.asarray(quaternion, float), rest_inverse)
        return float(2 * np.arctan2(turn[3], turn[0]))


def _banana_geoms():
    """Five capsules (1.8 cm radius) along an arc of radius 0.14 m: 20 cm tip to tip."""
    radius, arc_radius = 0.018, 0.14
    angles = np.linspace(-0.6, 0.6, 6)
    points = np.stack([arc_radius * np.sin(angles), arc_radius * (1 - np.cos(angles)),
                       np.zeros_like(angles)], axis=1)
    points[:, 1] -= points[:, 1].mean()
    return tuple(
        dict(type="capsule", size=(radius,), fromto=tuple(np.round(np.r_[start, end], 5)))
        for start, end in zip(points[:-1], points[1:]))


PROP_SPECS = {
    spec.name: spec for spec in (
        PropSpec("apple", 0.15, (0.8, 0.1, 0.1, 1),
                 (dict(type="sphere", size=(0.0375,)),
                  dict(type="cylinder", size=(0.003, 0.008), pos=(0, 0, 0.04), visual_only=True)),
                 rest_height=0.0375),
        PropSpec("banana", 0.12, (0.95, 0.85, 0.2, 1), _banana_geoms(),
                 rest_height=0.018, long_axis=(1, 0, 0)),
        PropSpec("light_bulb", 0.06, (0.95, 0.95, 0.8, 1),
                 # Lying on its side: glass bulb (6 cm) + neck + screw base, 11 cm in all.
                 (dict(type="sphere", size=(0.03,), pos=(0.025, 0, 0)),
                  dict(type="cylinder", size=(0.016, 0.012), pos=(-0.012, 0, 0), euler=(0, 1.5708, 0)),
                  dict(type="cylinder", size=(0.013, 0.0125), pos=(-0.0365, 0, 0), euler=(0, 1.5708, 0))),
                 # It rests tilted 13.4 deg (bulb up) on the glass and the base's rim:
                 # measured by letting it settle in simulation.
                 rest_height=0.0239, long_axis=(1, 0, 0),
                 rest_quaternion=(0.99321, 0.0, -0.11635, 0.0)),
        PropSpec("camera", 0.2, (0.15, 0.15, 0.18, 1),
                 # 11 x 7 x 6 cm body with a lens on its front (+y) face.
                 (dict(type="box", size=(0.055, 0.035, 0.03)),
                  dict(type="cylinder", size=(0.022, 0.015), pos=(0, 0.05, 0), euler=(1.5708, 0, 0))),
                 rest_height=0.03),
        PropSpec("hammer", 0.25, (0.55, 0.35, 0.2, 1),
                 # 25 cm handle along x, a 10 cm head across it at +x.
                 (dict(type="box", size=(0.125, 0.012, 0.012)),
                  dict(type="box", size=(0.0175, 0.05, 0.0175), pos=(0.11, 0, 0.0055))),
                 rest_height=0.012, long_axis=(1, 0, 0)),
        PropSpec("bottle", 0.15, (0.2, 0.6, 0.9, 1),
                 # Lying on its side: a 14 cm body (7 cm across), a 6 cm neck at +x.
                 (dict(type="cylinder", size=(0.035, 0.07), pos=(-0.03, 0, 0), euler=(0, 1.5708, 0)),
                  dict(type="cylinder", size=(0.014, 0.03), pos=(0.07, 0, 0), euler=(0, 1.5708, 0))),
                 rest_height=0.035, long_axis=(1, 0, 0)),
    )
}
OBJECT_NAMES = tuple(PROP_SPECS)


class Prop(composer.Entity):
    """A rigid object with a free joint and a centre-of-mass site."""

    def _build(self, spec: PropSpec):
        self._spec = spec
        # Geoms sit on the worldbody: attached with `arena.add_free_entity`, the
        # attachment frame becomes the object's body and carries the free joint.
        self._mjcf_root = mjcf.RootElement(model=spec.name)
        collision = [g for g in spec.geoms if not g.get("visual_only")]
        total_volume = sum(_volume(g) for g in collision)
        for index, geom in enumerate(spec.geoms):
            attributes = {k: v for k, v in geom.items() if k != "visual_only"}
            if geom.get("visual_only"):
                attributes.update(contype=0, conaffinity=0, mass=0, rgba=(0.3, 0.2, 0.1, 1))
            else:
                attributes.update(mass=spec.mass * _volume(geom) / total_volume, condim=4,
                                  friction=_FRICTION, rgba=spec.rgba)
            self._mjcf_root.worldbody.add("geom", name=f"{spec.name}_geom_{index}", **attributes)
        self._com_site = self._mjcf_root.worldbody.add(
            "site", name="center_of_mass", size=(0.005,), rgba=(0, 0, 0, 0), group=4)
        self._geoms = tuple(self._mjcf_root.worldbody.find_all("geom"))

    def _build_observables(self):
        return PropObservables(self)

    def after_compile(self, physics, random_state):
        """Moves the centre-of-mass site onto the compiled centre of mass."""
        del random_state
        physics.bind(self._com_site).pos = physics.bind(self.body).ipos

    @property
    def mjcf_model(self):
        return self._mjcf_root

    @property
    def spec(self) -> PropSpec:
        return self._spec

    @property
    def body(self):
        """The object's body: its attachment frame (valid once attached)."""
        return mjcf.get_attachment_frame(self._mjcf_root)

    @property
    def joint(self):
        """The free joint that `arena.add_free_entity` gave the object."""
        return mjcf.get_frame_freejoint(self._mjcf_root)

    @property
    def geoms(self):
        return self._geoms

    @property
    def center_of_mass_site(self):
        return self._com_site


class PropObservables(composer.Observables):
    """Pose of the prop; the task exposes its own copies under task-level names."""

    @composer.observable
    def position(self):
        return observable.MJCFFeature("xpos", self._entity.center_of_mass_site)

    @composer.observable
    def orientation(self):
        # The body exists only once the prop is attached, so bind it lazily.
        return observable.Generic(lambda physics: physics.bind(self._entity.body).xquat)


def _volume(geom) -> float:
    """Volume of a primitive geom (for distributing the prop's mass)."""
    size = geom["size"]
    kind = geom["type"]
    if kind == "sphere":
        return 4 / 3 * np.pi * size[0] ** 3
    if kind == "box":
        return 8 * size[0] * size[1] * size[2]
    if kind == "cylinder":
        return np.pi * size[0] ** 2 * 2 * size[1]
    if kind == "capsule":
        length = np.linalg.norm(np.subtract(geom["fromto"][3:], geom["fromto"][:3]))
        return np.pi * size[0] ** 2 * length + 4 / 3 * np.pi * size[0] ** 3
    raise ValueError(f"no volume formula for geom type {kind!r}")


def make_prop(name: str) -> Prop:
    """The prop called `name`; raises ValueError listing the valid names."""
    if name not in PROP_SPECS:
        raise ValueError(f"unknown object {name!r}; valid objects: {', '.join(OBJECT_NAMES)}")
    return Prop(PROP_SPECS[name])
