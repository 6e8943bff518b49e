"""Render an output layer as an artist sees it: Blender's own USD importer, Cycles on the CPU.

Run with a Python that has ``bpy`` 4.5 (``.venv-blender/bin/python``, made by the README's test
command)::

    .venv-blender/bin/python benchmarks/blender_render.py OUT/market.styletex.usda market.png \
        [--size 480] [--azimuth 30] [--elevation 30] [--samples 16] [--frame Counter --frame Crate]
        [--zoom 1.0]

One camera is fitted to every mesh instance (with ``--frame NAME``, to the objects whose Blender name
starts with one of the names), from the given azimuth (degrees around the up axis from the stage's
front) and elevation, and moved in by ``--zoom``; a sun and a dim sky light the scene.
"""

from __future__ import annotations

import argparse
import math
import sys


def main(argv: list[str]) -> int:
    import bpy
    from mathutils import Vector

    parser = argparse.ArgumentParser()
    parser.add_argument("layer")
    parser.add_argument("image")
    parser.add_argument("--size", type=int, default=480)
    parser.add_argument("--azimuth", type=float, default=30.0)
    parser.add_argument("--elevation", type=float, default=30.0)
    parser.add_argument("--samples", type=int, default=16)
    parser.add_argument("--frame", action="append", default=[], help="fit the camera to these objects only")
    parser.add_argument("--zoom", type=float, default=1.0, help="closer than the fit by this factor")
    args = parser.parse_args(argv)

    bpy.ops.wm.read_factory_settings(use_empty=True)
    if "FINISHED" not in bpy.ops.wm.usd_import(filepath=args.layer):
        print(f"usd_import failed on {args.layer}", file=sys.stderr)
        return 1
    scene = bpy.context.scene
    depsgraph = bpy.context.evaluated_depsgraph_get()
    corners = []
    for instance in depsgraph.object_instances:
        framed = not args.frame or any(instance.object.name.startswith(name) for name in args.frame)
        if instance.object.type == "MESH" and framed:
            corners += [instance.matrix_world.copy() @ Vector(c) for c in instance.object.bound_box]
    if not corners:
        print(f"no mesh object named {' or '.join(args.frame)} in {args.layer}", file=sys.stderr)
        return 1
    lo = Vector([min(c[i] for c in corners) for i in range(3)])
    hi = Vector([max(c[i] for c in corners) for i in range(3)])
    centre, radius = (lo + hi) / 2, max((hi - lo).length / 2, 1e-3)

    # Blender is Z-up (the importer converts a Y-up stage); azimuth 0 looks from -Y, the front.
    az, el = math.radians(args.azimuth), math.radians(args.elevation)
    direction = Vector((math.sin(az) * math.cos(el), -math.cos(az) * math.cos(el), math.sin(el)))
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(camera)
    scene.camera = camera
    camera.data.lens_unit = "FOV"
    camera.data.angle = math.radians(35)
    camera.data.clip_start, camera.data.clip_end = radius * 0.01, radius * 20
    # The bounding sphere of the box is loose on a flat set: come in to 80 % of its fitting distance.
    camera.location = centre + direction * 0.8 * radius / math.sin(math.radians(17.5)) / args.zoom
    camera.rotation_euler = (centre - camera.location).to_track_quat("-Z", "Y").to_euler()

    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sun.data.energy = 2.0
    sun.rotation_euler = (math.radians(35), 0, math.radians(az + 40))
    scene.collection.objects.link(sun)
    world = bpy.data.worlds.new("World")
    world.use_nodes = True
    background = world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (0.8, 0.8, 0.82, 1.0)
    background.inputs["Strength"].default_value = 0.45
    scene.world = world

    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = args.samples
    scene.cycles.use_denoising = False
    scene.view_settings.view_transform = "Standard"  # textures show their own colours
    scene.render.resolution_x = scene.render.resolution_y = args.size
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.render.image_settings.file_format = "PNG"
    scene.render.filepath = args.image
    bpy.ops.render.render(write_still=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else sys.argv[1:]))
