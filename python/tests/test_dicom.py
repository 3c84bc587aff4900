# SPDX-License-Identifier: Apache-2.0
"""DICOM series (GDCM): files written by pydicom and SimpleITK, read back
through kdskip.load, compared voxel for voxel and in spacing with what was
written (values after Rescale Slope / Intercept), and the refusals."""
from __future__ import annotations

import random
import uuid
from pathlib import Path

import numpy as np
import pytest

import kdskip
from conftest import CLI, run_cli

pydicom = pytest.importorskip("pydicom")
from pydicom.dataset import Dataset, FileMetaDataset  # noqa: E402
from pydicom.sequence import Sequence  # noqa: E402
from pydicom.uid import (CTImageStorage, DeflatedExplicitVRLittleEndian, ExplicitVRLittleEndian,  # noqa: E402
                         ImplicitVRLittleEndian, RLELossless, generate_uid)

ENHANCED_CT = "1.2.840.10008.5.1.4.1.1.2.1"
STUDY = generate_uid()


def ds_text(v) -> str:
    return f"{v:.10g}"


def image_dataset(pixels: np.ndarray, sop_class=CTImageStorage, syntax=ExplicitVRLittleEndian, *,
                  series_uid: str, bits_stored=None, description="kdskip test") -> Dataset:
    """The parts every image needs: meta, ids, pixel module (frames, rows, cols)."""
    meta = FileMetaDataset()
    meta.MediaStorageSOPClassUID = sop_class
    meta.MediaStorageSOPInstanceUID = generate_uid()
    meta.TransferSyntaxUID = syntax
    ds = Dataset()
    ds.file_meta = meta
    ds.SOPClassUID = sop_class
    ds.SOPInstanceUID = meta.MediaStorageSOPInstanceUID
    ds.StudyInstanceUID = STUDY
    ds.SeriesInstanceUID = series_uid
    ds.SeriesDescription = description
    ds.Modality = "CT"
    ds.PatientName = "Test^Kdskip"
    ds.PatientID = "kdskip"
    ds.Rows, ds.Columns = pixels.shape[-2:]
    ds.SamplesPerPixel = 1
    ds.PhotometricInterpretation = "MONOCHROME2"
    bits = pixels.dtype.itemsize * 8
    ds.BitsAllocated = bits
    ds.BitsStored = bits_stored or bits
    ds.HighBit = ds.BitsStored - 1
    ds.PixelRepresentation = 1 if pixels.dtype.kind == "i" else 0
    ds.PixelData = np.ascontiguousarray(pixels).astype(pixels.dtype.newbyteorder("<")).tobytes()
    return ds


def ct_slice(path: Path, pixels: np.ndarray, position, *, series_uid: str, orientation=(1, 0, 0, 0, 1, 0),
             spacing=(0.5, 0.75), slope=1, intercept=-1024, syntax=ExplicitVRLittleEndian, bits_stored=None,
             description="kdskip test", instance=1, temporal=None, photometric="MONOCHROME2"):
    """One CT Image Storage slice; `spacing` is (x, y), written in DICOM's
    (row, column) order as (y, x)."""
    ds = image_dataset(pixels, syntax=syntax, series_uid=series_uid, bits_stored=bits_stored,
                       description=description)
    ds.InstanceNumber = instance
    ds.ImagePositionPatient = [ds_text(v) for v in position]
    ds.ImageOrientationPatient = [ds_text(v) for v in orientation]
    ds.PixelSpacing = [ds_text(spacing[1]), ds_text(spacing[0])]
    ds.SliceThickness = "1.25"
    ds.RescaleSlope = ds_text(slope)
    ds.RescaleIntercept = ds_text(intercept)
    ds.RescaleType = "HU"
    ds.PhotometricInterpretation = photometric
    if temporal is not None:
        ds.TemporalPositionIdentifier = temporal
    pydicom.dcmwrite(path, ds, enforce_file_format=True)


# An oblique orientation, so that the order comes from the normal, not z:
# rows along +y, columns along -z: the normal is -x.
ROW, COL = np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, -1.0])
NORMAL = np.cross(ROW, COL)
ORIGIN = np.array([12.5, -40.0, 7.25])


def write_series(folder: Path, stored: np.ndarray, *, dz=1.25, spacing=(0.5, 0.75), shuffle_seed=3, skip=(),
                 positions=None, **kw) -> str:
    """stored[z] as one file each, under random names in random order;
    slice z at ORIGIN + z * dz along the normal. Returns the series UID."""
    folder.mkdir(parents=True, exist_ok=True)
    uid = kw.pop("series_uid", None) or generate_uid()
    order = list(range(stored.shape[0]))
    random.Random(shuffle_seed).shuffle(order)
    for z in order:
        if z in skip:
            continue
        pos = ORIGIN + z * dz * NORMAL if positions is None else positions[z]
        ct_slice(folder / uuid.uuid4().hex, stored[z], pos, series_uid=uid, spacing=spacing,
                 orientation=(*ROW, *COL), instance=z + 1, **kw)
    return uid


def stored_volume(shape, dtype, bits=None, seed=0) -> np.ndarray:
    info = np.iinfo(dtype)
    lo, hi = info.min, info.max
    if bits:
        lo, hi = (-(1 << (bits - 1)), (1 << (bits - 1)) - 1) if info.min < 0 else (0, (1 << bits) - 1)
    a = np.random.default_rng(seed).integers(lo, hi, size=shape, endpoint=True).astype(dtype)
    a.flat[0], a.flat[-1] = lo, hi  # the ends of the range, which decide the output type
    return a


# (stored dtype, bits stored, intercept, the dtype kdskip reads: the smallest
# integer type holding every value the stored bits allow, plus the intercept)
CASES = [
    (np.uint16, 12, -1024, np.int16),  # typical CT
    (np.uint16, 16, -1024, np.int32),
    (np.int16, 16, 0, np.int16),
    (np.int16, 16, -1024, np.int32),
    (np.uint8, 8, 0, np.uint8),
    (np.uint16, 16, 0, np.uint16),
]


@pytest.mark.parametrize("syntax", [ExplicitVRLittleEndian, ImplicitVRLittleEndian, DeflatedExplicitVRLittleEndian],
                         ids=["explicit", "implicit", "deflated"])
@pytest.mark.parametrize("dtype,bits,intercept,out", CASES, ids=lambda c: str(c))
def test_pydicom_series(tmp_path, syntax, dtype, bits, intercept, out):
    stored = stored_volume((7, 5, 6), dtype, bits)
    folder = tmp_path / "series"
    write_series(folder, stored, bits_stored=bits, intercept=intercept, syntax=syntax)
    (folder / "notes.txt").write_text("not a DICOM file\n")
    array, spacing = kdskip.load(folder)
    assert array.dtype == out
    assert np.array_equal(array, stored.astype(np.int64) + intercept)
    assert spacing == (0.5, 0.75, 1.25)
    info = kdskip.inspect(folder)
    assert info["format"] == "DICOM series" and info["dtype"] == np.dtype(out)
    assert info["axes"] == [("z", 7), ("y", 5), ("x", 6)]


def test_rescale_slope_is_applied_per_slice(tmp_path):
    stored = stored_volume((4, 3, 5), np.uint16, 12)
    folder = tmp_path / "s"
    folder.mkdir()
    uid = generate_uid()
    slopes = [0.5, 0.5, 0.25, 2.0]  # float32 holds every value exactly
    for z in range(4):
        ct_slice(folder / f"{z}.dcm", stored[z], ORIGIN + z * 2.5 * NORMAL, series_uid=uid,
                 orientation=(*ROW, *COL), slope=slopes[z], intercept=-1000.5, bits_stored=12)
    array, spacing = kdskip.load(folder)
    expected = stored * np.array(slopes)[:, None, None] - 1000.5
    assert array.dtype == np.float32 and np.array_equal(array, expected.astype(np.float32))
    assert spacing == (0.5, 0.75, 2.5)
    # A slope float32 cannot hold the products of: float64, as computed in double.
    folder2 = tmp_path / "s2"
    write_series(folder2, stored, slope=0.1, intercept=-1024, bits_stored=12)
    array, _ = kdskip.load(folder2)
    assert array.dtype == np.float64 and np.array_equal(array, stored * 0.1 - 1024)


SITK_AXIAL = (1, 0, 0, 0, 1, 0, 0, 0, 1)


def test_simpleitk_series(tmp_path):
    """A series the way SimpleITK's DICOM series example writes one
    (Examples/DicomSeriesFromArray): per-slice 0020|0032, 0020|0013, a
    series-wide 0020|000e, 0020|0037, 0008|103e."""
    sitk = pytest.importorskip("SimpleITK")
    vol = stored_volume((6, 9, 8), np.int16)
    image = sitk.GetImageFromArray(vol)
    image.SetSpacing((0.75, 0.5, 2.5))
    image.SetOrigin((-10.0, 20.0, 30.0))
    image.SetDirection(SITK_AXIAL)
    writer = sitk.ImageFileWriter()
    writer.KeepOriginalImageUIDOn()
    d = image.GetDirection()
    tags = [("0008|0031", "120000"), ("0008|0021", "20261225"), ("0008|0008", "DERIVED\\SECONDARY"),
            ("0020|000e", "1.2.826.0.1.3680043.2.1125.20261225.1120000"),
            ("0020|0037", "\\".join(map(str, (d[0], d[3], d[6], d[1], d[4], d[7])))),
            ("0008|103e", "Created-SimpleITK")]
    folder = tmp_path / "sitk"
    folder.mkdir()
    for i in range(image.GetDepth()):
        s = image[:, :, i]
        for tag, value in tags:
            s.SetMetaData(tag, value)
        s.SetMetaData("0008|0060", "CT")
        s.SetMetaData("0020|0032", "\\".join(map(str, image.TransformIndexToPhysicalPoint((0, 0, i)))))
        s.SetMetaData("0020|0013", str(i))
        writer.SetFileName(str(folder / f"{i}.dcm"))
        writer.Execute(s)
    array, spacing = kdskip.load(folder)
    assert array.dtype == np.int16 and np.array_equal(array, vol)
    assert spacing == (0.75, 0.5, 2.5)
    # And SimpleITK reads back what kdskip reads.
    reader = sitk.ImageSeriesReader()
    reader.SetFileNames(reader.GetGDCMSeriesFileNames(str(folder)))
    assert np.array_equal(sitk.GetArrayFromImage(reader.Execute()), array)


def multiframe(path: Path, frames: np.ndarray, *, positions=None, syntax=ExplicitVRLittleEndian, thickness=2.0,
               spacing=(0.5, 0.75), intercept=-1024, bits_stored=12):
    """An Enhanced CT multi-frame file: per-frame positions in the
    PerFrameFunctionalGroupsSequence (when given), the orientation, pixel
    measures and rescale in the SharedFunctionalGroupsSequence; else the
    classic top-level tags and a slice thickness."""
    ds = image_dataset(frames, sop_class=ENHANCED_CT if positions is not None else CTImageStorage,
                       series_uid=generate_uid(), bits_stored=bits_stored)
    ds.NumberOfFrames = frames.shape[0]
    if positions is not None:
        shared = Dataset()
        orient = Dataset()
        orient.ImageOrientationPatient = [ds_text(v) for v in (*ROW, *COL)]
        shared.PlaneOrientationSequence = Sequence([orient])
        measures = Dataset()
        measures.PixelSpacing = [ds_text(spacing[1]), ds_text(spacing[0])]
        measures.SliceThickness = ds_text(thickness)
        shared.PixelMeasuresSequence = Sequence([measures])
        rescale = Dataset()
        rescale.RescaleIntercept = ds_text(intercept)
        rescale.RescaleSlope = "1"
        rescale.RescaleType = "HU"
        shared.PixelValueTransformationSequence = Sequence([rescale])
        ds.SharedFunctionalGroupsSequence = Sequence([shared])
        per_frame = []
        for p in positions:
            item, plane = Dataset(), Dataset()
            plane.ImagePositionPatient = [ds_text(v) for v in p]
            item.PlanePositionSequence = Sequence([plane])
            per_frame.append(item)
        ds.PerFrameFunctionalGroupsSequence = Sequence(per_frame)
    else:
        ds.ImageOrientationPatient = [ds_text(v) for v in (*ROW, *COL)]
        ds.ImagePositionPatient = [ds_text(v) for v in ORIGIN]
        ds.PixelSpacing = [ds_text(spacing[1]), ds_text(spacing[0])]
        ds.SliceThickness = ds_text(thickness)
        ds.RescaleIntercept = ds_text(intercept)
        ds.RescaleSlope = "1"
    if syntax != ExplicitVRLittleEndian:
        ds.compress(syntax, frames)
    pydicom.dcmwrite(path, ds, enforce_file_format=True)


@pytest.mark.parametrize("syntax", [ExplicitVRLittleEndian, RLELossless], ids=["plain", "rle"])
def test_multiframe_with_per_frame_positions(tmp_path, syntax):
    frames = stored_volume((5, 6, 7), np.uint16, 12)
    # Frames stored from the far end: z is the reverse of the frame order.
    positions = [ORIGIN + (4 - k) * 1.5 * NORMAL for k in range(5)]
    path = tmp_path / "enhanced.dcm"
    multiframe(path, frames, positions=positions, syntax=syntax)
    array, spacing = kdskip.load(path)
    assert array.dtype == np.int16 and np.array_equal(array, frames[::-1].astype(np.int64) - 1024)
    assert spacing == (0.5, 0.75, 1.5)
    assert kdskip.inspect(path)["format"] == "DICOM multi-frame file"


def test_multiframe_with_slice_thickness_only(tmp_path):
    frames = stored_volume((4, 3, 5), np.uint16, 16)
    path = tmp_path / "frames.dcm"
    multiframe(path, frames, thickness=2.0, intercept=0, bits_stored=16)
    array, spacing = kdskip.load(path)
    assert array.dtype == np.uint16 and np.array_equal(array, frames)
    assert spacing == (0.5, 0.75, 2.0)


def test_a_single_slice_file(tmp_path):
    stored = stored_volume((1, 4, 3), np.uint16, 12)
    write_series(tmp_path / "one", stored, bits_stored=12)
    (path,) = (tmp_path / "one").iterdir()
    array, spacing = kdskip.load(path)
    assert np.array_equal(array, stored.astype(np.int64) - 1024)
    assert spacing == (0.5, 0.75, 1.25)  # z: its slice thickness


def test_one_slice_of_a_series_is_refused(tmp_path):
    write_series(tmp_path / "s", stored_volume((3, 4, 3), np.uint16, 12), bits_stored=12)
    path = next((tmp_path / "s").iterdir())
    with pytest.raises(ValueError, match="2 other slices lie beside it: give the folder"):
        kdskip.load(path)


def two_series(tmp_path):
    folder = tmp_path / "two"
    a = stored_volume((3, 4, 5), np.uint16, 12, seed=1)
    b = stored_volume((4, 6, 2), np.int16, 16, seed=2)
    ua = write_series(folder, a, bits_stored=12, description="first", series_uid="1.2.3.4.5")
    ub = write_series(folder, b, intercept=0, description="second", series_uid="1.2.3.4.6", dz=0.5)
    return folder, (ua, a.astype(np.int64) - 1024), (ub, b)


def test_two_series_in_a_folder(tmp_path):
    folder, (ua, a), (ub, b) = two_series(tmp_path)
    with pytest.raises(ValueError, match=r"2 DICOM series .*1\.2\.3\.4\.5.*1\.2\.3\.4\.6.*--series UID or --series N"):
        kdskip.load(folder)
    info = kdskip.inspect(folder)
    assert info["axes"] == []
    assert info["details"] == ["0: 1.2.3.4.5, first, 4 x 5 x 3, CT", "1: 1.2.3.4.6, second, 6 x 2 x 4, CT"]
    for pick, (uid, expected, dz) in {0: (ua, a, 1.25), 1: (ub, b, 0.5)}.items():
        for series in (pick, uid):
            array, spacing = kdskip.load(folder, series=series)
            assert np.array_equal(array, expected) and spacing == (0.5, 0.75, dz)
    with pytest.raises(ValueError, match="--series '2'|--series \"2\"|--series 2"):
        kdskip.load(folder, series=2)


def test_cli_on_series(tmp_path):
    folder, (ua, _), (ub, _) = two_series(tmp_path)
    out = run_cli("info", folder)
    assert out.returncode == 0 and "1.2.3.4.5, first" in out.stdout and "1.2.3.4.6, second" in out.stdout
    out = run_cli("build", folder, "--alpha-range", "0:100")
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and "2 DICOM series" in out.stderr
    out = run_cli("info", folder, "--series", ub)
    assert out.returncode == 0, out.stderr
    assert "DICOM series, axes z 4, y 6, x 2" in out.stdout and "modality CT, 4 files" in out.stdout


def expect_refusal(folder, pattern, error=ValueError, **kw):
    with pytest.raises(error, match=pattern):
        kdskip.load(folder, **kw)
    out = run_cli("build", folder, "--alpha-range", "0:100", *(f"--{k.replace('_', '-')}={v}" for k, v in kw.items()))
    assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr


def test_a_missing_slice_is_refused(tmp_path):
    write_series(tmp_path / "gap", stored_volume((6, 3, 3), np.uint16, 12), skip=(3,), bits_stored=12)
    expect_refusal(tmp_path / "gap", r"unevenly spaced: 2\.5 mm between .*1\.25 mm between most slices")


def test_duplicate_positions_are_refused(tmp_path):
    positions = [ORIGIN + z * 1.25 * NORMAL for z in (0, 1, 1, 2, 3)]
    write_series(tmp_path / "dup", stored_volume((5, 3, 3), np.uint16, 12), positions=positions, bits_stored=12)
    expect_refusal(tmp_path / "dup", "same position")


def test_mixed_orientations_are_refused(tmp_path):
    folder = tmp_path / "mixed"
    uid = write_series(folder, stored_volume((4, 3, 3), np.uint16, 12), bits_stored=12)
    ct_slice(folder / "odd", stored_volume((1, 3, 3), np.uint16, 12)[0], ORIGIN + 4 * 1.25 * NORMAL,
             series_uid=uid, orientation=(1, 0, 0, 0, 1, 0), bits_stored=12)
    expect_refusal(folder, "mixed orientations", kdskip.UnsupportedError)


def test_truncated_pixel_data_is_refused(tmp_path):
    folder = tmp_path / "cut"
    write_series(folder, stored_volume((3, 20, 20), np.uint16, 12), bits_stored=12)
    victim = sorted(folder.iterdir())[1]
    victim.write_bytes(victim.read_bytes()[:-300])
    expect_refusal(folder, str(victim.name))


def test_folder_without_dicom_files(tmp_path):
    folder = tmp_path / "none"
    folder.mkdir()
    (folder / "DICOMDIR.txt").write_text("hello\n")
    (folder / "x.bin").write_bytes(bytes(1000))
    expect_refusal(folder, "without TIFF slices, DICOM files or a Zarr store", OSError)


def test_huge_declared_size_with_small_memory_limit(tmp_path):
    folder = tmp_path / "huge"
    folder.mkdir()
    uid = generate_uid()
    for z in range(3):
        ds = image_dataset(np.zeros((2, 2), np.uint16), series_uid=uid)
        ds.Rows, ds.Columns = 4096, 4096
        ds.ImagePositionPatient = ["0", "0", str(z)]
        ds.ImageOrientationPatient = ["1", "0", "0", "0", "1", "0"]
        pydicom.dcmwrite(folder / f"{z}.dcm", ds, enforce_file_format=True)
    expect_refusal(folder, "needs", MemoryError, max_memory="16M")
    # Without the memory limit: the files cannot hold such a volume.
    with pytest.raises(ValueError, match="truncated: .* needs 100663296 bytes"):
        kdskip.load(folder)


def test_rgb_is_refused(tmp_path):
    folder = tmp_path / "rgb"
    folder.mkdir()
    ds = image_dataset(np.zeros((4, 4, 3), np.uint8)[..., 0], series_uid=generate_uid())
    ds.SamplesPerPixel = 3
    ds.PhotometricInterpretation = "RGB"
    ds.PlanarConfiguration = 0
    ds.PixelData = bytes(4 * 4 * 3)
    pydicom.dcmwrite(folder / "rgb.dcm", ds, enforce_file_format=True)
    expect_refusal(folder, "RGB or other colour.*kdskip reads greyscale", kdskip.UnsupportedError)


def test_time_steps_are_a_time_axis(tmp_path):
    folder = tmp_path / "4d"
    uid = generate_uid()
    steps = [stored_volume((3, 4, 5), np.uint16, 12, seed=t) for t in range(2)]
    for t in (1, 0):
        write_series(folder, steps[t], series_uid=uid, bits_stored=12, temporal=t + 1, shuffle_seed=t)
    info = kdskip.inspect(folder)
    assert info["axes"] == [("t", 2), ("z", 3), ("y", 4), ("x", 5)]
    expect_refusal(folder, "2 time steps: pick one with --time T")
    for t in range(2):
        array, spacing = kdskip.load(folder, time=t)
        assert np.array_equal(array, steps[t].astype(np.int64) - 1024) and spacing == (0.5, 0.75, 1.25)


def test_monochrome1_is_refused(tmp_path):
    write_series(tmp_path / "m1", stored_volume((2, 3, 3), np.uint16, 12), bits_stored=12, photometric="MONOCHROME1")
    expect_refusal(tmp_path / "m1", "MONOCHROME1", kdskip.UnsupportedError)
