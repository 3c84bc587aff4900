#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Writes a label volume derived from a shared real volume, for the label
figures and timings of docs/rendering.md: the connected components of a
smoothed intensity quantisation of mri_head (Gaussian sigma 1.5, classes of
36 values), the N largest kept as labels 1..N (by size), the rest 0.

Usage: make_label_volume.py [OUT.raw] [N] [DATA_DIR]
       (defaults: mri_regions_256x256x256_uint8.raw, 120, ../shared/data)
Needs numpy, scipy and scikit-image (python/setup-venv.sh installs them).
"""
import sys
from pathlib import Path

import numpy as np
from scipy import ndimage
from skimage import measure


def main() -> None:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "mri_regions_256x256x256_uint8.raw")
    count = int(sys.argv[2]) if len(sys.argv) > 2 else 120
    data = Path(sys.argv[3] if len(sys.argv) > 3 else Path(__file__).resolve().parents[2] / "shared" / "data")
    if not 1 <= count <= 255:
        sys.exit("N must be 1..255 (the labels are uint8)")
    if out.exists():
        sys.exit(f"{out} exists; remove it first")
    head = np.fromfile(data / "mri_head_256x256x256_uint8.raw", np.uint8).reshape(256, 256, 256)
    smooth = ndimage.gaussian_filter(head.astype(np.float32), 1.5)
    components = measure.label((smooth // 36).astype(np.int32), background=0, connectivity=1)
    ids, sizes = np.unique(components, return_counts=True)
    largest = ids[1:][np.argsort(-sizes[1:], kind="stable")[:count]]
    renumber = np.zeros(components.max() + 1, np.uint8)
    renumber[largest] = np.arange(1, len(largest) + 1)
    renumber[components].tofile(out)
    print(f"{out}: {len(largest)} labels")


if __name__ == "__main__":
    main()
