"""PynamiX's fabric on a TIFF stack, for the comparison in crates/xrheo-cli/tests/fabric_peer.rs.

usage: pynamix_fabric.py STACK.tif PATCH STEP OUT.json

Runs PynamiX 0.35's own `orientation_map` (patches of PATCH px every STEP px, its
radial Hann window, its Monte-Carlo Q(k), its per-patch mean/std normalisation) on every
frame, and writes per patch (rows of patches by columns, patch (i, j) spanning rows
STEP*i .. STEP*i+PATCH and columns STEP*j .. STEP*j+PATCH, as xrheo's grid does):
  order:  ||T̄||, T̄ the mean over frames of the tensors PynamiX's orientation φ and
          magnitude ζ stand for (T = ζ/√2 [[cos 2φ, sin 2φ], [sin 2φ, −cos 2φ]]);
  orient: T̄'s principal direction in degrees in [0, 180), in PynamiX's own convention
          (`main_direction`): the dominant wavevector's angle, which is
          atan2(row, column) in the image — so the long axis is orient + 90°.
"""
import json
import sys

import numpy as np
import tifffile
import pynamix.measure as pm

stack, patch, step, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
data = tifffile.imread(stack).astype(np.float64)
if data.ndim == 2:
    data = data[None]
_, _, orient, dzeta = pm.orientation_map(
    data, {"detector": {}}, xstep=step, ystep=step, patchw=patch // 2
)
# T per frame from (φ, ζ) in PynamiX's frame, averaged over frames.
t_a = np.nanmean(dzeta * np.cos(2 * orient), axis=0) / np.sqrt(2)
t_b = np.nanmean(dzeta * np.sin(2 * orient), axis=0) / np.sqrt(2)
order = np.sqrt(2 * (t_a**2 + t_b**2))
orient_mean = np.degrees(0.5 * np.arctan2(t_b, t_a)) % 180.0
json.dump({"order": order.tolist(), "orient": orient_mean.tolist()}, open(out, "w"))
