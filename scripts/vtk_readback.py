"""Reads .vti files with the VTK library itself and prints what VTK sees as JSON.

Used by crates/xrheo-cli/tests/vtk_readback.rs: xrheo writes its own VTK XML, so a
real reader must agree on dimensions, origin, spacing, array names, component counts and
every value. NaN (xrheo's "no value") is printed as null. Exits non-zero if VTK reports an
error or cannot read a file.
"""

import json
import math
import sys

import vtk
from vtk.util.numpy_support import vtk_to_numpy


class Errors:
    """Collects VTK error events (VTK prints and carries on otherwise)."""

    def __init__(self):
        self.messages = []

    def __call__(self, obj, event, *args):
        self.messages.append(f"{obj.GetClassName()}: {event}")


def read(path):
    reader = vtk.vtkXMLImageDataReader()
    if not reader.CanReadFile(path):
        raise SystemExit(f"{path}: vtkXMLImageDataReader cannot read this file")
    errors = Errors()
    reader.AddObserver("ErrorEvent", errors)
    reader.SetFileName(path)
    reader.Update()
    if errors.messages or reader.GetErrorCode() != 0:
        raise SystemExit(f"{path}: VTK reported errors: {errors.messages} code {reader.GetErrorCode()}")
    img = reader.GetOutput()
    pd = img.GetPointData()
    arrays = []
    for i in range(pd.GetNumberOfArrays()):
        a = pd.GetArray(i)
        values = vtk_to_numpy(a).reshape(-1).tolist()
        arrays.append(
            {
                "name": a.GetName(),
                "components": a.GetNumberOfComponents(),
                "tuples": a.GetNumberOfTuples(),
                "values": [None if math.isnan(v) else v for v in values],
            }
        )
    return {
        "dims": list(img.GetDimensions()),
        "origin": list(img.GetOrigin()),
        "spacing": list(img.GetSpacing()),
        "points": img.GetNumberOfPoints(),
        "arrays": arrays,
        "vtk_version": vtk.vtkVersion.GetVTKVersion(),
    }


if __name__ == "__main__":
    json.dump({p: read(p) for p in sys.argv[1:]}, sys.stdout)
