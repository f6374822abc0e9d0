"""The patient's CT: a NIfTI file, a DICOM series folder or DiffDRR's example chest CT, read with the
orientation its header states: Hounsfield units on a voxel grid and the affine from voxel indices (voxel
centres) to world millimetres in RAS+ (x towards the patient's right, y anterior, z superior; NIfTI's frame;
DICOM's LPS coordinates are turned into it).

Every refusal is an :class:`carmkin.errors.InputDataError` that names the file and says what is allowed,
raised before the voxels are read.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from carmkin.errors import InputDataError

NIFTI_SUFFIXES = (".nii", ".nii.gz")
#: DICOM's patient coordinates (LPS) to RAS.
LPS_TO_RAS = np.diag([-1.0, -1.0, 1.0, 1.0])
MIB = 2**20


@dataclass
class CtVolume:
    """A CT on its voxel grid: ``hu`` (I, J, K) float32 Hounsfield units, ``affine`` (4, 4) voxel index to
    world mm (RAS+), an optional label map on the same grid with ``structures`` (name -> label), and where it
    came from."""

    hu: np.ndarray
    affine: np.ndarray
    source: str
    labels: np.ndarray | None = None
    structures: dict[str, int] | None = None

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(int(n) for n in self.hu.shape)  # type: ignore[return-value]

    @property
    def spacing_mm(self) -> np.ndarray:
        """(3,) voxel size along each index axis (mm)."""
        return np.linalg.norm(self.affine[:3, :3], axis=0)

    def to_world(self, index: np.ndarray) -> np.ndarray:
        """(n, 3) voxel indices (fractional allowed) to world mm."""
        return np.asarray(index, dtype=float) @ self.affine[:3, :3].T + self.affine[:3, 3]

    def to_index(self, world: np.ndarray) -> np.ndarray:
        """(n, 3) world mm to fractional voxel indices."""
        inverse = np.linalg.inv(self.affine)
        return np.asarray(world, dtype=float) @ inverse[:3, :3].T + inverse[:3, 3]

    @property
    def centre_mm(self) -> np.ndarray:
        """The world position of the grid's centre."""
        return self.to_world((np.array(self.shape, dtype=float)[None] - 1.0) / 2.0)[0]

    def resampled(self, spacing_mm: float) -> CtVolume:
        """The volume on a grid no finer than ``spacing_mm`` along any axis (trilinear; coarser axes keep
        their spacing), covering the same extent; labels by nearest neighbour."""
        from scipy.ndimage import zoom

        factor = np.minimum(self.spacing_mm / spacing_mm, 1.0)
        shape = np.maximum(np.round(np.array(self.shape) * factor).astype(int), 1)
        if np.all(shape == self.shape):
            return self
        scale = np.array(self.shape) / shape  # old voxels per new voxel, per axis
        hu = zoom(
            self.hu,
            shape / np.array(self.shape),
            order=1,
            grid_mode=True,
            mode="grid-constant",
            cval=float(self.hu.min()),
        ).astype(np.float32)
        labels = None
        if self.labels is not None:
            labels = zoom(self.labels, shape / np.array(self.shape), order=0, grid_mode=True, mode="nearest")
        step = np.eye(4)
        step[:3, :3] = np.diag(scale)
        step[:3, 3] = (scale - 1.0) / 2.0  # new voxel centre 0 sits at old index (scale - 1) / 2
        return CtVolume(hu, self.affine @ step, self.source, labels, self.structures)

    def cropped(self, lower: np.ndarray, upper: np.ndarray) -> CtVolume:
        """The sub-volume of index ranges [lower, upper) per axis, with its affine."""
        lower, upper = np.asarray(lower, dtype=int), np.asarray(upper, dtype=int)
        box = tuple(slice(a, b) for a, b in zip(lower, upper))
        shift = np.eye(4)
        shift[:3, 3] = lower
        labels = None if self.labels is None else self.labels[box]
        return CtVolume(self.hu[box], self.affine @ shift, self.source, labels, self.structures)


def example_files() -> tuple[Path, Path, Path]:
    """DiffDRR's example chest CT, its label map and structures table, from the installed package (found
    without importing it)."""
    spec = importlib.util.find_spec("diffdrr")
    if spec is None or not spec.submodule_search_locations:
        raise InputDataError(
            "robot.patient = example",
            "DiffDRR is not installed: `make setup` installs it (requirements-nodeps.lock)",
        )
    data = Path(list(spec.submodule_search_locations)[0]) / "data"
    return data / "cxr.nii.gz", data / "mask.nii.gz", data / "structures.csv"


def _check_size(source: str, shape: tuple[int, ...], max_mib: float) -> None:
    size = float(np.prod(shape)) * 4 / MIB
    if size > max_mib:
        dims = " x ".join(str(n) for n in shape)
        raise InputDataError(
            source,
            f"the CT is {dims} voxels, {size:,.0f} MiB as float32; the limit is imaging.max_ct_mib = "
            f"{max_mib:,.0f} MiB (crop or resample it first)",
        )


def _check_affine(source: str, affine: np.ndarray) -> np.ndarray:
    if affine.shape != (4, 4) or not np.all(np.isfinite(affine)) or abs(np.linalg.det(affine[:3, :3])) < 1e-9:
        raise InputDataError(source, f"the affine is not an invertible 4x4 matrix: {affine.tolist()}")
    return affine


def _nifti(path: Path, max_mib: float, what: str = "CT") -> tuple[np.ndarray, np.ndarray]:
    import nibabel as nib

    source = str(path)
    try:
        image = nib.load(source)
    except Exception as exc:  # nibabel raises several types for a file that is not NIfTI
        raise InputDataError(source, f"not a readable NIfTI {what} ({type(exc).__name__}: {exc})") from None
    if not isinstance(image, (nib.Nifti1Image, nib.Nifti2Image)):
        raise InputDataError(source, f"not a NIfTI volume ({type(image).__name__}); expected .nii or .nii.gz")
    header = image.header
    if header.get_sform(coded=True)[1] == 0 and header.get_qform(coded=True)[1] == 0:
        raise InputDataError(
            source,
            "states no orientation (sform_code and qform_code are 0): without an affine the patient's axes "
            "are "
            "unknown; set the qform or sform",
        )
    shape = tuple(int(n) for n in image.shape)
    if len(shape) == 4 and shape[3] == 1:
        shape = shape[:3]
    if len(shape) != 3 or min(shape) < 2:
        raise InputDataError(source, f"not a 3D volume (shape {image.shape}); expected I x J x K voxels")
    _check_size(source, shape, max_mib)
    data = np.asarray(image.dataobj, dtype=np.float32).reshape(shape)
    if not np.all(np.isfinite(data)):
        raise InputDataError(source, "has non-finite voxel values (NaN or infinity)")
    return data, _check_affine(source, np.asarray(image.affine, dtype=float))


def _dicom_series(folder: Path, max_mib: float) -> tuple[np.ndarray, np.ndarray]:
    """One DICOM series (every file of the folder, one series): slices ordered along their normal, HU through
    the rescale slope and intercept, the affine from ImagePositionPatient, ImageOrientationPatient and
    PixelSpacing (LPS, turned to RAS)."""
    import pydicom

    source = str(folder)
    files = sorted(p for p in folder.iterdir() if p.is_file())
    headers = []
    for path in files:
        try:
            headers.append((path, pydicom.dcmread(path, stop_before_pixels=True)))
        except Exception:  # not DICOM: skipped, as DICOM readers do
            continue
    if not headers:
        raise InputDataError(source, "a folder without DICOM files; expected one CT series (or a NIfTI file)")
    series = {str(getattr(h, "SeriesInstanceUID", "")) for _, h in headers}
    if len(series) > 1:
        raise InputDataError(source, f"holds {len(series)} DICOM series; put one series in the folder")
    needed = ("ImagePositionPatient", "ImageOrientationPatient", "PixelSpacing", "Rows", "Columns")
    for path, header in headers:
        missing = [k for k in needed if k not in header]
        if missing:
            raise InputDataError(str(path), f"no {missing}: the slice's position and orientation are unknown")
    orientation = np.array(headers[0][1].ImageOrientationPatient, dtype=float)
    row, column = orientation[:3], orientation[3:]
    normal = np.cross(row, column)
    headers.sort(key=lambda item: float(np.dot(normal, np.array(item[1].ImagePositionPatient, dtype=float))))
    positions = np.array([np.array(h.ImagePositionPatient, dtype=float) for _, h in headers])
    shape = (int(headers[0][1].Columns), int(headers[0][1].Rows), len(headers))
    if len(headers) < 2:
        raise InputDataError(
            source, "a single slice is not a volume; expected a CT series of 2 or more slices"
        )
    _check_size(source, shape, max_mib)
    gaps = np.diff(positions @ normal)
    if np.any(gaps <= 1e-6) or np.ptp(gaps) > 1e-3 * max(abs(gaps.mean()), 1e-9) + 1e-3:
        raise InputDataError(
            source, "the slices are not evenly spaced along their normal (missing or repeated)"
        )
    spacing_row, spacing_column = (float(v) for v in headers[0][1].PixelSpacing)
    volume = np.empty(shape, dtype=np.float32)
    for k, (path, _) in enumerate(headers):
        image = pydicom.dcmread(path)
        slope, intercept = (
            float(getattr(image, "RescaleSlope", 1.0)),
            float(getattr(image, "RescaleIntercept", 0.0)),
        )
        volume[:, :, k] = image.pixel_array.astype(np.float32).T * slope + intercept  # (columns i, rows j)
    lps = np.eye(4)
    lps[:3, 0] = row * spacing_column  # index i runs along a row: the column spacing
    lps[:3, 1] = column * spacing_row
    lps[:3, 2] = (positions[-1] - positions[0]) / (len(headers) - 1)
    lps[:3, 3] = positions[0]
    return volume, _check_affine(source, LPS_TO_RAS @ lps)


def load_ct(spec: str | Path, max_mib: float, labels: str | Path | None = None) -> CtVolume:
    """The CT ``spec`` names: ``example`` (DiffDRR's chest CT with its labels), a NIfTI file (``.nii``,
    ``.nii.gz``) or a DICOM series folder; ``labels``: an optional label map (NIfTI) on the same grid."""
    structures = None
    if str(spec) == "example":
        path, labels, table = example_files()
        frame = pd.read_csv(table).dropna(subset=["id"])
        structures = {str(name): int(i) for name, i in zip(frame["structure"], frame["id"])}
    else:
        path = Path(spec)
    source = str(path)
    if path.is_dir():
        hu, affine = _dicom_series(path, max_mib)
    elif not path.exists():
        raise InputDataError(
            source, "no such file or folder; expected a NIfTI file, a DICOM folder or 'example'"
        )
    elif not path.name.lower().endswith(NIFTI_SUFFIXES):
        raise InputDataError(
            source, "not a volume: expected a NIfTI file (.nii, .nii.gz) or a DICOM series folder"
        )
    else:
        hu, affine = _nifti(path, max_mib)
    label_map = None
    if labels is not None:
        label_map, label_affine = _nifti(Path(labels), max_mib, "label map")
        if label_map.shape != hu.shape or not np.allclose(label_affine, affine, atol=1e-3):
            raise InputDataError(str(labels), f"the label map's grid differs from the CT's {hu.shape}")
        label_map = np.rint(label_map).astype(np.int16)
    return CtVolume(hu, affine, source, label_map, structures)
