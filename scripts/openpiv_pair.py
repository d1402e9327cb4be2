"""A public PIV recording from OpenPIV's wheel, made into an xrheo stack, with OpenPIV's
own correlation peak on the same windows.

usage: openpiv_pair.py OUT_DIR [WINDOW [RECORDING]]

Reads the first image pair of RECORDING (default test1) as shipped in the installed
package: test1 exp1_001_{a,b}.bmp (8-bit, 369 x 511 px), test2 2image_0{0,1}.tif (1012 x
1008 px), test4 Camera1-010{1,2}.tif (2304 x 1720 px); writes OUT_DIR/pair.tif (two
float32 pages; 1 is added to every grey level because xrheo takes logarithms and the
camera records zeros) and OUT_DIR/peer.json:
for each WINDOW-px block (rows 32k.., columns 32j.., no overlap) the displacement OpenPIV's
`extended_search_area_piv` finds (window WINDOW, search area 2 WINDOW, sub-pixel Gaussian
peak), in pixels along increasing rows and columns, with its signal-to-noise ratio (null
where OpenPIV gives none).
"""
import json
import os
import sys

import numpy as np
import tifffile
from openpiv import pyprocess, tools


def finite(x):
    """x as a float, or None (JSON null) where OpenPIV found no peak."""
    return float(x) if np.isfinite(x) else None


out = sys.argv[1]
window = int(sys.argv[2]) if len(sys.argv) > 2 else 32
recording = sys.argv[3] if len(sys.argv) > 3 else "test1"
first, second = {
    "test1": ("exp1_001_a.bmp", "exp1_001_b.bmp"),
    "test2": ("2image_00.tif", "2image_01.tif"),
    "test4": ("Camera1-0101.tif", "Camera1-0102.tif"),
}[recording]
data = os.path.join(os.path.dirname(pyprocess.__file__), "data", recording)
a = tools.imread(os.path.join(data, first)).astype(np.float64)
b = tools.imread(os.path.join(data, second)).astype(np.float64)
os.makedirs(out, exist_ok=True)
tifffile.imwrite(os.path.join(out, "pair.tif"), np.stack([a + 1.0, b + 1.0]).astype(np.float32))

# OpenPIV's windows of `window` px, each searched in a region twice as wide centred on it
# (the same block of frame a as xrheo's window; the search region is padded by OpenPIV).
search = 2 * window
pad = (search - window) // 2
ap = np.pad(a, pad, mode="constant")
bp = np.pad(b, pad, mode="constant")
u, v, s2n = pyprocess.extended_search_area_piv(
    ap.astype(np.int32), bp.astype(np.int32), window_size=window, overlap=search - window,
    search_area_size=search, sig2noise_method="peak2peak", subpixel_method="gaussian")
rows, cols = a.shape
out_windows = []
nr, nc = rows // window, cols // window
for i in range(min(nr, u.shape[0])):
    for j in range(min(nc, u.shape[1])):
        out_windows.append({"row": i, "col": j,
                            # pyprocess' raw v is along increasing rows (checked on a
                            # pattern rolled 3 rows down: v = +3.0).
                            "drow": finite(v[i, j]), "dcol": finite(u[i, j]), "s2n": finite(s2n[i, j])})
json.dump({"rows": rows, "cols": cols, "window": window, "windows": out_windows},
          open(os.path.join(out, "peer.json"), "w"))
