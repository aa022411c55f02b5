"""quintet's Blender worker: a long-lived process that renders jobs with Cycles through `bpy`.

Protocol: the Mitsuba worker's (one JSON object per line), with a Blender scene description
built by `src/render/blender/translate.rs` in place of Mitsuba's dictionary:
  start-up   -> {"ready": true, "blender": "5.0.1", "device": "CPU"}
  job        <- {"job": N, "scene": {...}, "camera": {"position": [...], "forward": [...]},
                 "color": {"spp": S, "seed": K} or null, "aux": true|false,
                 "denoise": {"quality": "high", "keep_noisy": false} or null,
                 "vector": true|false, "out_dir": DIR}
  reply      -> {"job": N, "ok": true, "seconds": {...}, "width": W, "height": H, ...}

Buffers go to DIR as raw little-endian arrays, row 0 at the top, exactly as the Mitsuba worker
writes them (color.f32, albedo.f32, normal.f32, depth.f32, id.u32, class.u32, noisy.f32), plus
vector.f32 (H*W*4, Cycles' Vector pass as it is) when the job asks for it.

The scene is built in Blender's world axes as they are: Blender's z-up convention matters only
to the environment lookup, which the description rotates itself, so positions, normals and
depth come out in the scene's own (y-up) world space with no conversion.

The colour is one Cycles render at the job's samples and seed (denoised by Cycles' built-in
OIDN when asked). The auxiliary buffers are a second Cycles render of one sample with the lens
closed: Cycles traces its first sample of every pixel through the pixel centre
(`integrate_camera_sample`: rand_filter = (0.5, 0.5) for sample 0), so the Depth, Normal,
Diffuse Color and the `quintet` AOV passes of that render are the pixel-centre first hit.
The AOV carries (primitive id + 1, backfacing, surface class + 1), 0 where nothing is hit:
Cycles turns normals towards the viewer, the contract (and Mitsuba) keeps the surface's own
orientation, so back-facing hits are flipped back here. The class of each of an object's
material slots comes with the object (`classes`, from the Rust side's one rule).
"""

import json
import math
import os
import struct
import sys
import time

NO_ID = 0xFFFFFFFF
ENVIRONMENT = 0  # the surface class where the ray hits nothing


# --- reading Cycles' multilayer EXR (uncompressed scanlines, float channels) ---------------


def read_exr(np, path):
    """Channels of an uncompressed scanline EXR, single- or multi-part (Blender writes one part
    per pass), as {name: (H, W) float32}, row 0 at the top."""
    data = open(path, "rb").read()
    if data[:4] != b"\x76\x2f\x31\x01":
        raise ValueError(f"{path} is not an OpenEXR file")
    (flags,) = struct.unpack_from("<I", data, 4)
    multipart = bool(flags & 0x1000)
    pos = 8
    parts = []
    while True:
        header = {"channels": [], "chunks": None}
        while data[pos] != 0:
            end = data.index(b"\0", pos)
            name = data[pos:end].decode()
            end2 = data.index(b"\0", end + 1)
            (size,) = struct.unpack_from("<i", data, end2 + 1)
            value = data[end2 + 5 : end2 + 5 + size]
            pos = end2 + 5 + size
            if name == "channels":
                p = 0
                while value[p] != 0:
                    e = value.index(b"\0", p)
                    (kind,) = struct.unpack_from("<i", value, e + 1)
                    header["channels"].append((value[p:e].decode(), kind))
                    p = e + 1 + 16
            elif name == "dataWindow":
                header["window"] = struct.unpack("<4i", value)
            elif name == "compression":
                header["compression"] = value[0]
            elif name == "chunkCount":
                (header["chunks"],) = struct.unpack("<i", value)
        pos += 1
        parts.append(header)
        if not multipart or data[pos] == 0:
            break
    if multipart:
        pos += 1
    dtypes = {0: "<u4", 1: "<f2", 2: "<f4"}
    out = {}
    for header in parts:
        if header.get("compression") != 0:
            raise ValueError(f"{path}: compression {header.get('compression')}, expected none")
        xmin, ymin, xmax, ymax = header["window"]
        header["size"] = (xmax - xmin + 1, ymax - ymin + 1)
        for name, _ in header["channels"]:
            out[name] = np.empty((header["size"][1], header["size"][0]), np.float32)
    tables = []
    for header in parts:
        count = header["chunks"] or header["size"][1]
        tables.append(np.frombuffer(data, dtype="<u8", count=count, offset=pos))
        pos += 8 * count
    for index, (header, table) in enumerate(zip(parts, tables)):
        width = header["size"][0]
        ymin = header["window"][1]
        for offset in table:
            p = int(offset)
            if multipart:
                p += 4  # the part number
            (y,) = struct.unpack_from("<i", data, p)
            p += 8
            for name, kind in header["channels"]:
                dtype = np.dtype(dtypes[kind])
                out[name][y - ymin] = np.frombuffer(data, dtype=dtype, count=width, offset=p)
                p += width * dtype.itemsize
    return out


def pass_of(channels, name, components):
    """The (H, W, C) array of pass `name` (channels `…name.R/G/B` or `.X/Y/Z/W`)."""
    found = []
    for suffix in components:
        matches = [k for k in channels if k.split(".")[-2:] == [name, suffix]]
        if not matches:
            raise KeyError(f"the render has no {name}.{suffix} (it has {sorted(channels)})")
        found.append(channels[matches[0]])
    return found


# --- building the scene --------------------------------------------------------------------


class Builder:
    def __init__(self, bpy, np, mathutils):
        self.bpy, self.np, self.Matrix = bpy, np, mathutils.Matrix
        self.meshes = {}
        self.materials = {}
        self.images = {}

    def image(self, texture):
        key = (texture["file"], texture["color_space"])
        if key not in self.images:
            image = self.bpy.data.images.load(texture["file"], check_existing=False)
            image.colorspace_settings.name = texture["color_space"]
            self.images[key] = image
        return self.images[key]

    def texture(self, nodes, links, texture):
        """An output socket for a texture description (a colour)."""
        kind = texture["type"]
        if kind == "constant":
            node = nodes.new("ShaderNodeRGB")
            node.outputs[0].default_value = (*texture["value"], 1.0)
            return node.outputs[0]
        if kind == "bitmap":
            node = nodes.new("ShaderNodeTexImage")
            node.image = self.image(texture)
            node.interpolation = texture["interpolation"]
            node.extension = texture["extension"]
            return node.outputs["Color"]
        if kind == "checker":
            # `on` where trunc(u·res_u) + trunc(v·res_v) is odd: Tungsten's (iu XOR iv) & 1 with
            # C++'s truncating casts, so cell (0, 0) is `off` (CheckerTexture.cpp).
            uv = nodes.new("ShaderNodeTexCoord")
            split = nodes.new("ShaderNodeSeparateXYZ")
            links.new(uv.outputs["UV"], split.inputs[0])
            cells = []
            for axis, res in (("X", texture["res_u"]), ("Y", texture["res_v"])):
                scaled = nodes.new("ShaderNodeMath")
                scaled.operation = "MULTIPLY"
                links.new(split.outputs[axis], scaled.inputs[0])
                scaled.inputs[1].default_value = res
                cell = nodes.new("ShaderNodeMath")
                cell.operation = "TRUNC"
                links.new(scaled.outputs[0], cell.inputs[0])
                cells.append(cell.outputs[0])
            total = nodes.new("ShaderNodeMath")
            total.operation = "ADD"
            links.new(cells[0], total.inputs[0])
            links.new(cells[1], total.inputs[1])
            parity = nodes.new("ShaderNodeMath")
            parity.operation = "FLOORED_MODULO"
            links.new(total.outputs[0], parity.inputs[0])
            parity.inputs[1].default_value = 2.0
            mix = nodes.new("ShaderNodeMix")
            mix.data_type = "RGBA"
            links.new(parity.outputs[0], mix.inputs["Factor"])
            mix.inputs[6].default_value = (*texture["off"], 1.0)
            mix.inputs[7].default_value = (*texture["on"], 1.0)
            return mix.outputs[2]
        raise ValueError(f"unknown texture type {kind}")

    def feed(self, nodes, links, texture, socket):
        """Connects a texture to an input: constants as the socket's own value (so Cycles folds
        them and estimates lights' power exactly), others through their nodes."""
        if texture["type"] == "constant":
            socket.default_value = (*texture["value"], 1.0)
        else:
            links.new(self.texture(nodes, links, texture), socket)

    def scalar(self, nodes, links, texture):
        """A scalar socket from a texture description (its first channel)."""
        socket = self.texture(nodes, links, texture)
        split = nodes.new("ShaderNodeSeparateColor")
        links.new(socket, split.inputs[0])
        return split.outputs[0]

    def shader(self, nodes, links, desc):
        """An output shader socket for a BSDF description."""
        kind = desc["type"]
        if kind == "diffuse":
            node = nodes.new("ShaderNodeBsdfDiffuse")
            self.feed(nodes, links, desc["color"], node.inputs["Color"])
            node.inputs["Roughness"].default_value = desc.get("roughness", 0.0)
            return node.outputs[0]
        if kind == "principled":
            node = nodes.new("ShaderNodeBsdfPrincipled")
            self.feed(nodes, links, desc["base_color"], node.inputs["Base Color"])
            for name in ("Metallic", "Roughness", "IOR", "Transmission Weight", "Specular IOR Level",
                         "Coat Weight", "Coat Roughness", "Coat IOR"):
                key = name.lower().replace(" ", "_")
                if key in desc:
                    node.inputs[name].default_value = desc[key]
            if "coat_tint" in desc:
                node.inputs["Coat Tint"].default_value = (*desc["coat_tint"], 1.0)
            node.distribution = desc.get("distribution", "MULTI_GGX")
            return node.outputs[0]
        if kind == "plastic":
            return self.plastic(nodes, links, desc)
        if kind == "conductor":
            node = nodes.new("ShaderNodeBsdfMetallic")
            node.distribution = desc["distribution"]
            node.fresnel_type = "PHYSICAL_CONDUCTOR"
            node.inputs["IOR"].default_value = desc["eta"]
            node.inputs["Extinction"].default_value = desc["k"]
            node.inputs["Roughness"].default_value = desc["roughness"]
            return node.outputs[0]
        if kind == "glass":
            node = nodes.new("ShaderNodeBsdfGlass")
            node.distribution = desc["distribution"]
            self.feed(nodes, links, desc["color"], node.inputs["Color"])
            node.inputs["Roughness"].default_value = desc["roughness"]
            node.inputs["IOR"].default_value = desc["ior"]
            return node.outputs[0]
        if kind == "transparent":
            return nodes.new("ShaderNodeBsdfTransparent").outputs[0]
        if kind == "translucent":
            node = nodes.new("ShaderNodeBsdfTranslucent")
            self.feed(nodes, links, desc["color"], node.inputs["Color"])
            return node.outputs[0]
        if kind == "hair":
            # Chiang et al.'s model with the absorption given directly (per unit fibre radius).
            node = nodes.new("ShaderNodeBsdfHairPrincipled")
            node.model = "CHIANG"
            node.parametrization = "ABSORPTION"
            node.inputs["Absorption Coefficient"].default_value = desc["absorption"]
            node.inputs["Coat"].default_value = 0.0
            for name in ("Roughness", "Radial Roughness", "IOR", "Offset"):
                node.inputs[name].default_value = desc[name.lower().replace(" ", "_")]
            return node.outputs[0]
        if kind == "black":
            node = nodes.new("ShaderNodeBsdfDiffuse")
            node.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
            return node.outputs[0]
        if kind == "mix":
            # Mix Shader: (1 − Fac)·first + Fac·second.
            node = nodes.new("ShaderNodeMixShader")
            links.new(self.scalar(nodes, links, desc["factor"]), node.inputs["Fac"])
            links.new(self.shader(nodes, links, desc["first"]), node.inputs[1])
            links.new(self.shader(nodes, links, desc["second"]), node.inputs[2])
            return node.outputs[0]
        raise ValueError(f"unknown BSDF type {kind}")

    def plastic(self, nodes, links, desc):
        """Tungsten's plastic (PlasticBsdf, RoughPlasticBsdf): the interface's reflection plus a
        Lambertian base seen through the smooth interface,
            (1 - Fi)(1 - Fo) / ior^2 * albedo / (1 - albedo * F_dr) / pi.
        The interface is a Metallic BSDF with the dielectric's Fresnel (its IOR, no extinction:
        exact dielectric reflectance per microfacet, GGX or Beckmann, single scattering). A
        shader sees the view direction but not the light's, so (1 - Fo) becomes its
        cosine-weighted mean ior^2 (1 - F_dr): the base is a Diffuse BSDF of colour
        (1 - Fi) * albedo (1 - F_dr) / (1 - albedo F_dr), Tungsten's directional albedo for every
        view direction. The auxiliary render (view layer property `quintet_aux` = 1) shows the
        albedo itself in the Diffuse Color pass, as Mitsuba's albedo buffer does."""
        ior, internal = desc["ior"], desc["internal_reflectance"]
        interface = nodes.new("ShaderNodeBsdfMetallic")
        interface.distribution = desc["distribution"]
        interface.fresnel_type = "PHYSICAL_CONDUCTOR"
        interface.inputs["IOR"].default_value = (ior, ior, ior)
        interface.inputs["Extinction"].default_value = (0.0, 0.0, 0.0)
        interface.inputs["Roughness"].default_value = desc["roughness"]
        # The Fresnel node uses 1/IOR on back faces: give it 1/ior there, so that both sides
        # are the outside (Tungsten shades two-sided).
        geometry = nodes.new("ShaderNodeNewGeometry")
        side_ior = nodes.new("ShaderNodeMath")
        side_ior.operation = "MULTIPLY_ADD"
        links.new(geometry.outputs["Backfacing"], side_ior.inputs[0])
        side_ior.inputs[1].default_value = 1.0 / ior - ior
        side_ior.inputs[2].default_value = ior
        fresnel = nodes.new("ShaderNodeFresnel")
        links.new(side_ior.outputs[0], fresnel.inputs["IOR"])
        through = nodes.new("ShaderNodeMath")
        through.operation = "MULTIPLY_ADD"  # (1 - Fi)(1 - F_dr) = Fi * (F_dr - 1) + (1 - F_dr)
        links.new(fresnel.outputs[0], through.inputs[0])
        through.inputs[1].default_value = internal - 1.0
        through.inputs[2].default_value = 1.0 - internal
        albedo = self.texture(nodes, links, desc["albedo"])
        bounces = nodes.new("ShaderNodeVectorMath")
        bounces.operation = "MULTIPLY_ADD"  # 1 - albedo * F_dr
        links.new(albedo, bounces.inputs[0])
        bounces.inputs[1].default_value = (-internal, -internal, -internal)
        bounces.inputs[2].default_value = (1.0, 1.0, 1.0)
        base = nodes.new("ShaderNodeVectorMath")
        base.operation = "DIVIDE"
        links.new(albedo, base.inputs[0])
        links.new(bounces.outputs[0], base.inputs[1])
        scaled = nodes.new("ShaderNodeVectorMath")
        scaled.operation = "SCALE"
        links.new(base.outputs[0], scaled.inputs[0])
        links.new(through.outputs[0], scaled.inputs["Scale"])
        aux = nodes.new("ShaderNodeAttribute")
        aux.attribute_type = "VIEW_LAYER"
        aux.attribute_name = "quintet_aux"
        colour = nodes.new("ShaderNodeMix")
        colour.data_type = "RGBA"
        links.new(aux.outputs["Fac"], colour.inputs["Factor"])
        links.new(scaled.outputs[0], colour.inputs[6])
        links.new(albedo, colour.inputs[7])
        diffuse = nodes.new("ShaderNodeBsdfDiffuse")
        links.new(colour.outputs[2], diffuse.inputs["Color"])
        both = nodes.new("ShaderNodeAddShader")
        links.new(interface.outputs[0], both.inputs[0])
        links.new(diffuse.outputs[0], both.inputs[1])
        return both.outputs[0]

    def material(self, desc, emission, surface_class):
        key = json.dumps([desc, emission, surface_class], sort_keys=True)
        if key in self.materials:
            return self.materials[key]
        material = self.bpy.data.materials.new(f"m{len(self.materials)}")
        if emission is not None:
            # Sample the light from its front only, where it emits (see the Backfacing below).
            material.cycles.emission_sampling = "FRONT"
        nodes, links = material.node_tree.nodes, material.node_tree.links
        nodes.clear()
        surface = self.shader(nodes, links, desc["bsdf"])
        geometry = nodes.new("ShaderNodeNewGeometry")
        if emission is not None:
            # Cycles emits from both sides, Tungsten and Mitsuba from the front only: the
            # emission is mixed out on back faces (and lights are sampled from the front only).
            light = nodes.new("ShaderNodeEmission")
            self.feed(nodes, links, emission, light.inputs["Color"])
            light.inputs["Strength"].default_value = 1.0
            front_only = nodes.new("ShaderNodeMixShader")
            links.new(geometry.outputs["Backfacing"], front_only.inputs["Fac"])
            links.new(light.outputs[0], front_only.inputs[1])
            add = nodes.new("ShaderNodeAddShader")
            links.new(surface, add.inputs[0])
            links.new(front_only.outputs[0], add.inputs[1])
            surface = add.outputs[0]
        out = nodes.new("ShaderNodeOutputMaterial")
        out.target = "CYCLES"
        links.new(surface, out.inputs["Surface"])
        # The AOV that carries the primitive id (an object property), the backfacing flag and
        # the surface class (+ 1, so that 0 is no hit).
        ident = nodes.new("ShaderNodeAttribute")
        ident.attribute_type = "OBJECT"
        ident.attribute_name = "quintet_id"
        combine = nodes.new("ShaderNodeCombineXYZ")
        links.new(ident.outputs["Fac"], combine.inputs[0])
        links.new(geometry.outputs["Backfacing"], combine.inputs[1])
        combine.inputs[2].default_value = float(surface_class + 1)
        aov = nodes.new("ShaderNodeOutputAOV")
        aov.aov_name = "quintet"
        links.new(combine.outputs[0], aov.inputs["Color"])
        self.materials[key] = material
        return material

    def mesh(self, path, smooth, materials):
        key = (path, smooth, tuple(materials))
        if key in self.meshes:
            return self.meshes[key]
        np = self.np
        raw = open(path, "rb").read()
        nv, nt, has_normals, has_uvs, has_materials = struct.unpack_from("<5I", raw, 0)
        pos = 20

        def take(dtype, count):
            nonlocal pos
            array = np.frombuffer(raw, dtype=dtype, count=count, offset=pos)
            pos += array.nbytes
            return array

        positions = take("<f4", nv * 3)
        normals = take("<f4", nv * 3).reshape(nv, 3) if has_normals else None
        uvs = take("<f4", nv * 2).reshape(nv, 2) if has_uvs else None
        indices = take("<u4", nt * 3).astype(np.int32)
        slots = take("<u4", nt).astype(np.int32) if has_materials else None
        mesh = self.bpy.data.meshes.new(f"mesh{len(self.meshes)}")
        mesh.vertices.add(nv)
        mesh.vertices.foreach_set("co", positions)
        mesh.loops.add(nt * 3)
        mesh.loops.foreach_set("vertex_index", indices)
        mesh.polygons.add(nt)
        mesh.polygons.foreach_set("loop_start", np.arange(0, nt * 3, 3, dtype=np.int32))
        if uvs is not None:
            layer = mesh.uv_layers.new(name="UVMap")
            layer.data.foreach_set("uv", uvs[indices].astype(np.float32).ravel())
        if slots is not None:
            mesh.polygons.foreach_set("material_index", slots)
        mesh.polygons.foreach_set("use_smooth", np.full(nt, bool(smooth)))
        mesh.update()
        if smooth and normals is not None:
            mesh.normals_split_custom_set_from_vertices(normals)
        for material in materials:
            mesh.materials.append(material)
        self.meshes[key] = mesh
        return mesh


def matrix(Matrix, rows):
    return Matrix([list(r) for r in rows])



def rotated_directions(nodes, links, rows):
    """The world direction turned by the description's 3×3 (`rows`) into the frame a world
    texture looks up (an environment map's, the sky's): the vector, and its z as a value."""
    coords = nodes.new("ShaderNodeTexCoord")
    combine = nodes.new("ShaderNodeCombineXYZ")
    for i, row in enumerate(rows):
        dot = nodes.new("ShaderNodeVectorMath")
        dot.operation = "DOT_PRODUCT"
        links.new(coords.outputs["Generated"], dot.inputs[0])
        dot.inputs[1].default_value = row
        links.new(dot.outputs["Value"], combine.inputs[i])
    return combine.outputs[0], dot.outputs["Value"]

def build(bpy, np, mathutils, description, job):
    """A fresh Blender scene for the description; returns it."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    builder = Builder(bpy, np, mathutils)
    Matrix = mathutils.Matrix
    materials = description["materials"]
    for index, obj in enumerate(description["objects"]):
        slots = [
            builder.material(materials[m], obj.get("emission"), surface_class)
            for m, surface_class in zip(obj["materials"], obj["classes"])
        ]
        mesh = builder.mesh(obj["mesh"], obj["smooth"], slots)
        blender_object = bpy.data.objects.new(f"p{obj['id']:05}_{index}", mesh)
        blender_object.matrix_world = matrix(Matrix, obj["matrix"])
        blender_object["quintet_id"] = float(obj["id"] + 1)
        scene.collection.objects.link(blender_object)
        motion = obj.get("motion")
        if motion:
            # The previous and next poses as keyframes 0 and 2 around frame 1 (the Vector pass).
            for frame, rows in ((0, motion["previous"]), (1, obj["matrix"]), (2, motion["next"])):
                blender_object.matrix_world = matrix(Matrix, rows)
                blender_object.keyframe_insert("location", frame=frame)
                blender_object.keyframe_insert("rotation_euler", frame=frame)
                blender_object.keyframe_insert("scale", frame=frame)
            blender_object.matrix_world = matrix(Matrix, obj["matrix"])
    for index, light in enumerate(description["lights"]):
        if light["type"] == "point":
            data = bpy.data.lights.new(f"light{index}", type="POINT")
            data.shadow_soft_size = 0.0
            strength = light["power"]
        else:  # a sun lamp shining along −towards, with a cone of `angle_deg`
            data = bpy.data.lights.new(f"light{index}", type="SUN")
            data.angle = math.radians(light["angle_deg"])
            strength = light["irradiance"]
        peak = max(strength)
        data.energy = max(peak, 0.0)
        data.color = [c / peak for c in strength] if peak > 0 else (0.0, 0.0, 0.0)
        lamp = bpy.data.objects.new(f"light{index}", data)
        if light["type"] == "point":
            lamp.location = light["position"]
        else:
            lamp.rotation_mode = "QUATERNION"
            lamp.rotation_quaternion = mathutils.Vector(light["direction"]).to_track_quat("Z", "Y")
        scene.collection.objects.link(lamp)
    world = bpy.data.worlds.new("world")
    nodes, links = world.node_tree.nodes, world.node_tree.links
    nodes.clear()
    background = nodes.new("ShaderNodeBackground")
    env = description.get("world")
    if env is None:
        background.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    elif env["type"] == "constant":
        background.inputs["Color"].default_value = (*env["radiance"], 1.0)
    elif env["type"] == "envmap":
        texture = nodes.new("ShaderNodeTexEnvironment")
        texture.image = builder.image({"file": env["file"], "color_space": "Non-Color"})
        links.new(rotated_directions(nodes, links, env["rotation"])[0], texture.inputs["Vector"])
        links.new(texture.outputs["Color"], background.inputs["Color"])
        background.inputs["Strength"].default_value = env["scale"]
    elif env["type"] == "sky":
        sky = nodes.new("ShaderNodeTexSky")
        sky.sky_type = "HOSEK_WILKIE"
        sky.sun_direction = env["sun_direction"]
        sky.turbidity = env["turbidity"]
        sky.ground_albedo = env["ground_albedo"]
        direction, up = rotated_directions(nodes, links, env["rotation"])
        links.new(direction, sky.inputs["Vector"])
        # Tungsten's sky is black below the horizon; Cycles' continues it.
        above = nodes.new("ShaderNodeMath")
        above.operation = "GREATER_THAN"
        above.inputs[1].default_value = 0.0
        links.new(up, above.inputs[0])
        masked = nodes.new("ShaderNodeVectorMath")
        masked.operation = "SCALE"
        links.new(sky.outputs["Color"], masked.inputs[0])
        links.new(above.outputs["Value"], masked.inputs["Scale"])
        links.new(masked.outputs["Vector"], background.inputs["Color"])
        background.inputs["Strength"].default_value = env["strength"]
    out = nodes.new("ShaderNodeOutputWorld")
    links.new(background.outputs[0], out.inputs["Surface"])
    scene.world = world

    cam = description["camera"]
    data = bpy.data.cameras.new("camera")
    data.type = "PERSP"
    data.sensor_fit = "HORIZONTAL"
    # Blender's `angle` stops at 172.8°: set the horizontal fov through lens and sensor width.
    # Blender renders at least 4×4 pixels: a smaller image is rendered with a symmetric border
    # of whole pixels (the fov widened to keep the pixel size) and cropped back afterwards.
    pad_x = max(0, (4 - cam["width"] + 1) // 2)
    pad_y = max(0, (4 - cam["height"] + 1) // 2)
    scene["quintet_pad"] = (pad_x, pad_y)
    half = math.tan(math.radians(cam["fov_x_deg"]) / 2.0) * (cam["width"] + 2 * pad_x) / cam["width"]
    lens = 36.0 / (2.0 * half)
    sensor = 36.0
    if lens < 1.0:
        lens, sensor = 1.0, 2.0 * half
    data.lens, data.sensor_width = lens, sensor
    data.clip_start = max(cam["clip_start"], 1e-6)
    data.clip_end = max(cam["clip_end"], data.clip_start * 2.0)
    thin = cam.get("thin_lens")
    if thin:
        data.dof.use_dof = True
        data.dof.focus_distance = thin["focus_distance"]
        # Cycles: aperture radius = lens[mm]·1e-3 / (2·f-stop).
        data.dof.aperture_fstop = lens * 1e-3 / (2.0 * max(thin["aperture_radius"], 1e-12))
    camera = bpy.data.objects.new("camera", data)
    camera.matrix_world = matrix(Matrix, cam["matrix"])
    scene.collection.objects.link(camera)
    scene.camera = camera

    render = scene.render
    render.engine = "CYCLES"
    render.resolution_x, render.resolution_y = cam["width"] + 2 * pad_x, cam["height"] + 2 * pad_y
    render.resolution_percentage = 100
    render.pixel_aspect_x = render.pixel_aspect_y = 1.0
    render.film_transparent = False
    render.use_compositing = False
    render.use_sequencer = False
    render.use_motion_blur = False
    render.image_settings.media_type = "MULTI_LAYER_IMAGE"
    render.image_settings.file_format = "OPEN_EXR_MULTILAYER"
    render.image_settings.color_depth = "32"
    render.image_settings.exr_codec = "NONE"
    scene.view_settings.view_transform = "Standard"
    cycles = scene.cycles
    cycles.device = DEVICE
    cycles.use_adaptive_sampling = False
    cycles.pixel_filter_type = description["pixel_filter"]["type"]
    cycles.filter_width = description["pixel_filter"]["width"]
    cycles.sample_clamp_direct = 0.0
    cycles.sample_clamp_indirect = 0.0
    cycles.blur_glossy = 0.0
    cycles.light_sampling_threshold = 0.0
    cycles.caustics_reflective = True
    cycles.caustics_refractive = True
    bounces = description["max_bounces"]
    bounces = 1024 if bounces is None else bounces
    for name in ("max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces",
                 "volume_bounces", "transparent_max_bounces"):
        setattr(cycles, name, bounces)
    layer = scene.view_layers[0]
    layer.pass_alpha_threshold = 0.0
    aov = layer.aovs.add()
    aov.name = "quintet"
    aov.type = "COLOR"
    scene.frame_set(1)
    return scene


def render_passes(bpy, np, scene, path):
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    channels = read_exr(np, path)
    os.remove(path)
    pad_x, pad_y = scene["quintet_pad"]
    if pad_x or pad_y:
        height, width = next(iter(channels.values())).shape
        channels = {k: v[pad_y : height - pad_y, pad_x : width - pad_x] for k, v in channels.items()}
    return channels


def render(bpy, np, mathutils, job):
    seconds = {}
    start = time.perf_counter()
    description = job["scene"]
    if os.environ.get("QUINTET_BLENDER_DUMP"):  # for debugging: the job as the worker got it
        with open(os.environ["QUINTET_BLENDER_DUMP"], "w") as f:
            json.dump(job, f)
    scene = build(bpy, np, mathutils, description, job)
    seconds["load"] = time.perf_counter() - start
    width, height = description["camera"]["width"], description["camera"]["height"]
    out_dir = job["out_dir"]
    layer = scene.view_layers[0]
    cycles = scene.cycles
    non_finite = 0
    color = job.get("color")
    if color is not None:
        start = time.perf_counter()
        denoise = job.get("denoise")
        cycles.samples = color["spp"]
        cycles.seed = color["seed"] & 0x7FFFFFFF  # Cycles takes a signed 32-bit seed
        cycles.use_denoising = denoise is not None
        if denoise is not None:
            cycles.denoiser = "OPENIMAGEDENOISE"
            cycles.denoising_input_passes = "RGB_ALBEDO_NORMAL"
            cycles.denoising_prefilter = "ACCURATE"
            cycles.denoising_quality = denoise["quality"].upper()
            layer.cycles.denoising_store_passes = bool(denoise.get("keep_noisy"))
        channels = render_passes(bpy, np, scene, os.path.join(out_dir, "color.exr"))
        pixels = np.stack(pass_of(channels, "Combined", "RGB"), axis=-1)
        non_finite = int(np.count_nonzero(~np.isfinite(pixels).all(axis=2)))
        pixels.astype(np.float32).tofile(os.path.join(out_dir, "color.f32"))
        if denoise is not None and denoise.get("keep_noisy"):
            noisy = np.stack(pass_of(channels, "Noisy Image", "RGB"), axis=-1)
            noisy.astype(np.float32).tofile(os.path.join(out_dir, "noisy.f32"))
        elapsed = time.perf_counter() - start
        seconds["color"] = elapsed
        if denoise is not None:
            seconds["denoise"] = 0.0  # inside Cycles' colour render
        cycles.use_denoising = False
        layer.cycles.denoising_store_passes = False
    if job.get("aux") or job.get("vector"):
        start = time.perf_counter()
        cycles.samples = 1
        cycles.seed = 0
        for name in ("max_bounces", "diffuse_bounces", "glossy_bounces", "transmission_bounces", "volume_bounces"):
            setattr(cycles, name, 0)
        scene.camera.data.dof.use_dof = False
        layer["quintet_aux"] = 1.0  # plastics show their albedo (Builder.plastic)
        layer.use_pass_z = True
        layer.use_pass_normal = True
        layer.use_pass_diffuse_color = True
        layer.use_pass_vector = bool(job.get("vector"))
        channels = render_passes(bpy, np, scene, os.path.join(out_dir, "aux.exr"))
        marker = np.stack(pass_of(channels, "quintet", "RGB"), axis=-1).reshape(-1, 3)
        hit = marker[:, 0] > 0.5
        ids = np.where(hit, np.rint(marker[:, 0]) - 1, 0).astype(np.uint32)
        ids[~hit] = NO_ID
        classes = np.where(hit, np.rint(marker[:, 2]) - 1, ENVIRONMENT).astype(np.uint32)
        depth = pass_of(channels, "Depth", "Z")[0].reshape(-1).astype(np.float32)
        depth[~hit] = np.inf
        normal = np.stack(pass_of(channels, "Normal", "XYZ"), axis=-1).reshape(-1, 3)
        flip = np.where(marker[:, 1] > 0.5, -1.0, 1.0)[:, None]
        normal = (normal * flip).astype(np.float32)
        length = np.linalg.norm(normal, axis=1, keepdims=True)
        normal = np.where(length > 0, normal / np.maximum(length, 1e-30), 0.0).astype(np.float32)
        normal[~hit] = 0.0
        albedo = np.stack(pass_of(channels, "Diffuse Color", "RGB"), axis=-1).reshape(-1, 3).astype(np.float32)
        albedo[~hit] = 0.0
        seconds["aux"] = time.perf_counter() - start
        albedo.tofile(os.path.join(out_dir, "albedo.f32"))
        normal.tofile(os.path.join(out_dir, "normal.f32"))
        depth.tofile(os.path.join(out_dir, "depth.f32"))
        ids.tofile(os.path.join(out_dir, "id.u32"))
        classes.tofile(os.path.join(out_dir, "class.u32"))
        if job.get("vector"):
            vector = np.stack(pass_of(channels, "Vector", "XYZW"), axis=-1).astype(np.float32)
            vector.tofile(os.path.join(out_dir, "vector.f32"))
    return {
        "seconds": seconds,
        "width": width,
        "height": height,
        "non_finite_pixels": non_finite,
    }


DEVICE = "CPU"


def choose_device(bpy):
    """Cycles on a GPU when one is present (OptiX, CUDA, HIP, oneAPI, Metal), else the CPU."""
    global DEVICE
    try:
        prefs = bpy.context.preferences.addons["cycles"].preferences
        for kind in ("OPTIX", "CUDA", "HIP", "ONEAPI", "METAL"):
            try:
                prefs.compute_device_type = kind
            except TypeError:
                continue
            prefs.get_devices()
            gpus = [d for d in prefs.devices if d.type == kind]
            if gpus:
                for d in prefs.devices:
                    d.use = d.type == kind
                DEVICE = "GPU"
                return kind
    except Exception:  # no GPU support compiled in, or none present
        pass
    DEVICE = "CPU"
    return "CPU"


def main():
    from job_loop import claim_protocol, serve

    # Anything Blender or Python prints (Cycles writes progress to the C-level stdout) must not
    # corrupt the replies.
    protocol = claim_protocol()

    import bpy
    import mathutils
    import numpy as np

    if os.environ.get("QUINTET_BLENDER_DEVICE", "").upper() == "CPU":
        device = "CPU"
    else:
        device = choose_device(bpy)
    hello = {"ready": True, "blender": bpy.app.version_string, "device": device}
    serve(protocol, hello, lambda job: render(bpy, np, mathutils, job))


if __name__ == "__main__":
    main()
