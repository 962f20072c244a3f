"""The ADROIT hand on its 6-DoF arm mount, as a composer entity.

Built from the DAPG relocate model that gymnasium-robotics ships. `mjcf.from_path`
cannot read that file (it nests `<include>` inside `<body>`), so the scene is
flattened with `mujoco.MjSpec`, stripped of everything but the hand, and parsed from
the resulting XML.

Changes to the DAPG hand, and why:
- `ARTy` (the vertical mount slide) has range [-0.2, 0.2] instead of [0, 0.2]: with
  DAPG's range the palm cannot descend below ~0.12 m and the fingers never reach an
  object on the table (table top z = 0).
- Materials lose their reflectance (reflections make the renderer draw the scene twice;
  the cost: bench/README.md, 'Figures formerly in code comments').
- Sensors are removed (no observable uses them; they cost time every step).
- `option`, `size` and `visual` settings move to the arena, which owns the scene.
Actuator gains are DAPG's: arm gain 500 / bias -200 (so an arm joint settles at
2.5x its control and sags under gravity), wrist kp 10, fingers kp 1.
"""

import functools

import mujoco
import numpy as np
from dm_control import composer, mjcf
from dm_control.composer.observation import observable

from tdrl_suite.tasks import assets, joints

_KEPT_MATERIALS = ("MatColl", "MatViz")
GRASP_SITE = "S_grasp"
FINGERTIP_SITES = ("S_fftip", "S_mftip", "S_rftip", "S_lftip", "S_thtip")


@functools.lru_cache(maxsize=1)
def _hand_xml() -> str:
    """The DAPG hand alone, as flattened MJCF (cached: the same for every build)."""
    spec = mujoco.MjSpec.from_file(str(assets.relocate_xml()))
    for body_name in ("table", "vive_tracker", "Object"):
        spec.delete(spec.body(body_name))
    spec.delete(spec.geom("ground"))
    spec.delete(spec.site("target"))
    for element in [*spec.cameras, *spec.lights, *spec.sensors]:
        spec.delete(element)
    for material in list(spec.materials):
        if material.name not in _KEPT_MATERIALS:
            spec.delete(material)
    for texture in list(spec.textures):
        spec.delete(texture)
    for material in spec.materials:
        # Reflective materials make the renderer draw the scene twice (slower RGB and
        # depth on Mesa llvmpipe: bench/README.md, 'Figures formerly in code comments').
        material.reflectance = 0.0
    spec.joint("ARTy").range = joints.ARTY_RANGE
    spec.actuator("A_ARTy").ctrlrange = joints.ARTY_RANGE
    return spec.to_xml()


class AdroitHand(composer.Entity):
    """ADROIT: 6-DoF mount, 2-DoF wrist, 22 finger joints, 30 position actuators."""

    def _build(self, name="adroit"):
        model = mjcf.from_xml_string(
            _hand_xml(), model_dir=str(assets.adroit_dir()), escape_separators=True)
        model.model = name
        # The arena owns global settings; drop the hand's copies so they cannot clash.
        for element in (model.option, model.size, model.visual, model.compiler):
            for attribute in list(element.get_attributes()):
                if attribute not in ("angle",):
                    element.set_attributes(**{attribute: None})
        for child in list(model.visual.all_children()):
            child.remove()
        self._mjcf_root = model
        self._joints = tuple(model.find("joint", n) for n in joints.ACTUATED_JOINTS)
        self._finger_joints = self._joints[len(joints.ARM_JOINTS) + len(joints.WRIST_JOINTS):]
        actuators = {a.joint.name: a for a in model.find_all("actuator")}
        self._actuators = tuple(actuators[n] for n in joints.ACTUATED_JOINTS)
        self._grasp_site = model.find("site", GRASP_SITE)
        self._fingertip_sites = tuple(model.find("site", n) for n in FINGERTIP_SITES)
        self._name_anonymous_elements()

    def _name_anonymous_elements(self):
        """Gives every geom, pair and tendon a name (tests require named elements)."""
        for kind in ("geom", "site", "body", "tendon"):
            for index, element in enumerate(self._mjcf_root.find_all(kind)):
                if not element.name:
                    element.name = f"{kind}_{index}"
        for index, pair in enumerate(self._mjcf_root.contact.pair):
            if not pair.name:
                pair.name = f"pair_{index}"

    def _build_observables(self):
        return AdroitHandObservables(self)

    @property
    def mjcf_model(self):
        return self._mjcf_root

    @property
    def joints(self):
        """The 30 actuated joints in `joints.ACTUATED_JOINTS` order."""
        return self._joints

    @property
    def finger_joints(self):
        """The 22 finger joints in `joints.FINGER_JOINTS` order."""
        return self._finger_joints

    @property
    def actuators(self):
        """The 30 actuators, in the same order as `joints`."""
        return self._actuators

    @property
    def grasp_site(self):
        """The site between the fingers that DAPG uses as the palm position."""
        return self._grasp_site

    @property
    def fingertip_sites(self):
        return self._fingertip_sites


class AdroitHandObservables(composer.Observables):
    """Proprioception of the hand; disabled by default (the task exposes its own)."""

    @composer.observable
    def joint_positions(self):
        return observable.MJCFFeature("qpos", self._entity.joints)

    @composer.observable
    def joint_velocities(self):
        return observable.MJCFFeature("qvel", self._entity.joints)

    @composer.observable
    def palm_position(self):
        return observable.MJCFFeature("xpos", self._entity.grasp_site)

    @composer.observable
    def fingertip_positions(self):
        return observable.MJCFFeature("xpos", self._entity.fingertip_sites)


def arm_hold_control(physics, hand, arm_targets):
    """Mount controls (6,) that hold the arm joints at `arm_targets` against gravity.

    The mount's actuators are affine (force = 500 u - 200 q), so a joint settles at
    2.5 u and sags under gravity; at rest the actuator force equals the bias force,
    hence u = (200 q + qfrc_bias) / 500. Returns raw ctrl values, not actions.
    """
    arm = hand.joints[:len(joints.ARM_JOINTS)]
    bias = physics.data.qfrc_bias[physics.bind(arm).dofadr]
    actuators = physics.bind(hand.actuators[:len(arm)])
    gain, bias_gain = actuators.gainprm[:, 0], -actuators.biasprm[:, 1]
    return (bias_gain * np.asarray(arm_targets) + bias) / gain
