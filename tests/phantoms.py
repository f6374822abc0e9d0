"""CT phantoms the tests write themselves (water slabs, dense beads), as NIfTI in any voxel order or as a
DICOM series, so that the imaging code is checked against geometry computed here, not against a library's
conventions."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from carmkin.imaging.settings import PlacementSettings

AIR_HU, WATER_HU, BEAD_HU = -1000.0, 0.0, 3000.0


@dataclass
class Phantom:
    """HU on a voxel grid (I, J, K) with an RAS affine (index -> mm), and bead centres (world mm)."""

    hu: np.ndarray
    affine: np.ndarray
    beads: np.ndarray


def slab_phantom(
    size_mm=(120.0, 80.0, 120.0), slab_mm=(100.0, 60.0, 100.0), voxel_mm: float = 2.0, beads=()
) -> Phantom:
    """A water box of ``slab_mm`` (R-L, A-P, S-I extents) centred in a grid of ``size_mm``, world origin at
    the grid's centre, voxel axes along R, A, S; each bead a voxel of BEAD_HU at the given world point (mm;
    snapped to the nearest voxel centre)."""
    shape = np.round(np.array(size_mm) / voxel_mm).astype(int)
    affine = np.diag([voxel_mm, voxel_mm, voxel_mm, 1.0])
    affine[:3, 3] = -(shape - 1) / 2.0 * voxel_mm
    index = np.indices(shape).reshape(3, -1).T
    world = index * voxel_mm + affine[:3, 3]
    inside = np.all(np.abs(world) <= np.array(slab_mm) / 2.0, axis=1)
    hu = np.where(inside, WATER_HU, AIR_HU).reshape(shape).astype(np.float32)
    placed = []
    for bead in beads:
        ijk = np.rint((np.asarray(bead, dtype=float) - affine[:3, 3]) / voxel_mm).astype(int)
        hu[tuple(ijk)] = BEAD_HU
        placed.append(ijk * voxel_mm + affine[:3, 3])
    return Phantom(hu, affine, np.array(placed).reshape(-1, 3))


def write_nifti(path: Path, hu: np.ndarray, affine: np.ndarray, codes: int = 1) -> Path:
    """The volume as NIfTI with ``affine`` as its sform and qform (code ``codes``; 0: no orientation)."""
    import nibabel as nib

    image = nib.Nifti1Image(hu.astype(np.float32), affine)
    image.set_sform(affine, code=codes)
    image.set_qform(affine, code=codes)
    nib.save(image, str(path))
    return path


def as_lps_order(phantom: Phantom) -> tuple[np.ndarray, np.ndarray]:
    """The same volume with its first two voxel axes reversed (the voxels stored L-to-R, P-to-A, as DICOM's
    LPS order) and the affine that says so: the same world."""
    hu = phantom.hu[::-1, ::-1, :].copy()
    flip = np.eye(4)
    for axis in (0, 1):
        flip[axis, axis] = -1.0
        flip[axis, 3] = phantom.hu.shape[axis] - 1
    return hu, phantom.affine @ flip


def write_dicom_series(folder: Path, hu: np.ndarray, affine: np.ndarray) -> Path:
    """The volume as one DICOM CT series (a slice per k, int16 with a rescale intercept of -1024), the RAS
    affine turned into DICOM's LPS ImagePositionPatient / ImageOrientationPatient; slices written in a
    shuffled order."""
    import pydicom
    from pydicom.dataset import FileMetaDataset
    from pydicom.uid import CTImageStorage, ExplicitVRLittleEndian, generate_uid

    folder.mkdir(parents=True, exist_ok=True)
    lps = np.diag([-1.0, -1.0, 1.0, 1.0]) @ affine
    spacing = np.linalg.norm(lps[:3, :3], axis=0)
    row, column = lps[:3, 0] / spacing[0], lps[:3, 1] / spacing[1]
    series = generate_uid()
    order = np.random.default_rng(0).permutation(hu.shape[2])
    for k in order:
        meta = FileMetaDataset()
        meta.MediaStorageSOPClassUID = CTImageStorage
        meta.MediaStorageSOPInstanceUID = generate_uid()
        meta.TransferSyntaxUID = ExplicitVRLittleEndian
        ds = pydicom.Dataset()
        ds.file_meta = meta
        ds.SOPClassUID, ds.SOPInstanceUID = CTImageStorage, meta.MediaStorageSOPInstanceUID
        ds.Modality, ds.SeriesInstanceUID = "CT", series
        ds.Rows, ds.Columns = hu.shape[1], hu.shape[0]  # a slice's rows run along j, its columns along i
        ds.PixelSpacing = [float(spacing[1]), float(spacing[0])]
        ds.ImageOrientationPatient = [float(v) for v in (*row, *column)]
        ds.ImagePositionPatient = [float(v) for v in lps[:3, 3] + k * lps[:3, 2]]
        ds.SamplesPerPixel, ds.PhotometricInterpretation = 1, "MONOCHROME2"
        ds.BitsAllocated, ds.BitsStored, ds.HighBit, ds.PixelRepresentation = 16, 16, 15, 1
        ds.RescaleSlope, ds.RescaleIntercept = 1, -1024
        ds.PixelData = (hu[:, :, k].T + 1024).astype(np.int16).tobytes()
        ds.save_as(folder / f"slice_{k:03d}.dcm", enforce_file_format=True)
    return folder


def placement(**changes) -> PlacementSettings:
    """A placement for phantoms: supine, head +z, on the table top, centred, a 2 mm outline in one slab."""
    values = dict(
        position="supine",
        head="+z",
        lift_m=0.0,
        lateral_m=0.0,
        longitudinal_m=0.35,
        body_hu=-350.0,
        surface_mm=2.0,
        slabs=1,
    )
    values.update(changes)
    return PlacementSettings(**values)
