# The physical reference of `arlux bench cycles`: the same scene path traced by Blender's Cycles.
#   blender -b --factory-startup -P bench/cycles_reference.py -- CASE.json
# CASE.json (written by `arlux bench cycles`): the mesh already in the board frame as a plain OBJ
# ("mesh_obj"), its diffuse albedo, the table's albedo, the lat-long map, the camera (OpenCV
# intrinsics, no distortion) and T_cam_board (row-major), the sample count and the two EXRs to write:
# "out_with" (table + object) and "out_without" (table only). Board frame = Blender's world: z up.
# Blender's world lookup maps azimuth phi = atan2(y, x) to u = 0.5 - phi / 2 pi, ours to u = phi / 2 pi:
# the map is fed a direction mirrored in x (shared/NOTES.md), so that both see the sun where it is.
import json
import sys

import bpy
import mathutils

cfg = json.load(open(sys.argv[sys.argv.index("--") + 1]))
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene


def settings():
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = cfg["samples"]
    scene.cycles.use_adaptive_sampling = False  # references: no adaptive stop, no denoiser
    scene.cycles.use_denoising = False
    scene.cycles.pixel_filter_type = "BOX"      # as an MSAA resolve
    scene.cycles.filter_width = 1.0
    scene.cycles.seed = 1
    scene.render.resolution_x = cfg["camera"]["width"]
    scene.render.resolution_y = cfg["camera"]["height"]
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = True
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_depth = "32"
    scene.render.image_settings.exr_codec = "ZIP"


def world():
    w = bpy.data.worlds.new("map")
    scene.world = w
    w.use_nodes = True
    nodes, links = w.node_tree.nodes, w.node_tree.links
    nodes.clear()
    coords = nodes.new("ShaderNodeTexCoord")
    mirror = nodes.new("ShaderNodeMapping")
    mirror.inputs["Scale"].default_value = (-1.0, 1.0, 1.0)
    env = nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(cfg["env"])
    env.interpolation = "Linear"
    background = nodes.new("ShaderNodeBackground")
    out = nodes.new("ShaderNodeOutputWorld")
    links.new(coords.outputs["Generated"], mirror.inputs["Vector"])
    links.new(mirror.outputs["Vector"], env.inputs["Vector"])
    links.new(env.outputs["Color"], background.inputs["Color"])
    links.new(background.outputs["Background"], out.inputs["Surface"])


def diffuse(name, albedo):
    m = bpy.data.materials.new(name)
    m.use_nodes = True
    nodes = m.node_tree.nodes
    nodes.clear()
    bsdf = nodes.new("ShaderNodeBsdfDiffuse")
    bsdf.inputs["Color"].default_value = (albedo[0], albedo[1], albedo[2], 1.0)
    out = nodes.new("ShaderNodeOutputMaterial")
    m.node_tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return m


def read_obj(path):
    verts, faces = [], []
    for line in open(path):
        part = line.split()
        if not part:
            continue
        if part[0] == "v":
            verts.append(tuple(float(x) for x in part[1:4]))
        elif part[0] == "f":
            faces.append(tuple(int(x.split("/")[0]) - 1 for x in part[1:4]))
    return verts, faces


def add_object(name, verts, faces, material, smooth):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.polygons.foreach_set("use_smooth", [smooth] * len(mesh.polygons))
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    scene.collection.objects.link(obj)
    return obj


def camera():
    c = cfg["camera"]
    cam = bpy.data.cameras.new("cam")
    cam.sensor_fit = "HORIZONTAL"
    cam.sensor_width = 36.0
    cam.lens = c["fx"] * cam.sensor_width / c["width"]
    # OpenCV's principal point (pixel centres at integers) as Blender's shift, in image widths
    cam.shift_x = (c["width"] / 2.0 - (c["cx"] + 0.5)) / c["width"]
    cam.shift_y = ((c["cy"] + 0.5) - c["height"] / 2.0) / c["width"]
    cam.clip_start, cam.clip_end = 1e-3, 100.0
    obj = bpy.data.objects.new("cam", cam)
    scene.collection.objects.link(obj)
    T = mathutils.Matrix([cfg["T_cam_board"][4 * i:4 * i + 4] for i in range(4)])
    flip = mathutils.Matrix(((1, 0, 0, 0), (0, -1, 0, 0), (0, 0, -1, 0), (0, 0, 0, 1)))  # OpenCV -> Blender camera
    obj.matrix_world = T.inverted() @ flip
    scene.camera = obj


settings()
world()
camera()
verts, faces = read_obj(cfg["mesh_obj"])
thing = add_object("object", verts, faces, diffuse("object", cfg["object_albedo"]), True)
h = cfg.get("table_half_size", 20.0)  # large: the table hides the lower hemisphere, as ours assumes
add_object("table", [(-h, -h, 0), (h, -h, 0), (h, h, 0), (-h, h, 0)], [(0, 1, 2, 3)],
           diffuse("table", cfg["table_albedo"]), False)
scene.render.filepath = cfg["out_with"]
bpy.ops.render.render(write_still=True)
thing.hide_render = True
scene.render.filepath = cfg["out_without"]
bpy.ops.render.render(write_still=True)
