"""Headless renders of granite's field files with VTK (the library ParaView is built on), for docs/.

    .venv/bin/python docs/render_fields.py cylinder RUN_DIR OUT.png   hoop stress σ_θ of the hollow cylinder
    .venv/bin/python docs/render_fields.py fracture RUN_DIR OUT.png [STAGE_END]
                                                                      the cube's fracture plane: sub-contact
                                                                      polygons coloured by damage D

RUN_DIR is a run with `[output] fields`, e.g.

    granite run scenarios/hollow_cylinder_tm.toml --out out/cyl --set output.fields.at_stage_end=true
    granite run scenarios/cube_tension.toml --out out/cube --set output.fields.at_stage_end=true

The cylinder is drawn from above (its top face), σ_θ computed per zone from the stress tensor and the zone
centroid; the fracture at the frame given (default: the second, the end of the loading stage), seen
from above with the polygon edges drawn. Rendering is offscreen (EGL or OSMesa, as the vtk wheel finds).
"""
import sys

import numpy as np
import vtk
from vtk.util.numpy_support import numpy_to_vtk, vtk_to_numpy


def read(path, step):
    r = vtk.vtkHDFReader()
    r.SetFileName(path)
    r.UpdateInformation()
    n = r.GetNumberOfSteps()
    r.SetStep(step if step >= 0 else n + step)
    r.Update()
    return r.GetOutput()


def render(actors, bar, out, view_up=(0, 1, 0), size=(900, 800)):
    ren = vtk.vtkRenderer()
    ren.SetBackground(1, 1, 1)
    for a in actors:
        ren.AddActor(a)
    ren.AddViewProp(bar)
    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetSize(*size)
    win.AddRenderer(ren)
    cam = ren.GetActiveCamera()
    cam.SetPosition(0, 0, 1)
    cam.SetFocalPoint(0, 0, 0)
    cam.SetViewUp(*view_up)
    ren.ResetCamera()
    cam.Zoom(1.05)
    win.Render()
    grab = vtk.vtkWindowToImageFilter()
    grab.SetInput(win)
    grab.Update()
    w = vtk.vtkPNGWriter()
    w.SetFileName(out)
    w.SetInputConnection(grab.GetOutputPort())
    w.Write()
    print("wrote", out)


def scalar_bar(lut, title):
    bar = vtk.vtkScalarBarActor()
    bar.SetLookupTable(lut)
    bar.SetTitle(title)
    bar.SetNumberOfLabels(6)
    bar.SetLabelFormat("%-#6.3g")
    bar.SetPosition(0.88, 0.1)
    bar.SetWidth(0.09)
    bar.SetHeight(0.8)
    for p in (bar.GetTitleTextProperty(), bar.GetLabelTextProperty()):
        p.SetColor(0, 0, 0)
        p.ShadowOff()
        p.ItalicOff()
    return bar


def coloured(data, scalar_range):
    """An actor of `data` coloured by its active cell scalars over `scalar_range` (blue to red)."""
    mapper = vtk.vtkDataSetMapper()
    mapper.SetInputData(data)
    mapper.SetScalarModeToUseCellData()
    mapper.SetScalarRange(*scalar_range)
    lut = vtk.vtkLookupTable()
    lut.SetHueRange(0.667, 0.0)
    lut.Build()
    mapper.SetLookupTable(lut)
    actor = vtk.vtkActor()
    actor.SetMapper(mapper)
    return actor, lut


def cylinder(run, out):
    o = read(f"{run}/fields/blocks.vtkhdf", -1)
    x = vtk_to_numpy(o.GetPoints().GetData())
    stress = vtk_to_numpy(o.GetCellData().GetArray("stress"))
    conn = vtk_to_numpy(o.GetCells().GetConnectivityArray())
    offs = vtk_to_numpy(o.GetCells().GetOffsetsArray())
    hoop = np.empty(o.GetNumberOfCells())
    for c in range(o.GetNumberOfCells()):
        p = x[conn[offs[c]:offs[c + 1]]].mean(axis=0)
        r = np.hypot(p[0], p[1])
        cs, sn = p[0] / r, p[1] / r
        sxx, syy, sxy = stress[c][0], stress[c][1], stress[c][3]
        hoop[c] = (sn * sn * sxx + cs * cs * syy - 2 * cs * sn * sxy) / 1e6
    arr = numpy_to_vtk(hoop, deep=1)
    arr.SetName("sigma_theta")
    o.GetCellData().AddArray(arr)
    o.GetCellData().SetActiveScalars("sigma_theta")
    surface = vtk.vtkGeometryFilter()
    surface.SetInputData(o)
    surface.Update()
    actor, lut = coloured(surface.GetOutput(), (hoop.min(), hoop.max()))
    render([actor], scalar_bar(lut, "sigma_theta (MPa)"), out)


def fracture(run, out, step):
    o = read(f"{run}/fields/joints.vtkhdf", step)
    o.GetCellData().SetActiveScalars("damage")
    actor, lut = coloured(o, (0.0, 1.0))
    edges = vtk.vtkExtractEdges()
    edges.SetInputData(o)
    em = vtk.vtkPolyDataMapper()
    em.SetInputConnection(edges.GetOutputPort())
    em.ScalarVisibilityOff()
    ea = vtk.vtkActor()
    ea.SetMapper(em)
    ea.GetProperty().SetColor(0, 0, 0)
    ea.GetProperty().SetLineWidth(2)
    render([actor, ea], scalar_bar(lut, "damage D"), out)


if __name__ == "__main__":
    if len(sys.argv) >= 4 and sys.argv[1] == "cylinder":
        cylinder(sys.argv[2], sys.argv[3])
    elif len(sys.argv) >= 4 and sys.argv[1] == "fracture":
        fracture(sys.argv[2], sys.argv[3], int(sys.argv[4]) if len(sys.argv) > 4 else 1)
    else:
        print(__doc__)
        sys.exit(2)
