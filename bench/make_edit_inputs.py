#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The inputs of `kdskip bench edit` (docs/benchmarks.md, "Label and
multi-channel volumes"), made from the shared data into OUT:

  segments_256x256x256_uint8.raw  the connected components of mri_head's
      value bands (value // 32), the 150 largest but the first (the
      background) labelled 1..150 by size, the rest 0: a segmentation.
  regions_256x256x256_uint8.raw  the same of a smoothed mri_head (Gaussian
      sigma 1.5, bands of 36), the 120 largest labelled 1..120: smoother
      regions, for docs/rendering.md's label figures.
  channel0/1/2_512x512x100_uint16.raw  three crops of vs_t1_mr
      (512x512x120) at z 0, 10 and 20: a 3-channel volume, one file a channel.

  bench/make_edit_inputs.py OUT [--data ../shared/data]
Needs numpy, scipy and scikit-image (python/setup-venv.sh installs them).
"""
import argparse
import os

import numpy as np
import scipy.ndimage
import skimage.measure


def head(data):
    return np.fromfile(os.path.join(data, "mri_head_256x256x256_uint8.raw"), np.uint8).reshape(256, 256, 256)


def largest_components(bands, keep, skip_first, path):
    """The connected components of `bands` (0: none), the `keep` largest
    labelled 1..keep by size (after the `skip_first` largest, left 0), to `path`."""
    components = skimage.measure.label(bands, background=0, connectivity=1)
    sizes = np.bincount(components.ravel())
    sizes[0] = 0
    by_size = np.argsort(sizes, kind="stable")[::-1]
    ids = np.zeros(len(sizes), np.uint8)
    ids[by_size[skip_first:keep + skip_first]] = np.arange(1, keep + 1)
    ids[components].tofile(path)


def segments(data, out, keep=150):
    # The largest component is the background: 0.
    largest_components(head(data) // 32 + 1, keep, 1, os.path.join(out, "segments_256x256x256_uint8.raw"))


def regions(data, out, keep=120):
    smooth = scipy.ndimage.gaussian_filter(head(data).astype(np.float32), 1.5)
    largest_components((smooth // 36).astype(np.int32), keep, 0, os.path.join(out, "regions_256x256x256_uint8.raw"))


def channels(data, out, depth=100, shifts=(0, 10, 20)):
    mr = np.fromfile(os.path.join(data, "vs_t1_mr_512x512x120_uint16.raw"), np.uint16).reshape(120, 512, 512)
    for c, z in enumerate(shifts):
        mr[z:z + depth].tofile(os.path.join(out, "channel%d_512x512x%d_uint16.raw" % (c, depth)))


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out")
    p.add_argument("--data", default=os.path.join(here, "..", "..", "shared", "data"))
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    segments(a.data, a.out)
    regions(a.data, a.out)
    channels(a.data, a.out)


if __name__ == "__main__":
    main()
