"""Run by Blender's Python (the ``bpy`` module, in its own environment: it bundles its own USD and
needs numpy < 2), never imported by pytest:

    python _blender_probe.py LAYER.usda REPORT.json [--instancing] [--render RENDER.exr] [--pixels]

Imports the layer with Blender's own USD importer (``bpy.ops.wm.usd_import``) and writes what it
made: every mesh object (with ``--instancing``, USD instances become collection instances, as in
Blender's default; every instance is listed, pointing at its prototype's mesh objects), each with
its material slots, their image textures (absolute paths) and the UV maps their shaders read, and
the object's UV layers. With ``--render`` it renders a small Cycles CPU image of the whole scene
(a camera fitted to every instance) with the Diffuse Color and Object Index passes into a
multilayer EXR, every mesh object given its own pass index (listed in the report). With ``--pixels``
each slot also gives, per image, the sha256 of its 8-bit RGB texels, rows from the top (what the
image file holds, however Blender got it: from disk or unpacked from a .usdz).
"""

from __future__ import annotations

import argparse
import json
import math
import sys


def main(argv: list[str]) -> int:
    import bpy

    parser = argparse.ArgumentParser()
    parser.add_argument("layer")
    parser.add_argument("report")
    parser.add_argument("--instancing", action="store_true")
    parser.add_argument("--render")
    parser.add_argument("--pixels", action="store_true")
    args = parser.parse_args(argv)

    bpy.ops.wm.read_factory_settings(use_empty=True)
    result = bpy.ops.wm.usd_import(filepath=args.layer, support_scene_instancing=args.instancing)
    if "FINISHED" not in result:
        print(f"usd_import failed: {result}", file=sys.stderr)
        return 1

    meshes = [ob for ob in bpy.data.objects if ob.type == "MESH"]
    for index, ob in enumerate(sorted(meshes, key=lambda o: o.name), start=1):
        ob.pass_index = index
    report = {
        "blender": bpy.app.version_string,
        "meshes": [describe(ob, pixels=args.pixels) for ob in meshes],
        "instances": [
            {
                "name": ob.name,
                "prototype_meshes": [o.name for o in ob.instance_collection.all_objects if o.type == "MESH"],
            }
            for ob in bpy.data.objects
            if ob.instance_type == "COLLECTION" and ob.instance_collection is not None
        ],
    }
    if args.render:
        report["render"] = render(bpy, args.render)
    with open(args.report, "w", encoding="utf-8") as handle:
        json.dump(report, handle, indent=2)
    return 0


def describe(ob, *, pixels: bool = False) -> dict:
    import bpy

    slots = []
    for slot in ob.material_slots:
        material = slot.material
        images, sizes, uv_maps, tiles = [], [], [], []
        if material is not None and material.node_tree is not None:
            for node in material.node_tree.nodes:
                if node.type == "TEX_IMAGE" and node.image is not None:
                    images.append(bpy.path.abspath(node.image.filepath, library=node.image.library))
                    sizes.append(list(node.image.size))  # [0, 0] when Blender could not load it
                    # A UDIM set: one tiled image ("TILED"), its tile numbers.
                    tiles.append([node.image.source, [tile.number for tile in node.image.tiles]])
                if node.type == "UVMAP":
                    uv_maps.append(node.uv_map)
        digests = {}
        if pixels and material is not None and material.node_tree is not None:
            for node in material.node_tree.nodes:
                if node.type == "TEX_IMAGE" and node.image is not None:
                    digests[node.image.name] = texel_digest(node.image)
        slots.append(
            {
                "pixels": digests,
                "material": material.name if material else None,
                "images": images,
                "sizes": sizes,
                "uv_maps": uv_maps,
                "tiles": tiles,
                "surface": principled(material),
            }
        )
    return {
        "name": ob.name,
        "pass_index": ob.pass_index,
        "slots": slots,
        "uv_layers": [uv.name for uv in ob.data.uv_layers],
        "faces": len(ob.data.polygons),
    }


def texel_digest(image) -> str:
    import hashlib

    import numpy as np

    width, height = image.size
    if not width or not height:
        return ""
    texels = np.array(image.pixels[:], dtype=np.float32).reshape(height, width, image.channels)
    rgb = np.round(np.clip(texels[::-1, :, :3], 0.0, 1.0) * 255.0).astype(np.uint8)  # Blender's row 0 is the bottom
    return hashlib.sha256(np.ascontiguousarray(rgb).tobytes()).hexdigest()


PRINCIPLED_INPUTS = ("Base Color", "Normal", "Roughness", "Metallic", "Alpha", "Emission Color", "Coat Weight", "IOR")


def principled(material) -> dict:
    """What feeds the material's Principled BSDF, per input: the chain of node types (and the socket
    read) that feeds it, ending at an image's file name, or its value when nothing is linked."""
    if material is None or material.node_tree is None:
        return {}
    node = next((n for n in material.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None)
    if node is None:
        return {}
    out = {}
    for name in PRINCIPLED_INPUTS:
        socket = node.inputs.get(name)
        if socket is None:
            continue
        if not socket.is_linked:
            value = socket.default_value
            out[name] = round(float(value), 4) if isinstance(value, float) else [round(float(v), 4) for v in value]
            continue
        chain, current = [], socket
        for _ in range(8):
            if not current.is_linked:
                break
            link = current.links[0]
            upstream = link.from_node
            step = f"{upstream.type}:{link.from_socket.name}"
            if upstream.type == "TEX_IMAGE" and upstream.image is not None:
                step += f":{upstream.image.name}"
            chain.append(step)
            current = next((i for i in upstream.inputs if i.is_linked and i.type != "VECTOR"), None) or next(
                (i for i in upstream.inputs if i.is_linked), None
            )
            if current is None:
                break
        out[name] = chain
    return out


def render(bpy, path: str) -> dict:
    from mathutils import Vector

    scene = bpy.context.scene
    depsgraph = bpy.context.evaluated_depsgraph_get()
    corners = []
    for instance in depsgraph.object_instances:
        if instance.object.type == "MESH":
            matrix = instance.matrix_world.copy()
            corners += [matrix @ Vector(corner) for corner in instance.object.bound_box]
    lo = Vector([min(c[i] for c in corners) for i in range(3)])
    hi = Vector([max(c[i] for c in corners) for i in range(3)])
    centre, radius = (lo + hi) / 2, max((hi - lo).length / 2, 1e-3)

    camera = bpy.data.objects.new("ProbeCamera", bpy.data.cameras.new("ProbeCamera"))
    scene.collection.objects.link(camera)
    scene.camera = camera
    direction = Vector((math.sin(math.radians(30)), -math.cos(math.radians(30)), 0.55)).normalized()
    camera.data.lens_unit = "FOV"
    camera.data.angle = math.radians(40)
    camera.data.clip_start, camera.data.clip_end = radius * 0.01, radius * 20
    camera.location = centre + direction * radius / math.sin(math.radians(20))
    camera.rotation_euler = (centre - camera.location).to_track_quat("-Z", "Y").to_euler()

    sun = bpy.data.objects.new("ProbeSun", bpy.data.lights.new("ProbeSun", "SUN"))
    sun.data.energy = 3.0
    sun.rotation_euler = (math.radians(40), 0, math.radians(30))
    scene.collection.objects.link(sun)
    world = bpy.data.worlds.new("ProbeWorld")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.6
    scene.world = world

    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 4
    scene.cycles.use_denoising = False
    scene.render.threads_mode = "FIXED"
    scene.render.threads = 2
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 320, 240, 100
    scene.render.film_transparent = True
    layer = scene.view_layers[0]
    layer.use_pass_diffuse_color = True
    layer.use_pass_object_index = True
    scene.render.image_settings.file_format = "OPEN_EXR_MULTILAYER"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    return {"path": path, "layer": layer.name}


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
