#!/usr/bin/env python3
"""Writes a bumpy UV sphere as a binary PLY, for memory and time measurements on huge inputs
(docs/remeshing.md "Working copy of a huge input", docs/security.md "Limits").
Usage: bench/make_bumpy_sphere_ply.py NU NV OUT.ply  (NU longitudes, NV latitudes: 2*NU*(NV-1)
faces; 2000 1250 gives 4,996,000 faces in 95 MB)."""
import math, array, sys
nu, nv = int(sys.argv[1]), int(sys.argv[2])
V=array.array('f',[0,0,1])
for i in range(1,nv):
    t=math.pi*i/nv
    for j in range(nu):
        p=2*math.pi*j/nu; r=1+0.05*math.sin(7*p)*math.sin(5*t)
        V.extend((r*math.sin(t)*math.cos(p), r*math.sin(t)*math.sin(p), r*math.cos(t)))
V.extend((0,0,-1)); N=len(V)//3
def idx(i,j): return 1+i*nu+(j%nu)
out=bytearray()
import struct
pk=struct.Struct('<Biii').pack
nf=0
for j in range(nu): out+=pk(3,0,idx(0,j),idx(0,j+1)); nf+=1
for i in range(nv-2):
    for j in range(nu):
        a,b,c,d=idx(i,j),idx(i,j+1),idx(i+1,j),idx(i+1,j+1)
        out+=pk(3,a,c,b); out+=pk(3,b,c,d); nf+=2
for j in range(nu): out+=pk(3,N-1,idx(nv-2,j+1),idx(nv-2,j)); nf+=1
with open(sys.argv[3],'wb') as f:
    f.write(f"ply\nformat binary_little_endian 1.0\nelement vertex {N}\nproperty float x\nproperty float y\nproperty float z\nelement face {nf}\nproperty list uchar int vertex_indices\nend_header\n".encode())
    f.write(V.tobytes()); f.write(out)
print(N,nf)
