#!/usr/bin/env python3
"""Writes kiln's bundled sample inputs. Standard library only, deterministic (same bytes every run).

rock_h.png: 512x512 16-bit grey height map, tileable: a few octaves of periodic value noise and
            some round pebbles, so every filter and wrap mode has something to show.
"""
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


def main():
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent
    out.mkdir(parents=True, exist_ok=True)
    size = 512
    write_png16(out / "rock_h.png", size, size, rock_height(size))
    print(f"wrote {out / 'rock_h.png'}")


if __name__ == "__main__":
    main()
