#!/usr/bin/env python3
"""Writes kiln's bundled sample inputs. Standard library only, deterministic (same bytes every run).

rock_h.png: 512x512 16-bit grey height map, tileable: a few octaves of periodic value noise and
            some round pebbles, so every filter and wrap mode has something to show.
rock.glb:   a lumpy sphere (radius about 1, 64 segments x 32 rings, 3968 triangles) with smooth normals
            and spherical UVs (u = longitude, v = colatitude, seam duplicated), no tangents: kiln computes
            MikkTSpace. The mesh the README's first command bakes rock_h.png onto.
"""
import json
import math
import random
import struct
import sys
import zlib
from pathlib import Path


def write_png16(path, width, height, rows):
    """rows: list of lists of ints in [0, 65535]. Writes a 16-bit greyscale PNG."""
    raw = bytearray()
    for row in rows:
        raw.append(0)  # filter type None
        for v in row:
            raw += struct.pack(">H", v)

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    png = b"\x89PNG\r\n\x1a\n"
    png += chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 16, 0, 0, 0, 0))
    png += chunk(b"IDAT", zlib.compress(bytes(raw), 9))
    png += chunk(b"IEND", b"")
    Path(path).write_bytes(png)


def rock_height(size):
    rng = random.Random(20261213)
    octaves = []
    for cells in (4, 8, 16, 32):
        grid = [[rng.random() for _ in range(cells)] for _ in range(cells)]
        octaves.append((cells, grid))
    pebbles = [(rng.random(), rng.random(), 0.02 + 0.05 * rng.random()) for _ in range(40)]

    def smooth(t):
        return t * t * (3 - 2 * t)

    def value_noise(cells, grid, u, v):
        x, y = u * cells, v * cells
        i, j = int(math.floor(x)), int(math.floor(y))
        fx, fy = smooth(x - i), smooth(y - j)
        a = grid[j % cells][i % cells]
        b = grid[j % cells][(i + 1) % cells]
        c = grid[(j + 1) % cells][i % cells]
        d = grid[(j + 1) % cells][(i + 1) % cells]
        return (a * (1 - fx) + b * fx) * (1 - fy) + (c * (1 - fx) + d * fx) * fy

    rows = []
    for j in range(size):
        v = (j + 0.5) / size
        row = []
        for i in range(size):
            u = (i + 0.5) / size
            h = 0.0
            amplitude = 0.5
            for cells, grid in octaves:
                h += amplitude * value_noise(cells, grid, u, v)
                amplitude *= 0.5
            for pu, pv, r in pebbles:
                du = min(abs(u - pu), 1 - abs(u - pu))  # periodic distance: the map tiles
                dv = min(abs(v - pv), 1 - abs(v - pv))
                d2 = (du * du + dv * dv) / (r * r)
                if d2 < 1:
                    h = max(h, 0.6 + 0.35 * math.sqrt(1 - d2))
            row.append(max(0, min(65535, int(round(h / 1.0 * 65535)))))
        rows.append(row)
    return rows


def rock_mesh(segments=64, rings=32):
    def radius(phi, theta):
        return 1.0 + 0.12 * math.sin(3 * phi) * math.sin(theta) ** 2 + 0.08 * math.cos(2 * theta + phi)

    def point(u, v):
        phi, theta = 2 * math.pi * u, math.pi * v
        r = radius(phi, theta)
        return (r * math.sin(theta) * math.cos(phi), r * math.cos(theta), -r * math.sin(theta) * math.sin(phi))

    def normal(u, v):
        # The cross product of the surface's derivatives (central differences in double); at the poles,
        # the radial direction.
        e = 1e-5
        if v < 1e-9 or v > 1 - 1e-9:
            return (0.0, 1.0 if v < 0.5 else -1.0, 0.0)
        pu = [a - b for a, b in zip(point(u + e, v), point(u - e, v))]
        pv = [a - b for a, b in zip(point(u, v + e), point(u, v - e))]
        n = (pv[1] * pu[2] - pv[2] * pu[1], pv[2] * pu[0] - pv[0] * pu[2], pv[0] * pu[1] - pv[1] * pu[0])
        length = math.sqrt(sum(c * c for c in n))
        return tuple(c / length for c in n)

    positions, normals, uvs, indices = [], [], [], []

    def vertex(u, v):
        positions.extend(point(u, v))
        normals.extend(normal(u, v))
        uvs.extend((u, v))
        return len(uvs) // 2 - 1

    grid = [vertex(j / segments, i / rings) for i in range(1, rings) for j in range(segments + 1)]

    def at(i, j):
        return grid[(i - 1) * (segments + 1) + j]

    for j in range(segments):
        north, south = vertex((j + 0.5) / segments, 0.0), vertex((j + 0.5) / segments, 1.0)
        indices += [north, at(1, j), at(1, j + 1), at(rings - 1, j), south, at(rings - 1, j + 1)]
    for i in range(1, rings - 1):
        for j in range(segments):
            indices += [at(i, j), at(i + 1, j), at(i, j + 1), at(i, j + 1), at(i + 1, j), at(i + 1, j + 1)]
    return positions, normals, uvs, indices


def write_glb(path, positions, normals, uvs, indices):
    """One mesh, one node, float POSITION/NORMAL/TEXCOORD_0 and 32-bit indices, in a .glb."""
    parts = [struct.pack("<%df" % len(positions), *positions), struct.pack("<%df" % len(normals), *normals),
             struct.pack("<%df" % len(uvs), *uvs), struct.pack("<%dI" % len(indices), *indices)]
    views, offset = [], 0
    for part, target in zip(parts, (34962, 34962, 34962, 34963)):
        views.append({"buffer": 0, "byteOffset": offset, "byteLength": len(part), "target": target})
        offset += len(part)
    count = len(positions) // 3
    lo = [min(positions[k::3]) for k in range(3)]
    hi = [max(positions[k::3]) for k in range(3)]
    gltf = {
        "asset": {"version": "2.0", "generator": "kiln samples/make_samples.py"},
        "buffers": [{"byteLength": offset}],
        "bufferViews": views,
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": count, "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5126, "count": count, "type": "VEC3"},
            {"bufferView": 2, "componentType": 5126, "count": count, "type": "VEC2"},
            {"bufferView": 3, "componentType": 5125, "count": len(indices), "type": "SCALAR"},
        ],
        "materials": [{"name": "rock", "pbrMetallicRoughness": {"baseColorFactor": [0.55, 0.5, 0.45, 1.0]}}],
        "meshes": [{"name": "rock", "primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2},
                                                   "indices": 3, "material": 0}]}],
        "nodes": [{"name": "rock", "mesh": 0}],
        "scenes": [{"nodes": [0]}],
        "scene": 0,
    }
    js = json.dumps(gltf, separators=(",", ":")).encode()
    js += b" " * ((4 - len(js) % 4) % 4)
    binary = b"".join(parts)
    binary += b"\0" * ((4 - len(binary) % 4) % 4)
    glb = struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + 8 + len(binary))
    glb += struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(binary), 0x004E4942) + binary
    Path(path).write_bytes(glb)


def main():
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent
    out.mkdir(parents=True, exist_ok=True)
    size = 512
    write_png16(out / "rock_h.png", size, size, rock_height(size))
    print(f"wrote {out / 'rock_h.png'}")
    write_glb(out / "rock.glb", *rock_mesh())
    print(f"wrote {out / 'rock.glb'}")


if __name__ == "__main__":
    main()
