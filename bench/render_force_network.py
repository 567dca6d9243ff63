#!/usr/bin/python3
"""Renders the force network of triax snapshots with VTK (Debian python3-vtk9), offscreen:

  xvfb-run -a /usr/bin/python3 bench/render_force_network.py -o OUT.png \
      --panel DIR1 "title 1" [--panel DIR2 "title 2" ...] [--seq K]

Each DIR holds snapshots.pvd (from `triax run --local --snapshots DIR` or `triax export ID
--format vtk -o DIR`); a panel shows its last snapshot (or seq K): the strong network
(contacts carrying more than the mean normal force) as tubes, radius and colour growing with
f_n / <f_n> (same scale in every panel), the weak network as thin grey lines, the rattlers
(clumps with <= 1 contact) as red spheres, the other spheres faint, and the box's outline.
"""
import argparse
import os
import xml.etree.ElementTree as ET

import vtk
from vtk.util.numpy_support import vtk_to_numpy, numpy_to_vtk


def last_files(d, seq):
    sets = ET.parse(os.path.join(d, "snapshots.pvd")).getroot().find("Collection")
    files = {}
    for s in sets.findall("DataSet"):
        files.setdefault(float(s.get("timestep")), {})[s.get("part")] = os.path.join(d, s.get("file"))
    times = sorted(files)
    if seq is not None:
        tag = "%06d" % seq
        times = [t for t in times if tag in files[t]["0"]]
    return files[times[-1]]


def read(path):
    r = vtk.vtkXMLPolyDataReader()
    r.SetFileName(path)
    r.Update()
    return r.GetOutput()


def threshold(data, array, lo, hi, cells):
    t = vtk.vtkThreshold()
    t.SetInputData(data)
    assoc = vtk.vtkDataObject.FIELD_ASSOCIATION_CELLS if cells else vtk.vtkDataObject.FIELD_ASSOCIATION_POINTS
    t.SetInputArrayToProcess(0, 0, 0, assoc, array)
    t.SetLowerThreshold(lo)
    t.SetUpperThreshold(hi)
    t.SetThresholdFunction(vtk.vtkThreshold.THRESHOLD_BETWEEN)
    g = vtk.vtkGeometryFilter()
    g.SetInputConnection(t.GetOutputPort())
    g.Update()
    return g.GetOutput()


def panel(files, title, viewport, win, lut_max):
    ren = vtk.vtkRenderer()
    ren.SetViewport(*viewport)
    ren.SetBackground(1, 1, 1)
    win.AddRenderer(ren)
    parts = read(files["0"])
    contacts = read(files["1"])
    walls = read(files["2"])
    radius = vtk_to_numpy(parts.GetPointData().GetArray("radius"))
    r_mean = float(radius.mean())
    f = vtk_to_numpy(contacts.GetCellData().GetArray("force_n")).astype(float)
    f_mean = float(f[f > 0].mean()) if (f > 0).any() else 1.0
    rel = numpy_to_vtk(f / f_mean, deep=1)
    rel.SetName("f_rel")
    contacts.GetCellData().AddArray(rel)

    lut = vtk.vtkLookupTable()
    lut.SetHueRange(0.12, 0.0)  # orange to red
    lut.SetSaturationRange(0.9, 1.0)
    lut.SetValueRange(0.95, 0.55)
    lut.SetTableRange(1.0, lut_max)
    lut.Build()

    # Strong network: tubes in bins of f/<f> (radius grows with force).
    edges = [1.0, 1.5, 2.0, 3.0, 1e9]
    for lo, hi in zip(edges[:-1], edges[1:]):
        sub = threshold(contacts, "f_rel", lo, hi, True)
        if sub.GetNumberOfCells() == 0:
            continue
        tube = vtk.vtkTubeFilter()
        tube.SetInputData(sub)
        tube.SetRadius(r_mean * 0.12 * min(lo, 3.0) ** 0.8)
        tube.SetNumberOfSides(10)
        m = vtk.vtkPolyDataMapper()
        m.SetInputConnection(tube.GetOutputPort())
        m.SetScalarModeToUseCellFieldData()
        m.SelectColorArray("f_rel")
        m.SetLookupTable(lut)
        m.SetScalarRange(1.0, lut_max)
        m.ScalarVisibilityOn()
        a = vtk.vtkActor()
        a.SetMapper(m)
        ren.AddActor(a)
    # Weak network: thin grey lines.
    weak = threshold(contacts, "f_rel", 0.0, 1.0, True)
    m = vtk.vtkPolyDataMapper()
    m.SetInputData(weak)
    m.ScalarVisibilityOff()
    a = vtk.vtkActor()
    a.SetMapper(m)
    a.GetProperty().SetColor(0.6, 0.6, 0.65)
    a.GetProperty().SetOpacity(0.5)
    a.GetProperty().SetLineWidth(1.0)
    ren.AddActor(a)

    # Spheres: rattlers red, the others faint.
    def spheres(data, color, opacity):
        src = vtk.vtkSphereSource()
        src.SetRadius(1.0)
        src.SetThetaResolution(14)
        src.SetPhiResolution(10)
        data.GetPointData().SetActiveScalars("radius")
        g = vtk.vtkGlyph3D()
        g.SetInputData(data)
        g.SetSourceConnection(src.GetOutputPort())
        g.SetScaleModeToScaleByScalar()
        g.SetScaleFactor(1.0)
        g.OrientOff()
        m = vtk.vtkPolyDataMapper()
        m.SetInputConnection(g.GetOutputPort())
        m.ScalarVisibilityOff()
        a = vtk.vtkActor()
        a.SetMapper(m)
        a.GetProperty().SetColor(*color)
        a.GetProperty().SetOpacity(opacity)
        ren.AddActor(a)

    rattlers = threshold(parts, "rattler", 0.5, 1.5, False)
    others = threshold(parts, "rattler", -0.5, 0.5, False)
    n_ratt_clumps = len(set(vtk_to_numpy(rattlers.GetPointData().GetArray("clump_id")).tolist())) \
        if rattlers.GetNumberOfPoints() else 0
    n_clumps = len(set(vtk_to_numpy(parts.GetPointData().GetArray("clump_id")).tolist()))
    if rattlers.GetNumberOfPoints():
        spheres(rattlers, (0.15, 0.35, 0.85), 1.0)
    spheres(others, (0.75, 0.75, 0.78), 0.08)

    # Box outline.
    o = vtk.vtkOutlineFilter()
    o.SetInputData(walls)
    m = vtk.vtkPolyDataMapper()
    m.SetInputConnection(o.GetOutputPort())
    a = vtk.vtkActor()
    a.SetMapper(m)
    a.GetProperty().SetColor(0.2, 0.2, 0.2)
    ren.AddActor(a)

    t = vtk.vtkTextActor()
    t.SetInput("%s\n%d clumps, %d rattlers (blue), %d contacts; tubes: f_n > <f_n>"
               % (title, n_clumps, n_ratt_clumps, contacts.GetNumberOfCells()))
    t.GetTextProperty().SetFontSize(18)
    t.GetTextProperty().SetColor(0, 0, 0)
    t.SetPosition(12, 12)
    ren.AddActor2D(t)

    cam = ren.GetActiveCamera()
    cam.SetPosition(0.9, -1.7, 0.55)
    cam.SetFocalPoint(0, 0, 0)
    cam.SetViewUp(0, 0, 1)
    ren.ResetCamera()
    cam.Zoom(1.05)
    return ren


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--panel", nargs=2, action="append", metavar=("DIR", "TITLE"), required=True)
    ap.add_argument("--seq", type=int, default=None)
    ap.add_argument("--width", type=int, default=900, help="pixels per panel")
    ap.add_argument("--lut-max", type=float, default=4.0, help="f/<f> of the darkest red")
    args = ap.parse_args()
    n = len(args.panel)
    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetSize(args.width * n, args.width)
    win.SetMultiSamples(8)
    for i, (d, title) in enumerate(args.panel):
        panel(last_files(d, args.seq), title, (i / n, 0, (i + 1) / n, 1), win, args.lut_max)
    win.Render()
    w2i = vtk.vtkWindowToImageFilter()
    w2i.SetInput(win)
    w2i.Update()
    png = vtk.vtkPNGWriter()
    png.SetFileName(args.output)
    png.SetInputConnection(w2i.GetOutputPort())
    png.Write()
    print("wrote " + args.output)


main()
