#!/usr/bin/env python3
"""Mutation fuzzing of kiln's untrusted inputs, for campaigns longer than the test suite's seeded ones.

    tests/tools/fuzz_inputs.py KILN MODE COUNT [--seed N] [--work DIR]

MODE:
  gltf-json   samples/rock.glb with 1-3 JSON values replaced by edge values, or removed
  gltf-bytes  samples/rock.glb with bytes overwritten (mostly in the header and JSON) or cut short
  image       small EXR (none, rle, zips, zip, piz; half and float) and PNG files kiln writes, mutated
Each mutated file goes through `kiln inspect` (glTF) or `kiln compare` (images), and every few through a
bake (a normal map with --mesh-out, a solid atlas, or a height map). Run it with the asan preset's kiln
(build/asan/kiln) to catch memory errors. A run counts as bad when kiln dies of a signal, a sanitizer
reports, an error has no message, a refusal does not name the mutated file, or a temporary is left
behind; each bad input is kept in the work folder as bad<N>.<ext>. Exit status 1 when any was bad.
The campaigns of stop 29 (over 2,500 glTF and 1,000 image mutations, most under asan) found the crashes
docs/meshes.md lists under "Mutation fuzzing".
"""
import argparse
import glob
import json
import os
import random
import shutil
import struct
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SAMPLE_MESH = os.path.join(ROOT, 'samples', 'rock.glb')
SAMPLE_HEIGHT = os.path.join(ROOT, 'samples', 'rock_h.png')
EDGE_INTS = [-1, 0, 1, 2, 3, 4, 5, 7, 255, 256, 5120, 5121, 5122, 5123, 5125, 5126, 65535, 2**31 - 1, 2**31,
             2**32 - 1, 2**32 + 3, 2**53, -2**31, 10**12]
EDGE_STRINGS = ['', 'VEC2', 'VEC3', 'VEC4', 'SCALAR', 'MAT4', '../x.bin', '/etc/passwd',
                'data:application/octet-stream;base64,AAAA']


def read_glb(path):
    data = open(path, 'rb').read()
    json_length = struct.unpack_from('<I', data, 12)[0]
    document = json.loads(data[20:20 + json_length])
    bin_at = 20 + json_length
    bin_length = struct.unpack_from('<I', data, bin_at)[0]
    return data, document, data[bin_at + 8:bin_at + 8 + bin_length]


def write_glb(document, binary):
    text = json.dumps(document).encode()
    text += b' ' * (-len(text) % 4)
    binary += b'\0' * (-len(binary) % 4)
    body = struct.pack('<II', len(text), 0x4E4F534A) + text + struct.pack('<II', len(binary), 0x004E4942) + binary
    return struct.pack('<III', 0x46546C67, 2, 12 + len(body)) + body


def mutate_value(rng, value):
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return rng.choice(EDGE_INTS + [value + 1, value - 1, value * 2, value // 2])
    if isinstance(value, float):
        return rng.choice([1e300, -value, 0.0, value * 1e20, 1e-40])
    if isinstance(value, str):
        return rng.choice(EDGE_STRINGS + [value + 'x'])
    if isinstance(value, list):
        return value[:-1] if value and rng.random() < 0.5 else value + value[:1]
    if isinstance(value, dict) and value and rng.random() < 0.3:
        value = dict(value)
        del value[rng.choice(list(value))]
    return value


def json_paths(node, path=()):
    yield path
    if isinstance(node, dict):
        for key, child in node.items():
            yield from json_paths(child, path + (key,))
    elif isinstance(node, list):
        for index, child in enumerate(node):
            yield from json_paths(child, path + (index,))


def mutate_gltf_json(rng, document, binary):
    document = json.loads(json.dumps(document))
    for _ in range(rng.randint(1, 3)):
        path = rng.choice([p for p in json_paths(document) if p])
        parent = document
        for key in path[:-1]:
            parent = parent[key]
        parent[path[-1]] = mutate_value(rng, parent[path[-1]])
    return write_glb(document, binary)


def mutate_bytes(rng, data, header_bytes):
    data = bytearray(data)
    for _ in range(rng.randint(1, 8)):
        roll = rng.random()
        if roll < 0.12 and len(data) > 8:
            data = data[:rng.randrange(8, len(data))]
        elif roll < 0.3 and len(data) > 4:  # a 32-bit value where offsets and sizes live
            at = rng.randrange(min(len(data) - 4, header_bytes))
            value = rng.choice([0, 1, 0x7fffffff, 0xffffffff, 0x80000000, len(data), rng.randrange(2**32)])
            data[at:at + 4] = value.to_bytes(4, 'little')
        elif data:
            span = header_bytes if rng.random() < 0.7 else len(data)
            data[rng.randrange(min(len(data), span))] = rng.randrange(256)
    return bytes(data)


def image_seeds(kiln, folder, env):
    os.makedirs(folder, exist_ok=True)
    seeds = []
    for compression in ['none', 'rle', 'zips', 'zip', 'piz']:
        path = os.path.join(folder, 'h_%s.exr' % compression)
        subprocess.run([kiln, 'analytic', 'bumps', '--size', '40x24', '--compression', compression, '-o', path], check=True, env=env)
        seeds.append(path)
    path = os.path.join(folder, 'h.png')
    subprocess.run([kiln, 'analytic', 'sines', '--size', '40x24', '-o', path], check=True, env=env)
    seeds.append(path)
    for fmt in ['half', 'float']:
        path = os.path.join(folder, 'n_%s.exr' % fmt)
        subprocess.run([kiln, 'bake', '--force', '--quiet', '--size', '40x24', '--height', 'analytic:sines',
                        '--normal-ts', path, '--format', fmt], check=True, env=env)
        seeds.append(path)
    return seeds


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('kiln')
    parser.add_argument('mode', choices=['gltf-json', 'gltf-bytes', 'image'])
    parser.add_argument('count', type=int)
    parser.add_argument('--seed', type=int, default=1)
    parser.add_argument('--work', default=None, help='folder for inputs and outputs (default: a new one under $TMPDIR)')
    args = parser.parse_args()
    rng = random.Random(args.seed)
    work = args.work or os.path.join(os.environ.get('TMPDIR', '/tmp'), 'kiln-fuzz-%s-%d' % (args.mode, args.seed))
    os.makedirs(work, exist_ok=True)
    env = dict(os.environ, ASAN_OPTIONS='detect_leaks=0')
    if args.mode == 'image':
        seeds = image_seeds(args.kiln, os.path.join(work, 'seeds'), env)
    else:
        original, document, binary = read_glb(SAMPLE_MESH)
    bad = 0
    for it in range(args.count):
        if args.mode == 'image':
            seed = rng.choice(seeds)
            ext = os.path.splitext(seed)[1]
            data = mutate_bytes(rng, open(seed, 'rb').read(), 400 if ext == '.exr' else 120)
        elif args.mode == 'gltf-json':
            ext, data = '.glb', mutate_gltf_json(rng, document, binary)
        else:
            json_length = struct.unpack_from('<I', original, 12)[0]
            ext, data = '.glb', mutate_bytes(rng, original, 20 + json_length + 200)
        name = 'in' + ext
        path = os.path.join(work, name)
        open(path, 'wb').write(data)
        for old in glob.glob(os.path.join(work, 'out*')):
            os.remove(old)
        if args.mode == 'image':
            commands = [[args.kiln, 'compare', path, seed]]
            if it % 5 == 0:
                commands.append([args.kiln, 'bake', '--force', '--quiet', '--height', path,
                                 '--normal-ts', os.path.join(work, 'out_n.exr')])
        else:
            commands = [[args.kiln, 'inspect', path]]
            if it % 4 == 0:
                commands.append([args.kiln, 'bake', '--force', '--quiet', '--size', '64', '--mesh', path, '--height',
                                 SAMPLE_HEIGHT, '--normal-ts', os.path.join(work, 'out_n.exr'), '--mesh-out',
                                 os.path.join(work, 'out_m.glb')])
            elif it % 4 == 2:
                commands.append([args.kiln, 'bake', '--force', '--quiet', '--size', '64', '--mesh', path, '--solid',
                                 os.path.join(work, 'out_s.exr'), '--pattern', 'marble'])
        for command in commands:
            try:
                run = subprocess.run(command, capture_output=True, timeout=120, env=env)
            except subprocess.TimeoutExpired:
                bad += 1
                print('hang', it, command[1])
                shutil.copy(path, os.path.join(work, 'hang%d%s' % (it, ext)))
                continue
            err = run.stderr.decode(errors='replace')
            left = [f for f in os.listdir(work) if f.startswith('.')]
            crashed = run.returncode < 0 or 'Sanitizer' in err or 'runtime error' in err
            silent = run.returncode not in (0, 1, 2) and not err.strip()
            unnamed = command[1] != 'compare' and run.returncode not in (0, 2) and name not in err
            if crashed or silent or unnamed or left:
                bad += 1
                print('bad', it, command[1], 'exit', run.returncode, left, err[-400:].replace('\n', ' | '))
                shutil.copy(path, os.path.join(work, 'bad%d%s' % (it, ext)))
    print('%s: %d mutations, %d bad (work folder %s)' % (args.mode, args.count, bad, work))
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main())
