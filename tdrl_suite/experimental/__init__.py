"""Code not yet checked against real data.

``contactpose`` reads ContactPose grasps and retargets them to ADROIT; it follows the
dataset's public code, but no real ContactPose file could be downloaded here, so it has
only been tested on synthetic grasps.
"""
