#!/usr/bin/env python3
"""Writes the double gyre (Shadden et al. 2005; examples/double_gyre) sampled on a grid as a
ParaView series: gyre.pvd listing gyre_0000.vti ... (VTK ImageData, point-data vector
"velocity", Float32, appended raw, zlib-compressed). data/scenes/gyre_grid.toml reads it.

  psi = A sin(pi f(x, t)) sin(pi y),  f = a x^2 + b x,  a = eps sin(w t),  b = 1 - 2 a
  u = -dpsi/dy,  v = dpsi/dx,  on [0, 2] x [0, 1]

Run from this folder: python3 make_gyre.py [nx ny frames]   (default 65 33 21: t = 0 .. 1)
"""
import math
import struct
import sys
import zlib

A, EPS, OMEGA = 0.25, 0.25, 2 * math.pi
nx, ny, frames = (int(a) for a in sys.argv[1:4]) if len(sys.argv) > 3 else (65, 33, 21)
hx, hy = 2.0 / (nx - 1), 1.0 / (ny - 1)


def velocity(x, y, t):
    a = EPS * math.sin(OMEGA * t)
    b = 1 - 2 * a
    f = a * x * x + b * x
    dfdx = 2 * a * x + b
    return (-math.pi * A * math.sin(math.pi * f) * math.cos(math.pi * y),
            math.pi * A * math.cos(math.pi * f) * math.sin(math.pi * y) * dfdx)


def vti(t):
    data = bytearray()
    for j in range(ny):
        for i in range(nx):
            u, v = velocity(i * hx, j * hy, t)
            data += struct.pack("<fff", u, v, 0.0)
    block = zlib.compress(bytes(data), 9)
    # One zlib block: header [blocks, block size, last block size, compressed size] (UInt32).
    body = struct.pack("<IIII", 1, len(data), len(data), len(block)) + block
    ext = f"0 {nx - 1} 0 {ny - 1} 0 0"
    head = (
        '<?xml version="1.0"?>\n'
        '<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt32" '
        'compressor="vtkZLibDataCompressor">\n'
        f'  <ImageData WholeExtent="{ext}" Origin="0 0 0" Spacing="{hx!r} {hy!r} 1">\n'
        f'    <Piece Extent="{ext}">\n'
        '      <PointData Vectors="velocity">\n'
        '        <DataArray type="Float32" Name="velocity" NumberOfComponents="3" format="appended" offset="0"/>\n'
        '      </PointData>\n'
        '    </Piece>\n'
        '  </ImageData>\n'
        '  <AppendedData encoding="raw">\n   _')
    return head.encode() + body + b"\n  </AppendedData>\n</VTKFile>\n"


entries = []
for k in range(frames):
    t = k / (frames - 1)
    name = f"gyre_{k:04d}.vti"
    with open(name, "wb") as out:
        out.write(vti(t))
    entries.append(f'    <DataSet timestep="{t!r}" group="" part="0" file="{name}"/>\n')
with open("gyre.pvd", "w") as out:
    out.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
              "  <Collection>\n" + "".join(entries) + "  </Collection>\n</VTKFile>\n")
