"""A debugging picture of a Percept: the object mask and the grasp frames as axes."""

import numpy as np
from PIL import Image, ImageDraw

from tdrl_suite.perception import affordance as affordance_lib

AXIS_LENGTH = 0.04  # metres
AXIS_COLOURS = ((230, 30, 30), (30, 200, 30), (40, 90, 255))  # closing x, fingers y, approach z
MASK_COLOUR = np.array([255, 0, 255])


def draw(percept, rgb, mask_alpha: float = 0.45) -> np.ndarray:
    """`rgb` (h x w x 3 uint8, from the percept's first camera, any size) with the mask
    tinted and each affordance's frame drawn (x red, y green, z blue; best thickest).

    Returns an h x w x 3 uint8 array (save with `PIL.Image.fromarray(...).save(path)`).
    """
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"rgb must be an h x w x 3 image, got shape {rgb.shape}")
    if not 0 <= mask_alpha <= 1:
        raise ValueError(f"mask_alpha must be in [0, 1], got {mask_alpha!r}")
    height, width = rgb.shape[:2]
    mask = percept.mask
    # Nearest-neighbour resize of the mask to the picture's size.
    rows = (np.arange(height) * mask.shape[0] // height)
    cols = (np.arange(width) * mask.shape[1] // width)
    big_mask = mask[rows[:, None], cols[None, :]]
    image = rgb.astype(float)
    image[big_mask] = (1 - mask_alpha) * image[big_mask] + mask_alpha * MASK_COLOUR
    picture = Image.fromarray(image.clip(0, 255).astype(np.uint8))
    pen = ImageDraw.Draw(picture)

    camera = percept.camera
    scale = np.array([width / camera.width, height / camera.height])
    rotations = affordance_lib.matrix_from_affordance(percept.affordances)
    for rank in reversed(range(len(percept.affordances))):  # the best drawn last, on top
        centre = percept.affordances[rank, :3]
        ends = centre + AXIS_LENGTH * rotations[rank].T
        pixels, depth = camera.project(np.vstack([centre, ends]))
        if np.any(depth <= 0):
            continue
        pixels = (pixels + 0.5) * scale - 0.5
        line_width = 3 if rank == 0 else 1
        for axis in range(3):
            pen.line([tuple(pixels[0]), tuple(pixels[axis + 1])], fill=AXIS_COLOURS[axis],
                     width=line_width)
    return np.asarray(picture)
