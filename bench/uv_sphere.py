# A UV sphere as a binary glTF, for the mesh-normal benchmarks of docs/benchmarks.md:
#   python3 bench/uv_sphere.py OUT.glb RINGS   (158 rings: 99224 triangles)
# Positions = normals on the unit sphere, UVs (j / segments, i / rings), 2 * rings segments.
import json, math, struct, sys
rings = int(sys.argv[2]); segs = 2 * rings
P=[];N=[];UV=[];I=[]
def v(u,vv):
    phi=2*math.pi*u; th=math.pi*vv
    n=(math.sin(th)*math.cos(phi), math.cos(th), -math.sin(th)*math.sin(phi))
    P.extend(n); N.extend(n); UV.extend((u,vv)); return len(P)//3-1
grid=[v(j/segs,i/rings) for i in range(1,rings) for j in range(segs+1)]
at=lambda i,j: grid[(i-1)*(segs+1)+j]
for j in range(segs):
    a=v((j+.5)/segs,0); b=v((j+.5)/segs,1)
    I+= [a,at(1,j),at(1,j+1), at(rings-1,j),b,at(rings-1,j+1)]
for i in range(1,rings-1):
    for j in range(segs):
        I+=[at(i,j),at(i+1,j),at(i,j+1),at(i,j+1),at(i+1,j),at(i+1,j+1)]
nv=len(P)//3
bp=struct.pack('<%df'%len(P),*P); bn=struct.pack('<%df'%len(N),*N); bu=struct.pack('<%df'%len(UV),*UV); bi=struct.pack('<%dI'%len(I),*I)
bin_=bp+bn+bu+bi
views=[];off=0
for b in (bp,bn,bu,bi): views.append({"buffer":0,"byteOffset":off,"byteLength":len(b)}); off+=len(b)
g={"asset":{"version":"2.0"},"buffers":[{"byteLength":len(bin_)}],"bufferViews":views,
"accessors":[{"bufferView":0,"componentType":5126,"count":nv,"type":"VEC3","min":[-1,-1,-1],"max":[1,1,1]},
{"bufferView":1,"componentType":5126,"count":nv,"type":"VEC3"},{"bufferView":2,"componentType":5126,"count":nv,"type":"VEC2"},
{"bufferView":3,"componentType":5125,"count":len(I),"type":"SCALAR"}],
"meshes":[{"primitives":[{"attributes":{"POSITION":0,"NORMAL":1,"TEXCOORD_0":2},"indices":3}]}],"nodes":[{"mesh":0}],"scenes":[{"nodes":[0]}],"scene":0}
js=json.dumps(g).encode(); js+=b' '*((4-len(js)%4)%4); bin_+=b'\0'*((4-len(bin_)%4)%4)
out=struct.pack('<III',0x46546C67,2,12+8+len(js)+8+len(bin_))+struct.pack('<II',len(js),0x4E4F534A)+js+struct.pack('<II',len(bin_),0x004E4942)+bin_
open(sys.argv[1],'wb').write(out); print(len(I)//3,"triangles")
