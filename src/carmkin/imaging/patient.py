"""The patient on the table top: the CT placed in the table-top frame (it moves with the table joints), its
body outline (a threshold in HU, marching cubes) and the convex pieces the collision check keeps the C-arm
off.

Frames. The table-top frame (``Table_EndEffector``) has x up from the top's surface (the top is the box x in
[-0.075, 0] m), y across and z along the table. The CT's world frame is RAS+ (mm). Supine, the patient's
anterior is +x and superior is ``head`` (+z or -z); prone, anterior is -x. :attr:`Patient.table_from_ct` maps
CT world mm to table-top metres.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from carmkin.errors import InputDataError
from carmkin.imaging.settings import PlacementSettings
from carmkin.imaging.volume import CtVolume
from carmkin.kinematics.collision import TableObstacle

#: The table top's surface in the table-top frame (x, m): the top box spans x in [-0.075, 0].
TABLE_SURFACE_X = 0.0


def ras_to_table(placement: PlacementSettings) -> np.ndarray:
    """(3, 3) rotation taking RAS directions to table-top directions for the placement's position and head."""
    up = np.array([1.0, 0.0, 0.0]) * (1.0 if placement.position == "supine" else -1.0)
    head = np.array([0.0, 0.0, 1.0]) * (1.0 if placement.head == "+z" else -1.0)
    return np.column_stack([np.cross(up, head), up, head])  # R = A x S in a right-handed RAS


def body_mask(volume: CtVolume, body_hu: float) -> np.ndarray:
    """The body: voxels above ``body_hu``, holes filled slice by slice across the axis nearest the patient's
    long axis (the lungs), the largest connected part kept (not the scanner's couch or loose voxels)."""
    from scipy import ndimage

    mask = volume.hu > body_hu
    axis = int(np.argmax(np.abs(volume.affine[2, :3]) / volume.spacing_mm))  # the index axis nearest superior
    mask = np.moveaxis(mask, axis, 0)
    mask = np.stack([ndimage.binary_fill_holes(s) for s in mask])
    mask = np.moveaxis(mask, 0, axis)
    parts, count = ndimage.label(mask)
    if count == 0:
        raise InputDataError(
            volume.source, f"no voxel above imaging.patient.body_hu = {body_hu:g} HU: is it a CT in HU?"
        )
    sizes = ndimage.sum_labels(mask, parts, index=np.arange(1, count + 1))
    return parts == (1 + int(np.argmax(sizes)))


@dataclass
class Outline:
    """The body's surface: ``vertices`` (n, 3) in the table-top frame (m) and triangle ``faces`` (m, 3)."""

    vertices: np.ndarray
    faces: np.ndarray


class Patient:
    """A CT placed on the table top, its outline and collision pieces. ``volume``: the CT as read; the outline
    is computed on a copy resampled to ``placement.surface_mm``."""

    def __init__(self, volume: CtVolume, placement: PlacementSettings):
        from skimage.measure import marching_cubes

        self.volume, self.placement = volume, placement
        self.grid = volume.resampled(placement.surface_mm)
        self.grid_mask = body_mask(self.grid, placement.body_hu)
        mask = np.pad(self.grid_mask, 1)
        vertices, faces, _, _ = marching_cubes(mask.astype(np.float32), 0.5)
        world = self.grid.to_world(vertices - 1.0)  # the pad
        self.rotation = ras_to_table(placement)
        local = world @ self.rotation.T / 1000.0
        centre = self.grid.centre_mm @ self.rotation.T / 1000.0
        offset = np.array(
            [
                TABLE_SURFACE_X + placement.lift_m - local[:, 0].min(),
                placement.lateral_m - (local[:, 1].min() + local[:, 1].max()) / 2.0,
                placement.longitudinal_m - centre[2],
            ]
        )
        self.table_from_ct = np.eye(4)
        self.table_from_ct[:3, :3] = self.rotation / 1000.0
        self.table_from_ct[:3, 3] = offset
        self.outline = Outline(local + offset, faces.astype(np.int64))

    @cached_property
    def body_volume(self) -> CtVolume:
        """The CT as the C-arm sees it: air (-1000 HU) outside the body outline grown by one grid step (the CT
        scanner's couch and the air around are not on the operating table), on the CT's own grid."""
        from scipy import ndimage

        grown = ndimage.binary_dilation(self.grid_mask, iterations=1)
        volume, grid = self.volume, self.grid
        index = [np.arange(n) for n in volume.shape]
        # the grid is the CT resampled along its own axes: index i of the CT is (i + 0.5) / scale - 0.5 there
        scale = np.array(volume.shape) / np.array(grid.shape)
        nearest = [
            np.clip(np.rint((i + 0.5) / s - 0.5).astype(int), 0, n - 1)
            for i, s, n in zip(index, scale, grid.shape)
        ]
        inside = grown[np.ix_(*nearest)]
        hu = np.where(inside, volume.hu, np.float32(-1000.0)).astype(np.float32)
        return CtVolume(hu, volume.affine, volume.source, volume.labels, volume.structures)

    @property
    def ct_from_table(self) -> np.ndarray:
        """(4, 4) table-top metres to CT world mm."""
        return np.linalg.inv(self.table_from_ct)

    def to_table(self, world_mm: np.ndarray) -> np.ndarray:
        """(n, 3) CT world mm to table-top m."""
        return np.asarray(world_mm, dtype=float) @ self.table_from_ct[:3, :3].T + self.table_from_ct[:3, 3]

    def to_ct(self, table_m: np.ndarray) -> np.ndarray:
        """(n, 3) table-top m to CT world mm."""
        inverse = self.ct_from_table
        return np.asarray(table_m, dtype=float) @ inverse[:3, :3].T + inverse[:3, 3]

    @cached_property
    def slabs(self) -> list[np.ndarray]:
        """The outline's vertices cut into ``placement.slabs`` pieces along the table (z), each reaching half
        a grid step into its neighbours so that their hulls overlap: (k, 3) arrays, table-top m."""
        z = self.outline.vertices[:, 2]
        edges = np.linspace(z.min(), z.max(), self.placement.slabs + 1)
        margin = self.placement.surface_mm / 1000.0
        pieces = []
        for lo, hi in zip(edges[:-1], edges[1:]):
            inside = (z >= lo - margin) & (z <= hi + margin)
            if inside.sum() >= 4:
                pieces.append(self.outline.vertices[inside])
        return pieces

    @cached_property
    def obstacle(self) -> TableObstacle:
        """The collision pieces: the convex hull of each slab (coal), solid, in the table-top frame. A hull
        covers its slab's concavities (between the arms and the chest): conservative there."""
        import coal

        shapes = []
        for points in self.slabs:
            vector = coal.StdVec_Vec3s()
            for p in points:
                vector.append(np.asarray(p, dtype=float))
            shapes.append(coal.Convex.convexHull(vector, False, ""))
        return TableObstacle("body", tuple(shapes))

    def structure_centroid(self, name: str) -> np.ndarray:
        """World mm centroid of a labelled structure (the example's ``structures.csv`` names)."""
        volume = self.volume
        if volume.labels is None or volume.structures is None:
            raise InputDataError(volume.source, "has no label map: a target must be a point (x, y, z in mm)")
        if name not in volume.structures:
            raise InputDataError(
                volume.source, f"no structure {name!r}; the label map names {sorted(volume.structures)}"
            )
        index = np.argwhere(volume.labels == volume.structures[name])
        if not len(index):
            raise InputDataError(volume.source, f"structure {name!r} has no voxel in the label map")
        return volume.to_world(index.mean(axis=0)[None])[0]
