# bake_noise.py: Blender 3.4 Cycles' Emit bake of a Noise Texture (detail 6) as the anchor for kiln's
# solid-texture atlas (docs/benchmarks.md, "Solid textures").
#
#   blender -b --factory-startup --python bench/blender/bake_noise.py -- \
#       --mesh sphere.glb --size 2048 --samples 1 --out noise.exr
#
# The glTF mesh gets one material: Texture Coordinate (Object) -> Noise Texture (3D, Scale 4, Detail 6,
# Roughness 0.5, Distortion 0) -> Fac -> Emission -> Material Output. Cycles bakes EMIT into a float
# image of --size with --samples samples, margin 0, no denoising, saved as an uncompressed 32-bit float
# RGB EXR. Blender's fBm is its own (not Perlin's 2002 table): the comparison is of cost, not values.
# Timings go to stdout as "timing: NAME SECONDS".
import argparse
import sys
import time

import bpy

START = time.perf_counter()


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="bake_noise.py")
    p.add_argument("--mesh", metavar="IN.glb", required=True)
    p.add_argument("--size", type=int, default=2048)
    p.add_argument("--samples", type=int, default=1)
    p.add_argument("--detail", type=float, default=6.0)
    p.add_argument("--scale", type=float, default=4.0)
    p.add_argument("--out", metavar="OUT.exr", required=True)
    return p.parse_args(argv)


def main():
    import numpy

    args = parse_args()
    if not hasattr(numpy, "bool"):
        numpy.bool = numpy.bool_  # Blender 3.4's glTF importer uses numpy.bool (removed in numpy 1.24)
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)
    t0 = time.perf_counter()
    bpy.ops.import_scene.gltf(filepath=args.mesh)
    meshes = [o for o in bpy.context.scene.objects if o.type == "MESH"]
    if len(meshes) != 1:
        sys.exit(f"error: {args.mesh}: expected one mesh object, found {len(meshes)}")
    obj = meshes[0]
    print(f"timing: import {time.perf_counter() - t0:.3f}")

    mat = bpy.data.materials.new("kiln_noise")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    emit = nodes.new("ShaderNodeEmission")
    noise = nodes.new("ShaderNodeTexNoise")
    coords = nodes.new("ShaderNodeTexCoord")
    noise.noise_dimensions = "3D"
    noise.inputs["Scale"].default_value = args.scale
    noise.inputs["Detail"].default_value = args.detail
    noise.inputs["Roughness"].default_value = 0.5
    noise.inputs["Distortion"].default_value = 0.0
    links.new(coords.outputs["Object"], noise.inputs["Vector"])
    links.new(noise.outputs["Fac"], emit.inputs["Color"])
    links.new(emit.outputs["Emission"], out.inputs["Surface"])
    target = bpy.data.images.new("kiln_bake", width=args.size, height=args.size, alpha=False, float_buffer=True)
    target.colorspace_settings.name = "Non-Color"
    target_node = nodes.new("ShaderNodeTexImage")
    target_node.image = target
    for n in nodes:
        n.select = False
    target_node.select = True
    nodes.active = target_node
    obj.data.materials.clear()
    obj.data.materials.append(mat)

    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = args.samples
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    scene.render.bake.margin = 0
    scene.render.bake.target = "IMAGE_TEXTURES"
    bpy.ops.object.select_all(action="DESELECT")
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    t2 = time.perf_counter()
    bpy.ops.object.bake(type="EMIT", margin=0, use_clear=True)
    t3 = time.perf_counter()
    print(f"timing: bake {t3 - t2:.3f}")
    settings = scene.render.image_settings
    settings.file_format = "OPEN_EXR"
    settings.color_mode = "RGB"
    settings.color_depth = "32"
    settings.exr_codec = "NONE"
    target.save_render(args.out, scene=scene)
    t4 = time.perf_counter()
    print(f"timing: save {t4 - t3:.3f}")
    print(f"timing: script {t4 - START:.3f}")
    print(f"wrote {args.out}: {args.size}x{args.size}, {args.samples} samples, detail {args.detail}")


main()
