#!/usr/bin/env python3
"""Reads a `swsph run --format ply,vtk --out DIR` directory back with VTK itself and checks it:
the .pvd collection lists every frame of the manifest with its time; each .vtp, read by
vtkXMLPolyDataReader, has the manifest's point counts, named arrays (velocity a 3-vector), the
frame's time as field data, and holds exactly the values of the PLY file of the same frame; ids
are unique across kinds. Usage: check_frames.py DIR. Exit 77 (skipped) without the vtk module."""
import json
import os
import sys
import xml.etree.ElementTree as ET

try:
    import numpy as np
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
    from vtkmodules.util.numpy_support import vtk_to_numpy
except ImportError as e:
    print(f"skipped: NumPy or VTK's Python module is missing ({e}); apt-get install python3-numpy python3-vtk9")
    sys.exit(77)


def read_ply(path):
    with open(path, "rb") as f:
        header = b""
        while not header.endswith(b"end_header\n"):
            header += f.readline()
        n = int([l for l in header.split(b"\n") if l.startswith(b"element vertex")][0].split()[2])
        rec = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4"), ("vx", "<f4"), ("vy", "<f4"),
                        ("vz", "<f4"), ("depth", "<f4"), ("kind", "u1"), ("id", "<i4")])
        data = np.frombuffer(f.read(), dtype=rec)
    assert len(data) == n, f"{path}: {len(data)} records, header says {n}"
    return data


def main(d):
    manifest = json.load(open(os.path.join(d, "frames.json")))
    frames = manifest["frames"]
    assert frames, "the manifest lists no frame"
    assert manifest["units"]["length"] == "m" and manifest["units"]["velocity"] == "m/s"
    pvd = ET.parse(os.path.join(d, "frames.pvd")).getroot()
    sets = pvd.find("Collection").findall("DataSet")
    assert [s.get("file") for s in sets] == [f["files"]["vtk"] for f in frames], "pvd != manifest"
    for s, f in zip(sets, frames):
        assert abs(float(s.get("timestep")) - f["time"]) < 1e-6, "pvd time != manifest time"
    spawned_seen = False
    for f in frames:
        r = vtkXMLPolyDataReader()
        r.SetFileName(os.path.join(d, f["files"]["vtk"]))
        r.Update()
        poly = r.GetOutput()
        c = f["counts"]
        n = c["2d"] + c["3d"] + c["ghosts"]
        assert poly.GetNumberOfPoints() == n, f"{f['files']['vtk']}: {poly.GetNumberOfPoints()} points, manifest {n}"
        assert poly.GetNumberOfVerts() == n, "every point is a vertex cell"
        pd = poly.GetPointData()
        arrays = {pd.GetArrayName(i): vtk_to_numpy(pd.GetArray(i)) for i in range(pd.GetNumberOfArrays())}
        assert set(arrays) == {"velocity", "depth", "kind", "id"}, f"arrays {sorted(arrays)}"
        assert arrays["velocity"].shape == (n, 3), "velocity is a 3-vector"
        t = vtk_to_numpy(poly.GetFieldData().GetArray("TimeValue"))[0]
        assert abs(t - f["time"]) < 1e-9, "TimeValue != manifest time"
        pos = vtk_to_numpy(poly.GetPoints().GetData())
        ply = read_ply(os.path.join(d, f["files"]["ply"]))
        assert np.array_equal(pos, np.stack([ply["x"], ply["y"], ply["z"]], axis=1)), "positions differ"
        assert np.array_equal(arrays["velocity"], np.stack([ply["vx"], ply["vy"], ply["vz"]], axis=1))
        assert np.array_equal(arrays["depth"], ply["depth"])
        assert np.array_equal(arrays["kind"], ply["kind"])
        assert np.array_equal(arrays["id"], ply["id"])
        kind = arrays["kind"]
        assert (kind == 0).sum() == c["2d"] and (kind == 1).sum() == c["3d"] and (kind == 2).sum() == c["ghosts"]
        assert np.isfinite(pos).all() and np.isfinite(arrays["velocity"]).all()
        assert (arrays["depth"][kind == 0] > 0).all(), "a 2D particle without depth"
        ids = arrays["id"][kind != 2]
        assert len(np.unique(ids)) == len(ids), "ids collide across kinds"
        spawned_seen |= c["3d"] > 0
    assert spawned_seen, "no frame holds 3D particles: the scene was meant to splash"
    print(f"{d}: {len(frames)} frames read back by VTK, each equal to its PLY file")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
