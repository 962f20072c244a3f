"""From back-projected depth pixels to the object's cloud: support plane, clusters,
voxels and normals (the back-projection itself is `camera.Camera.back_project`).

Segmentation uses geometry only (no colour, no renderer labels): the dominant plane
in the view is the table; what stands above it splits into 3D clusters; the object is
the largest cluster that rests on the plane and is no taller than a hand-held object,
with any resting fragments close to it. That rules out the hand and arm, which hover
above the table at an episode's start and rise far above any object.
"""

import dataclasses
from typing import Protocol

import numpy as np
from scipy import sparse
from scipy.sparse import csgraph
from scipy.spatial import cKDTree


@dataclasses.dataclass(frozen=True)
class SegmentationConfig:
    """Thresholds of the geometric segmenter.

    Attributes:
      plane_tolerance: RANSAC inlier distance to the plane, metres.
      min_height: pixels higher than this above the plane are foreground (metres);
        above the depth noise of the plane fit, below the objects' curvature near contact.
      ransac_iterations: plane hypotheses drawn (all scored at once).
      ransac_samples: pixels the hypotheses are scored on (a random subset).
      cluster_radius: points closer than this join one cluster (metres); a few times
        the ~5 mm pixel footprint at 0.7 m, far below the gap between hand and object.
      merge_radius: other resting clusters this close to the largest one are fragments
        of the object, metres: thin parts seen at a grazing angle break up, and fingers
        above the object cut its image into pieces ~5 cm apart.
      max_contact_height: a cluster rests on the plane if its lowest point is below this
        (a sphere's lowest visible point seen from 60 degrees up is ~0.5 radii high).
      max_object_height: clusters taller than this (metres) are not a hand-held object.
      min_points: fewer object pixels than this raise PerceptionError.
    """

    plane_tolerance: float = 0.004
    min_height: float = 0.003
    ransac_iterations: int = 64
    ransac_samples: int = 1024
    cluster_radius: float = 0.015
    merge_radius: float = 0.08
    max_contact_height: float = 0.05
    max_object_height: float = 0.3
    min_points: int = 30


class Segmenter(Protocol):
    """Anything that marks the object's pixels in a depth image (a learned model can
    plug in here). `points` are the pixels back-projected to the world (H x W x 3),
    `valid` marks pixels with a depth reading; returns an H x W bool mask."""

    def __call__(self, points: np.ndarray, valid: np.ndarray,
                 rng: np.random.Generator) -> np.ndarray: ...


def fit_plane(points: np.ndarray, rng: np.random.Generator,
              config: SegmentationConfig = SegmentationConfig()):
    """The dominant plane of `points` (N x 3) by RANSAC, refined by least squares.

    Returns (normal, offset) with normal . p + offset = 0 on the plane and the normal
    pointing to positive z (towards a camera above the table); ValueError if < 3 points.
    """
    if len(points) < 3:
        raise ValueError(f"need at least 3 points to fit a plane, got {len(points)}")
    sample = points[rng.choice(len(points), min(config.ransac_samples, len(points)), replace=False)]
    triples = sample[rng.integers(0, len(sample), size=(config.ransac_iterations, 3))]
    normals = np.cross(triples[:, 1] - triples[:, 0], triples[:, 2] - triples[:, 0])
    lengths = np.linalg.norm(normals, axis=1)
    normals = normals / np.maximum(lengths, 1e-12)[:, None]
    offsets = -np.einsum("ij,ij->i", normals, triples[:, 0])
    inliers = np.abs(sample @ normals.T + offsets) < config.plane_tolerance
    counts = np.where(lengths > 1e-9, inliers.sum(axis=0), 0)
    best = int(np.argmax(counts))
    # Least squares on the best hypothesis's inliers among the scored sample.
    support = sample[inliers[:, best]]
    centre = support.mean(axis=0)
    normal = np.linalg.svd(support - centre, full_matrices=False)[2][-1]
    if normal[2] < 0:
        normal = -normal
    return normal, -float(normal @ centre)


def cluster(points: np.ndarray, radius: float) -> np.ndarray:
    """Connected-component labels (N,) of points linked when closer than `radius`."""
    pairs = cKDTree(points).query_pairs(radius, output_type="ndarray")
    graph = sparse.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])),
                              shape=(len(points), len(points)))
    return csgraph.connected_components(graph, directed=False)[1]


@dataclasses.dataclass(frozen=True)
class GeometricSegmenter:
    """Table plane by RANSAC, clusters above it, the object by geometry (see module doc)."""

    config: SegmentationConfig = SegmentationConfig()

    def __call__(self, points, valid, rng):
        config = self.config
        mask = np.zeros(valid.shape, dtype=bool)
        if valid.sum() < 3:
            return mask
        normal, offset = fit_plane(points[valid], rng, config)
        height = points @ normal + offset
        foreground = valid & (height > config.min_height)
        rows, cols = np.nonzero(foreground)
        if len(rows) == 0:
            return mask
        labels = cluster(points[rows, cols], config.cluster_radius)
        pixel_height = height[rows, cols]
        count = np.bincount(labels)
        lowest = np.full(len(count), np.inf)
        highest = np.full(len(count), -np.inf)
        np.minimum.at(lowest, labels, pixel_height)
        np.maximum.at(highest, labels, pixel_height)
        candidates = (lowest < config.max_contact_height) & (highest < config.max_object_height)
        if not candidates.any():
            return mask
        best = int(np.argmax(np.where(candidates, count, -1)))
        keep = labels == best
        others = candidates[labels] & ~keep
        if others.any():
            distance = cKDTree(points[rows[keep], cols[keep]]).query(
                points[rows[others], cols[others]], distance_upper_bound=config.merge_radius)[0]
            near = np.unique(labels[others][distance < config.merge_radius])
            keep |= np.isin(labels, near)
        mask[rows[keep], cols[keep]] = True
        return mask


def voxel_means(points: np.ndarray, voxel: float, values: np.ndarray) -> np.ndarray:
    """Means of `values` (N x K) over the points (N x 3) in each occupied cube of side
    `voxel`, one row per cube in a fixed (lexicographic) order."""
    if voxel <= 0:
        raise ValueError(f"voxel size must be positive, got {voxel!r}")
    keys = np.floor(points / voxel).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    sums = np.zeros((len(counts), values.shape[1]))
    np.add.at(sums, inverse.reshape(-1), values)
    return sums / counts[:, None]


def voxel_down_sample(points: np.ndarray, voxel: float) -> np.ndarray:
    """One point per occupied cube of side `voxel`: the mean of the points in it."""
    return voxel_means(points, voxel, points)


def estimate_normals(points: np.ndarray, viewpoints: np.ndarray, neighbours: int = 10) -> np.ndarray:
    """Unit surface normals (N x 3) by PCA of each point's nearest neighbours, each
    flipped to face the viewpoint (N x 3) it was seen from (the camera's origin)."""
    k = min(neighbours, len(points))
    _, index = cKDTree(points).query(points, k=k)
    local = points[index.reshape(len(points), k)]
    local = local - local.mean(axis=1, keepdims=True)
    covariance = np.einsum("nki,nkj->nij", local, local)
    normals = np.linalg.eigh(covariance)[1][:, :, 0]  # smallest eigenvalue's eigenvector
    flip = np.einsum("ij,ij->i", normals, viewpoints - points) < 0
    normals[flip] *= -1
    return normals
