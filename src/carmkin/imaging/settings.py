"""``imaging`` and ``robot.patient``: the typed settings of the X-ray system and of the patient's placement,
read once from the composed params (values live in ``conf/imaging/`` only; docs/imaging.md says where each
comes from)."""

from __future__ import annotations

from dataclasses import dataclass

from carmkin.errors import ConfigError
from carmkin.settings import Params

RENDERERS = ("trilinear", "siddon")
POSITIONS = ("supine", "prone")
HEAD_AXES = ("+z", "-z")
#: ``robot.patient`` values that are not a path.
PATIENT_NONE, PATIENT_EXAMPLE = "none", "example"


@dataclass(frozen=True)
class DetectorSettings:
    """The beam along the end-effector's x axis: the focal spot at ``source_x_m``, the detector's entrance
    plane at ``detector_x_m`` (m, end-effector frame), a square detector of ``detector_mm`` with ``pixels``
    per side."""

    source_x_m: float
    detector_x_m: float
    detector_mm: float
    pixels: int

    @property
    def sid_mm(self) -> float:
        """Source-to-image distance (mm)."""
        return (self.source_x_m - self.detector_x_m) * 1000.0

    @property
    def pixel_mm(self) -> float:
        return self.detector_mm / self.pixels

    def with_pixels(self, pixels: int) -> DetectorSettings:
        return DetectorSettings(self.source_x_m, self.detector_x_m, self.detector_mm, pixels)


@dataclass(frozen=True)
class DrrSettings:
    """How DiffDRR renders: ``renderer``, the resampled CT spacing ``voxel_mm``, the trilinear sample spacing
    in voxels, the images per batch, and the attenuation of water (1/mm) that turns HU into attenuation."""

    renderer: str
    voxel_mm: float
    step_voxels: float
    batch: int
    mu_water_per_mm: float


@dataclass(frozen=True)
class PlacementSettings:
    """The patient on the table top: ``position`` (supine or prone), ``head`` (the table-top axis towards the
    head), the body's lowest point ``lift_m`` above the top, its centre across the table ``lateral_m``, the
    CT's centre along it ``longitudinal_m``; the outline (``body_hu``, grid ``surface_mm``) and its convex
    ``slabs``."""

    position: str
    head: str
    lift_m: float
    lateral_m: float
    longitudinal_m: float
    body_hu: float
    surface_mm: float
    slabs: int


@dataclass(frozen=True)
class ImagingSettings:
    detector: DetectorSettings
    drr: DrrSettings
    placement: PlacementSettings
    max_ct_mib: float


def _choice(params: Params, key: str, choices: tuple[str, ...]) -> str:
    value = params.get(key)
    if value not in choices:
        raise ConfigError(key, value, f"one of {list(choices)}")
    return str(value)


def _real(params: Params, key: str) -> float:
    value = params.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value:
        raise ConfigError(key, value, "a number")
    return float(value)


def imaging(params: Params) -> ImagingSettings:
    """The ``imaging`` section, checked: the source in front of the isocentre, the detector behind it."""
    source, detector = _real(params, "imaging.source_x_m"), _real(params, "imaging.detector_x_m")
    if not source > 0:
        raise ConfigError("imaging.source_x_m", source, "a number > 0 (the source is at +x of the isocentre)")
    if not detector < 0:
        raise ConfigError("imaging.detector_x_m", detector, "a number < 0 (the detector is at -x)")
    return ImagingSettings(
        DetectorSettings(
            source, detector, params.number("imaging.detector_mm"), params.integer("imaging.pixels", 2)
        ),
        DrrSettings(
            _choice(params, "imaging.drr.renderer", RENDERERS),
            params.number("imaging.drr.voxel_mm"),
            params.number("imaging.drr.step_voxels"),
            params.integer("imaging.drr.batch"),
            params.number("imaging.mu_water_per_mm"),
        ),
        PlacementSettings(
            _choice(params, "imaging.patient.position", POSITIONS),
            _choice(params, "imaging.patient.head", HEAD_AXES),
            params.number("imaging.patient.lift_m", allow_zero=True),
            _real(params, "imaging.patient.lateral_m"),
            _real(params, "imaging.patient.longitudinal_m"),
            _real(params, "imaging.patient.body_hu"),
            params.number("imaging.patient.surface_mm"),
            params.integer("imaging.patient.slabs"),
        ),
        params.number("imaging.max_ct_mib"),
    )


def patient_source(params: Params) -> str:
    """``robot.patient``: none, example or a path (checked where it is loaded)."""
    return params.text("robot.patient").strip()
