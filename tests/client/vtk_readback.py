#!/usr/bin/python3
"""Reads triax's ParaView files back with VTK (Debian python3-vtk9) and checks them against
the engine's values: vtk_readback.py DIR EXPECTED.json. Exit 0 when everything matches,
1 with the first mismatch printed otherwise. Used by tests/client/vtk_test.cc."""
import json
import os
import sys
import xml.etree.ElementTree as ET

import vtk
from vtk.util.numpy_support import vtk_to_numpy
import numpy as np


def fail(msg):
    print("vtk_readback: " + msg)
    sys.exit(1)


def read(path):
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(path)
    r.Update()
    if r.GetErrorCode() != 0:
        fail(f"{path}: VTK read error {r.GetErrorCode()}")
    return r.GetOutput()


def close(name, got, want, rtol=1e-6, atol=0.0):
    got = np.asarray(got, dtype=np.float64)
    want = np.asarray(want, dtype=np.float64)
    if got.shape != want.shape:
        fail(f"{name}: shape {got.shape} != {want.shape}")
    # Float32 in the file: the engine's double rounded to nearest.
    tol = rtol * np.abs(want) + atol
    bad = np.nonzero(np.abs(got - want) > tol)[0]
    if bad.size:
        i = bad[0]
        fail(f"{name}: element {i}: {got.flat[i]!r} != {want.flat[i]!r}")


def main():
    d, expected = sys.argv[1], sys.argv[2]
    e = json.load(open(expected))
    sph = np.array(e["spheres"], dtype=np.float64)
    con = e["contacts"]
    lo, hi = np.array(e["box_lo"]), np.array(e["box_hi"])
    ns = len(sph)
    pvd = ET.parse(os.path.join(d, "snapshots.pvd")).getroot()
    if pvd.get("type") != "Collection":
        fail("snapshots.pvd is not a Collection")
    sets = pvd.find("Collection").findall("DataSet")
    if not sets or len(sets) % 3:
        fail(f"snapshots.pvd lists {len(sets)} data sets")
    times = sorted({float(s.get("timestep")) for s in sets})
    if len(times) != len(sets) // 3:
        fail("snapshots.pvd: timesteps are not one per snapshot")
    for s in sets:
        part, f = s.get("part"), os.path.join(d, s.get("file"))
        pd = read(f)
        if part == "0":  # particles
            if pd.GetNumberOfPoints() != ns or pd.GetNumberOfVerts() != ns:
                fail(f"{f}: {pd.GetNumberOfPoints()} points, {pd.GetNumberOfVerts()} verts != {ns}")
            names = {pd.GetPointData().GetArrayName(i)
                     for i in range(pd.GetPointData().GetNumberOfArrays())}
            if names != {"radius", "clump_id", "velocity", "contacts", "rattler"}:
                fail(f"{f}: point arrays {sorted(names)}")
            pt = pd.GetPointData()
            close("position", vtk_to_numpy(pd.GetPoints().GetData()), sph[:, 0:3], atol=1e-9)
            close("radius", vtk_to_numpy(pt.GetArray("radius")), sph[:, 3])
            close("clump_id", vtk_to_numpy(pt.GetArray("clump_id")), sph[:, 4], rtol=0)
            close("velocity", vtk_to_numpy(pt.GetArray("velocity")), sph[:, 5:8], atol=1e-12)
            close("contacts", vtk_to_numpy(pt.GetArray("contacts")), sph[:, 8], rtol=0)
            close("rattler", vtk_to_numpy(pt.GetArray("rattler")), sph[:, 8] <= 1, rtol=0)
        elif part == "1":  # contacts
            if pd.GetNumberOfLines() != len(con):
                fail(f"{f}: {pd.GetNumberOfLines()} lines != {len(con)} contacts")
            nw = sum(c[2] for c in con)
            if pd.GetNumberOfPoints() != ns + nw:
                fail(f"{f}: {pd.GetNumberOfPoints()} points != {ns} + {nw}")
            cd = pd.GetCellData()
            names = {cd.GetArrayName(i) for i in range(cd.GetNumberOfArrays())}
            if names != {"force_n", "wall"}:
                fail(f"{f}: cell arrays {sorted(names)}")
            close("force_n", vtk_to_numpy(cd.GetArray("force_n")), [c[3] for c in con])
            close("wall", vtk_to_numpy(cd.GetArray("wall")),
                  [c[1] if c[2] else -1 for c in con], rtol=0)
            pts = vtk_to_numpy(pd.GetPoints().GetData()).astype(np.float64)
            ids = vtk.vtkIdList()
            lines = pd.GetLines()
            lines.InitTraversal()
            for k, c in enumerate(con):
                lines.GetNextCell(ids)
                a, b = ids.GetId(0), ids.GetId(1)
                if a != c[0]:
                    fail(f"line {k}: starts at {a}, not sphere {c[0]}")
                if not c[2]:
                    if b != c[1]:
                        fail(f"line {k}: ends at {b}, not sphere {c[1]}")
                else:  # the sphere's foot on wall w
                    w, axis = c[1], c[1] // 2
                    foot = sph[c[0], 0:3].copy()
                    foot[axis] = lo[axis] if w % 2 == 0 else hi[axis]
                    close(f"wall foot of line {k}", pts[b], foot, atol=1e-9)
        elif part == "2":  # walls
            if pd.GetNumberOfPoints() != 8 or pd.GetNumberOfPolys() != 6:
                fail(f"{f}: {pd.GetNumberOfPoints()} points, {pd.GetNumberOfPolys()} polys")
            b = vtk_to_numpy(pd.GetPoints().GetData())
            close("box lo", b.min(axis=0), lo, atol=1e-9)
            close("box hi", b.max(axis=0), hi, atol=1e-9)
        else:
            fail(f"unknown part {part}")
    print(f"vtk_readback: OK: {len(sets) // 3} snapshots, {ns} spheres, {len(con)} contacts")


main()
