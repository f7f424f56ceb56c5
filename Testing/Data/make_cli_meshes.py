#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Writes fields.vtu, inverted-tet.vtu and far-hexahedron.vtu (see README.md)
into the folder given (default: this script's), as plain ASCII VTK XML."""
import os
import sys

# The unit corner tetrahedron in VTK_QUADRATIC_TETRA node order.
UNIT = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (.5, 0, 0), (.5, .5, 0), (0, .5, 0),
        (0, 0, .5), (.5, 0, .5), (0, .5, .5)]


def number(v):
    return '%.10g' % v


def write(path, points, cells, types, point_arrays, cell_arrays, scalars):
    offsets, conn = [], []
    for c in cells:
        conn += c
        offsets.append(len(conn))
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="UnstructuredGrid" version="0.1" byte_order="LittleEndian">',
             '  <UnstructuredGrid>',
             '    <Piece NumberOfPoints="%d" NumberOfCells="%d">' % (len(points), len(cells)),
             '      <PointData Scalars="%s">' % scalars]
    for name, nc, values in point_arrays:
        lines += ['        <DataArray type="Float64" Name="%s" NumberOfComponents="%d" '
                  'format="ascii">' % (name, nc),
                  '          ' + ' '.join(number(v) for v in values),
                  '        </DataArray>']
    lines += ['      </PointData>', '      <CellData>']
    for name, nc, values in cell_arrays:
        lines += ['        <DataArray type="Int32" Name="%s" NumberOfComponents="%d" '
                  'format="ascii">' % (name, nc),
                  '          ' + ' '.join(str(v) for v in values),
                  '        </DataArray>']
    lines += ['      </CellData>', '      <Points>',
              '        <DataArray type="Float64" NumberOfComponents="3" format="ascii">']
    lines += ['          ' + ' '.join(number(v) for v in p) for p in points]
    lines += ['        </DataArray>', '      </Points>', '      <Cells>',
              '        <DataArray type="Int64" Name="connectivity" format="ascii">' +
              ' '.join(map(str, conn)) + '</DataArray>',
              '        <DataArray type="Int64" Name="offsets" format="ascii">' +
              ' '.join(map(str, offsets)) + '</DataArray>',
              '        <DataArray type="UInt8" Name="types" format="ascii">' +
              ' '.join(map(str, types)) + '</DataArray>',
              '      </Cells>', '    </Piece>', '  </UnstructuredGrid>', '</VTKFile>']
    with open(path, 'w') as f:
        f.write('\n'.join(lines) + '\n')


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))

    # f = x + y/2 + z/4, U = (x, y, z), material = 7.
    f = [x + y / 2 + z / 4 for x, y, z in UNIT]
    write(os.path.join(out, 'fields.vtu'), UNIT, [list(range(10))], [24],
          [('f', 1, f), ('U', 3, [c for p in UNIT for c in p])], [('material', 1, [7])], 'f')

    # A copy at x + 3 whose edge node between corners 0 and 1 sits at 0.1 of
    # the edge: x'(0) = 4 * 0.1 - 1 < 0 along that edge, det J < 0 at corner 0.
    bad = [(x + 3, y, z) for x, y, z in UNIT]
    bad[4] = (3.1, 0, 0)
    f = [x + y / 2 + z / 4 for x, y, z in UNIT] + [x - 3 + y / 2 + z / 4 for x, y, z in bad]
    write(os.path.join(out, 'inverted-tet.vtu'), UNIT + bad,
          [list(range(10)), list(range(10, 20))], [24, 24], [('f', 1, f)],
          [('material', 1, [1, 2])], 'f')

    # An unsupported cell and a lower-dimensional one far from the tetrahedron.
    hexahedron = [(100, 0, 0), (101, 0, 0), (101, 1, 0), (100, 1, 0), (100, 0, 1), (101, 0, 1),
                  (101, 1, 1), (100, 1, 1)]
    triangle = [(0, -100, 0), (1, -100, 0), (0, -100, 1)]
    f = [x + y / 2 + z / 4 for x, y, z in UNIT] + [0] * 11
    write(os.path.join(out, 'far-hexahedron.vtu'), UNIT + hexahedron + triangle,
          [list(range(10)), list(range(10, 18)), list(range(18, 21))], [24, 12, 5],
          [('f', 1, f)], [], 'f')


if __name__ == '__main__':
    main()
