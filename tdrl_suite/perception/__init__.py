"""Camera perception: depth image → object point cloud → 6-DoF grasp affordances.

    percept = tdrl_suite.perception.perceive(env.physics)            # default camera
    percept = tdrl_suite.perception.perceive(env.physics, ("perception", "side"))
    image = tdrl_suite.perception.draw(percept, rgb)                 # for a PNG
"""

from tdrl_suite.perception.drawing import draw
from tdrl_suite.perception.pipeline import PERCEPTION_CAMERA, Percept, PerceptionError, perceive

__all__ = ["PERCEPTION_CAMERA", "Percept", "PerceptionError", "draw", "perceive"]
