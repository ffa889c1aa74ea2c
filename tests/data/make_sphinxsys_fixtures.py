"""How the SPHinXsys fixtures were made, the two ways SPHinXsys writes a body's particles
(``BodyStatesRecordingToVtp::writeWithFileName``, src/shared/io_system/io_vtk.cpp and
``writeParticlesToVtk`` in io_vtk.hpp, SPHinXsys master of July 2026):

- ``sphinxsys_WaterBody_0000100000.vtp``: the default build (``SPHINXSYS_USE_VTK`` OFF), whose
  writer is hand-written C++ stream output; transcribed here statement by statement: the
  ``std::fixed << std::setprecision(9)`` of the physical time stays on the stream, so positions
  and data are printed as ``%.9f``; the file is named ``<body>_<padValueWithZeros(t * 1e6)>.vtp``
  by ``BodyStatesRecording::writeToFile()``.
- ``sphinxsys_vtk_binary_ite_0000000020.vtp``: a build with ``SPHINXSYS_USE_VTK`` and
  ``setBinaryOutput(true)``: VTK's own ``vtkXMLPolyDataWriter`` (the PyPI ``vtk`` package, 9.7)
  fed as ``addParticlesToVtkPolyData`` feeds it; named by ``writeToFile(iteration_step)``,
  ``<body>_ite_<padValueWithZeros(step)>.vtp``.

Both: a 2D ``WaterBody`` of 3x4 particles at spacing 0.25 (SPHinXsys writes 2D vectors with
z = 0), time 0.1, variables as a fluid body writes them: OriginalID (UnsignedInt), Density and
Pressure (Real), Velocity (Vecd).  Run from this folder: ``python make_sphinxsys_fixtures.py``.
"""
import numpy as np

BODY, TIME, STEP = "WaterBody", 0.1, 20
x, y = np.meshgrid(0.125 + 0.25 * np.arange(3), 0.125 + 0.25 * np.arange(4), indexing="ij")
pos = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], axis=1)
n = len(pos)
original_id = np.arange(n)[::-1].copy()      # particles sorted: OriginalID is not the order
rho = 1000.0 + 5.0 * np.cos(2 * np.pi * pos[:, 0])
p = 100.0 * np.sin(2 * np.pi * pos[:, 1]) - 0.0625
vel = np.stack([0.1 * np.sin(2 * np.pi * pos[:, 1]), -0.05 * pos[:, 0], np.zeros(n)], axis=1)


def fixed9(v):
    return f"{v:.9f}"


def ascii_vtp():
    out = ['<?xml version="1.0"?>\n',
           '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian">\n',
           " <PolyData>\n",
           "<FieldData>\n",
           '<DataArray type="Float64"  Name="TimeValue" NumberOfTuples="1" format="ascii">\n',
           fixed9(TIME) + "\n",
           " </DataArray>\n",
           "</FieldData>\n",
           f'  <Piece Name ="{BODY}" NumberOfPoints="{n}" NumberOfVerts="{n}">\n',
           "   <Points>\n",
           '    <DataArray Name="Position" type="Float32"  NumberOfComponents="3" format="ascii">\n',
           "    " + "".join(f"{fixed9(a)} {fixed9(b)} {fixed9(c)} " for a, b, c in pos) + "\n",
           "    </DataArray>\n",
           "   </Points>\n",
           '   <PointData  Vectors="vector">\n',
           '    <DataArray Name="SortedParticle_ID" type="Int32" format="ascii">\n',
           "    " + "".join(f"{i} " for i in range(n)) + "\n",
           "    </DataArray>\n",
           '    <DataArray Name="OriginalID" type="Int32" format="ascii">\n',
           "    " + "".join(f"{i} " for i in original_id) + "\n",
           "    </DataArray>\n"]
    for name, values in (("Density", rho), ("Pressure", p)):
        out += [f'    <DataArray Name="{name}" type="Float32" format="ascii">\n',
                "    " + "".join(f"{fixed9(v)} " for v in values) + "\n",
                "    </DataArray>\n"]
    out += ['    <DataArray Name="Velocity" type="Float32"  NumberOfComponents="3" format="ascii">\n',
            "    " + "".join(f"{fixed9(a)} {fixed9(b)} {fixed9(c)} " for a, b, c in vel) + "\n",
            "    </DataArray>\n",
            "   </PointData>\n",
            "   <Verts>\n",
            '    <DataArray type="Int32"  Name="connectivity"  format="ascii">\n',
            "    " + "".join(f"{i} " for i in range(n)) + "\n",
            "    </DataArray>\n",
            '    <DataArray type="Int32"  Name="offsets"  format="ascii">\n',
            "    " + "".join(f"{i + 1} " for i in range(n)) + "\n",
            "    </DataArray>\n",
            "   </Verts>\n",
            "  </Piece>\n",
            " </PolyData>\n",
            "</VTKFile>\n"]
    name = f"sphinxsys_{BODY}_{int(TIME * 1.0e6):010d}.vtp"
    with open(name, "w") as f:
        f.write("".join(out))


def vtk_binary_vtp():
    import vtk
    points = vtk.vtkPoints()
    points.SetDataTypeToFloat()
    for a, b, c in pos:
        points.InsertNextPoint(a, b, c)
    verts = vtk.vtkCellArray()
    for i in range(n):
        verts.InsertNextCell(1, [i])
    polydata = vtk.vtkPolyData()
    polydata.SetPoints(points)
    polydata.SetVerts(verts)
    time_array = vtk.vtkDoubleArray()
    time_array.SetName("TimeValue")
    time_array.SetNumberOfTuples(1)
    time_array.SetValue(0, TIME)
    polydata.GetFieldData().AddArray(time_array)
    sorted_id = vtk.vtkIntArray()
    sorted_id.SetName("SortedParticle_ID")
    sorted_id.SetNumberOfValues(n)
    for i in range(n):
        sorted_id.SetValue(i, i)
    polydata.GetPointData().AddArray(sorted_id)
    ids = vtk.vtkUnsignedIntArray()
    ids.SetName("OriginalID")
    ids.SetNumberOfValues(n)
    for i in range(n):
        ids.SetValue(i, int(original_id[i]))
    polydata.GetPointData().AddArray(ids)
    for name, values in (("Density", rho), ("Pressure", p)):
        arr = vtk.vtkFloatArray()
        arr.SetName(name)
        arr.SetNumberOfValues(n)
        for i in range(n):
            arr.SetValue(i, float(values[i]))
        polydata.GetPointData().AddArray(arr)
    arr = vtk.vtkFloatArray()
    arr.SetName("Velocity")
    arr.SetNumberOfComponents(3)
    arr.SetNumberOfTuples(n)
    for i in range(n):
        arr.SetTuple(i, [float(v) for v in vel[i]])
    polydata.GetPointData().AddArray(arr)
    writer = vtk.vtkXMLPolyDataWriter()
    writer.SetInputData(polydata)
    writer.SetFileName(f"sphinxsys_vtk_binary_ite_{STEP:010d}.vtp")
    writer.SetDataModeToBinary()
    writer.Write()


if __name__ == "__main__":
    ascii_vtp()
    vtk_binary_vtp()
