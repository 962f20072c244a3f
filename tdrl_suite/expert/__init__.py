"""The privileged scripted expert: hand placement, scripted demonstrations, grasp synthesis.

It reads ground truth from the physics (no perception): ``placement`` puts the hand at a
grasp, ``demos`` drives whole Relocate episodes with it, and ``grasps`` synthesises the
natural-grasp library that the pose transformer learns from.
"""
