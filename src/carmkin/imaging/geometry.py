"""The X-ray geometry of a configuration, from the robot's forward kinematics alone.

The beam is the C-arm end-effector's x axis: the focal spot at ``(source_x, 0, 0)`` and the detector's
entrance plane at ``x = detector_x`` (< 0) of the end-effector frame, SID = source_x - detector_x. The
detector's columns run along the end-effector's +y and its rows along -z (its +z is the image's up), pixel
centres at integer (column, row) = (0, 0) ... (n - 1, n - 1), the centre pixel on the beam axis. A point at
end-effector coordinates (x, y, z) (mm) lands at

    column = c0 + f y / (s - x),   row = c0 - f z / (s - x),   c0 = (n - 1) / 2,   f = SID / pixel,

which is the 3x4 matrix :attr:`View.projection` after the CT world -> end-effector transform.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from carmkin.imaging.settings import DetectorSettings
from carmkin.kinematics.robot import CarmTable


@dataclass
class View:
    """One image's geometry. In CT world mm: ``source``, ``detector`` (the centre of the detector plane),
    ``columns`` and ``rows`` (unit vectors along increasing column and row index), ``projection`` (3, 4) world
    mm -> homogeneous pixel (column, row, 1). In the table-top frame (m): ``source_table``,
    ``detector_table``."""

    source: np.ndarray
    detector: np.ndarray
    columns: np.ndarray
    rows: np.ndarray
    projection: np.ndarray
    source_table: np.ndarray
    detector_table: np.ndarray
    detector_settings: DetectorSettings

    def project(self, world_mm: np.ndarray) -> np.ndarray:
        """(n, 3) CT world mm -> (n, 2) pixel (column, row)."""
        points = np.hstack([np.asarray(world_mm, dtype=float), np.ones((len(world_mm), 1))])
        image = points @ self.projection.T
        return image[:, :2] / image[:, 2:3]

    def pixel_centres(self) -> np.ndarray:
        """(n * n, 3) world mm of every pixel centre, row by row (row-major, as the image's array)."""
        settings = self.detector_settings
        n, pixel = settings.pixels, settings.pixel_mm
        offsets = (np.arange(n) - (n - 1) / 2.0) * pixel
        rows, columns = np.meshgrid(offsets, offsets, indexing="ij")
        return self.detector + columns.reshape(-1, 1) * self.columns + rows.reshape(-1, 1) * self.rows

    @property
    def magnification(self) -> float:
        """SID over the source's distance to the isocentre."""
        settings = self.detector_settings
        return settings.sid_mm / (settings.source_x_m * 1000.0)

    def as_dict(self) -> dict:
        """The geometry file's entry for this image (JSON-ready)."""
        settings = self.detector_settings
        return {
            "projection": self.projection.tolist(),
            "projection_frame": "CT world mm (the affine's frame, RAS+) -> pixel (column, row, 1); pixel "
            "centres "
            "at integers, (0, 0) the first row's first column",
            "source_table_m": self.source_table.tolist(),
            "detector_centre_table_m": self.detector_table.tolist(),
            "source_ct_mm": self.source.tolist(),
            "detector_centre_ct_mm": self.detector.tolist(),
            "sid_mm": settings.sid_mm,
            "pixel_spacing_mm": [settings.pixel_mm, settings.pixel_mm],
            "pixels": [settings.pixels, settings.pixels],
            "magnification_at_isocentre": self.magnification,
        }


def ee_in_table(robot: CarmTable, q: np.ndarray) -> np.ndarray:
    """(4, 4) the C-arm end-effector's placement in the table-top frame (m) at configuration q (SI)."""
    return robot.relative_placement(np.asarray(q, dtype=float)).homogeneous


def view(robot: CarmTable, q: np.ndarray, ct_from_table: np.ndarray, settings: DetectorSettings) -> View:
    """The geometry of the image configuration q (SI) takes of a CT placed by ``ct_from_table`` ((4, 4), table
    m -> CT world mm)."""
    return view_of(ee_in_table(robot, q), ct_from_table, settings)


def view_of(ee: np.ndarray, ct_from_table: np.ndarray, settings: DetectorSettings) -> View:
    """The geometry of the image taken with the end-effector at ``ee`` ((4, 4) in the table-top frame, m)."""
    ct_from_ee = ct_from_table @ ee  # end-effector m -> CT mm (a rotation times 1000, and a shift)
    rotation = ct_from_ee[:3, :3] / 1000.0
    origin = ct_from_ee[:3, 3]
    s_mm, d_mm = settings.source_x_m * 1000.0, settings.detector_x_m * 1000.0
    n, f = settings.pixels, settings.sid_mm / settings.pixel_mm
    c0 = (n - 1) / 2.0
    intrinsic = np.array([[-c0, f, 0.0, c0 * s_mm], [-c0, 0.0, -f, c0 * s_mm], [-1.0, 0.0, 0.0, s_mm]])
    extrinsic = np.eye(4)
    extrinsic[:3, :3] = rotation.T
    extrinsic[:3, 3] = -rotation.T @ origin
    projection = intrinsic @ extrinsic
    return View(
        source=origin + rotation[:, 0] * s_mm,
        detector=origin + rotation[:, 0] * d_mm,
        columns=rotation[:, 1].copy(),
        rows=-rotation[:, 2],
        projection=projection / np.linalg.norm(projection[2, :3]),
        source_table=(ee @ [settings.source_x_m, 0.0, 0.0, 1.0])[:3],
        detector_table=(ee @ [settings.detector_x_m, 0.0, 0.0, 1.0])[:3],
        detector_settings=settings,
    )


def project_points(ee: np.ndarray, points_m: np.ndarray, settings: DetectorSettings) -> np.ndarray:
    """(N, K, 2) pixels (column, row) of (N, K, 3) table-top points (m) in the images taken with the
    end-effector at ``ee`` ((N, 4, 4), table-top frame): the formula of the module, vectorised (the same as
    :attr:`View.projection`). A point at or behind the source's plane gets NaN."""
    rotation, origin = ee[:, :3, :3], ee[:, :3, 3]
    local = np.einsum("nji,nkj->nki", rotation, points_m - origin[:, None]) * 1000.0  # end-effector mm
    depth = settings.source_x_m * 1000.0 - local[..., 0]
    f, c0 = settings.sid_mm / settings.pixel_mm, (settings.pixels - 1) / 2.0
    with np.errstate(divide="ignore", invalid="ignore"):
        pixels = np.stack([c0 + f * local[..., 1] / depth, c0 - f * local[..., 2] / depth], axis=-1)
    return np.where((depth > 0)[..., None], pixels, np.nan)


def placements(translation: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """(N, 4, 4) homogeneous placements of (N, 3) translations and (N, 3, 3) rotations."""
    out = np.tile(np.eye(4), (len(translation), 1, 1))
    out[:, :3, :3], out[:, :3, 3] = rotation, translation
    return out
