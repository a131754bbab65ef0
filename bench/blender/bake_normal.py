# bake_normal.py: Blender 3.4 Cycles as a benchmark anchor for kiln (docs/benchmarks.md, "kiln vs Blender").
#
#   blender -b --factory-startup --python bench/blender/bake_normal.py -- --make-sphere sphere.glb
#   blender -b --factory-startup --python bench/blender/bake_normal.py -- \
#       --mesh sphere.glb --height h.exr --distance 0.01 --size 2048 --samples 1 --out n.exr
#
# --make-sphere builds a UV sphere, triangulates it before anything else (so the MikkTSpace tangents
# Blender computes are those of the triangles kiln reads), shades it smooth and exports it as .glb
# (positions, normals, UVs; no tangents, so kiln computes its own).
#
# A bake imports the glTF mesh and gives it one material: Image Texture (the height, Non-Color, linear
# interpolation, repeat) -> Bump (Distance = --distance, Strength 1) -> Normal of a Diffuse BSDF. Cycles
# bakes NORMAL in TANGENT space (+X +Y +Z: green up) into a float image of --size with --samples samples,
# margin 0, no denoising, and saves it as an uncompressed 32-bit float RGB EXR. Timings go to stdout as
# "timing: NAME SECONDS".
import argparse
import sys
import time

import bpy

START = time.perf_counter()


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(prog="bake_normal.py")
    p.add_argument("--make-sphere", metavar="OUT.glb", help="build, triangulate and export a UV sphere")
    p.add_argument("--segments", type=int, default=64)
    p.add_argument("--rings", type=int, default=32)
    p.add_argument("--mesh", metavar="IN.glb", help="glTF mesh to bake on")
    p.add_argument("--height", metavar="H.exr", help="height image (read as data)")
    p.add_argument("--distance", type=float, default=0.01, help="Bump node Distance")
    p.add_argument("--size", type=int, default=2048)
    p.add_argument("--samples", type=int, default=1)
    p.add_argument("--threads", type=int, default=0, help="0: all cores")
    p.add_argument("--out", metavar="OUT.exr")
    return p.parse_args(argv)


def clear_scene():
    for obj in list(bpy.data.objects):
        bpy.data.objects.remove(obj, do_unlink=True)


def make_sphere(path, segments, rings):
    import bmesh

    clear_scene()
    bpy.ops.mesh.primitive_uv_sphere_add(segments=segments, ring_count=rings, radius=1.0)
    obj = bpy.context.active_object
    bm = bmesh.new()
    bm.from_mesh(obj.data)
    # Triangulated first: Blender's MikkTSpace then runs on the triangles kiln will read (NOTES.md).
    bmesh.ops.triangulate(bm, faces=bm.faces[:], quad_method="FIXED", ngon_method="BEAUTY")
    bm.to_mesh(obj.data)
    bm.free()
    for poly in obj.data.polygons:
        poly.use_smooth = True
    obj.select_set(True)
    bpy.ops.export_scene.gltf(filepath=path, export_format="GLB", use_selection=True, export_normals=True,
                              export_tangents=False, export_texcoords=True, export_materials="NONE",
                              export_apply=True)
    print(f"wrote {path}: {len(obj.data.polygons)} triangles")


def import_mesh(path):
    import numpy

    if not hasattr(numpy, "bool"):
        numpy.bool = numpy.bool_  # Blender 3.4's glTF importer uses numpy.bool (removed in numpy 1.24)
    clear_scene()
    bpy.ops.import_scene.gltf(filepath=path)
    meshes = [o for o in bpy.context.scene.objects if o.type == "MESH"]
    if len(meshes) != 1:
        sys.exit(f"error: {path}: expected one mesh object, found {len(meshes)}")
    return meshes[0]


def setup_material(obj, height_path, distance, size):
    mat = bpy.data.materials.new("kiln_bump")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    bsdf = nodes.new("ShaderNodeBsdfDiffuse")
    bump = nodes.new("ShaderNodeBump")
    tex = nodes.new("ShaderNodeTexImage")
    height = bpy.data.images.load(height_path)
    height.colorspace_settings.name = "Non-Color"
    tex.image = height
    tex.interpolation = "Linear"
    tex.extension = "REPEAT"
    bump.inputs["Distance"].default_value = distance
    bump.inputs["Strength"].default_value = 1.0
    links.new(tex.outputs["Color"], bump.inputs["Height"])
    links.new(bump.outputs["Normal"], bsdf.inputs["Normal"])
    links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    # The bake target: an unconnected, active image node.
    target = bpy.data.images.new("kiln_bake", width=size, height=size, alpha=False, float_buffer=True)
    target.colorspace_settings.name = "Non-Color"
    target_node = nodes.new("ShaderNodeTexImage")
    target_node.image = target
    for n in nodes:
        n.select = False
    target_node.select = True
    nodes.active = target_node
    obj.data.materials.clear()
    obj.data.materials.append(mat)
    return target


def bake(args):
    t0 = time.perf_counter()
    obj = import_mesh(args.mesh)
    t1 = time.perf_counter()
    print(f"timing: import {t1 - t0:.3f}")
    target = setup_material(obj, args.height, args.distance, args.size)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = args.samples
    scene.cycles.use_denoising = False
    scene.cycles.use_adaptive_sampling = False
    if args.threads > 0:
        scene.render.threads_mode = "FIXED"
        scene.render.threads = args.threads
    bake_settings = scene.render.bake
    bake_settings.margin = 0
    bake_settings.normal_space = "TANGENT"
    bake_settings.normal_r, bake_settings.normal_g, bake_settings.normal_b = "POS_X", "POS_Y", "POS_Z"
    bake_settings.target = "IMAGE_TEXTURES"
    bpy.ops.object.select_all(action="DESELECT")
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    t2 = time.perf_counter()
    bpy.ops.object.bake(type="NORMAL", normal_space="TANGENT", margin=0, use_clear=True)
    t3 = time.perf_counter()
    print(f"timing: bake {t3 - t2:.3f}")
    # EXR is a linear format: save_render writes the float buffer without a view transform.
    settings = scene.render.image_settings
    settings.file_format = "OPEN_EXR"
    settings.color_mode = "RGB"
    settings.color_depth = "32"
    settings.exr_codec = "NONE"
    target.save_render(args.out, scene=scene)
    t4 = time.perf_counter()
    print(f"timing: save {t4 - t3:.3f}")
    print(f"timing: script {t4 - START:.3f}")
    print(f"wrote {args.out}: {args.size}x{args.size}, {args.samples} samples, distance {args.distance}")


def main():
    args = parse_args()
    if args.make_sphere:
        make_sphere(args.make_sphere, args.segments, args.rings)
    if args.mesh:
        if not (args.height and args.out):
            sys.exit("error: a bake needs --height and --out")
        bake(args)


main()
