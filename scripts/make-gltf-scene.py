#!/usr/bin/env python3
"""Writes scenes/gltf/glass.gltf: a glTF 2.0 scene made for whitted's tests, with
embedded base64 buffers and image, a perspective camera, a KHR_lights_punctual point
light, a checkerboard floor (a base colour texture), a glass icosphere
(KHR_materials_transmission, KHR_materials_ior) and a gold metal box. Standard library only.

    python3 scripts/make-gltf-scene.py
"""

import base64
import json
import math
import struct
import zlib


def png(width, height, rgb_rows):
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    raw = b"".join(b"\0" + bytes(row) for row in rgb_rows)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")


def icosphere(levels):
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    v = [tuple(c / math.sqrt(sum(x * x for x in p)) for c in p) for p in v]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8),
         (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(levels):
        mid = {}
        def m(a, b):
            key = (min(a, b), max(a, b))
            if key not in mid:
                p = [(v[a][i] + v[b][i]) / 2 for i in range(3)]
                n = math.sqrt(sum(x * x for x in p))
                v.append(tuple(x / n for x in p))
                mid[key] = len(v) - 1
            return mid[key]
        nf = []
        for a, b, c in f:
            ab, bc, ca = m(a, b), m(b, c), m(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    return v, f


def cube():
    v, f, n = [], [], []
    for axis in range(3):
        for sign in (-1, 1):
            normal = [0, 0, 0]
            normal[axis] = sign
            u, w = [(axis + 1) % 3, (axis + 2) % 3]
            base = len(v)
            for a, b in [(-1, -1), (1, -1), (1, 1), (-1, 1)]:
                p = [0, 0, 0]
                p[axis], p[u], p[w] = sign, a, b
                v.append(tuple(p))
                n.append(tuple(normal))
            f += [(base, base + 1, base + 2), (base, base + 2, base + 3)] if sign > 0 else [(base, base + 2, base + 1), (base, base + 3, base + 2)]
    return v, n, f


buffer = bytearray()
views, accessors = [], []


def add(data, kind, count, ctype, target, minmax=None):
    while len(buffer) % 4:
        buffer.append(0)
    views.append({"buffer": 0, "byteOffset": len(buffer), "byteLength": len(data), "target": target})
    buffer.extend(data)
    acc = {"bufferView": len(views) - 1, "componentType": ctype, "count": count, "type": kind}
    if minmax:
        acc["min"], acc["max"] = minmax
    accessors.append(acc)
    return len(accessors) - 1


def mesh_accessors(positions, normals, faces, uvs=None):
    pos = add(b"".join(struct.pack("<3f", *p) for p in positions), "VEC3", len(positions), 5126, 34962,
              ([min(p[i] for p in positions) for i in range(3)], [max(p[i] for p in positions) for i in range(3)]))
    nor = add(b"".join(struct.pack("<3f", *p) for p in normals), "VEC3", len(normals), 5126, 34962)
    attrs = {"POSITION": pos, "NORMAL": nor}
    if uvs:
        attrs["TEXCOORD_0"] = add(b"".join(struct.pack("<2f", *p) for p in uvs), "VEC2", len(uvs), 5126, 34962)
    idx = add(b"".join(struct.pack("<3H", *t) for t in faces), "SCALAR", 3 * len(faces), 5123, 34963)
    return attrs, idx


floor_attrs, floor_idx = mesh_accessors([(-4, 0, -4), (4, 0, -4), (4, 0, 4), (-4, 0, 4)], [(0, 1, 0)] * 4, [(0, 2, 1), (0, 3, 2)],
                                        [(0, 0), (4, 0), (4, 4), (0, 4)])
sv, sf = icosphere(3)
sphere_attrs, sphere_idx = mesh_accessors(sv, sv, sf)
cv, cn, cf = cube()
cube_attrs, cube_idx = mesh_accessors(cv, cn, cf)

checker = png(64, 64, [[c for x in range(64) for c in ((230, 230, 220) if (x // 32 + y // 32) % 2 == 0 else (40, 60, 140))] for y in range(64)])

doc = {
    "asset": {"version": "2.0", "generator": "whitted scripts/make-gltf-scene.py"},
    "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_transmission", "KHR_materials_ior"],
    "extensions": {"KHR_lights_punctual": {"lights": [{"type": "point", "color": [1.0, 0.95, 0.85], "intensity": 120.0}]}},
    "scene": 0,
    "scenes": [{"nodes": [0, 1, 2, 3, 4]}],
    "nodes": [
        {"name": "camera", "camera": 0, "translation": [0.0, 2.2, 6.0], "rotation": [-0.1736482, 0.0, 0.0, 0.9848078]},
        {"name": "light", "translation": [-3.0, 5.0, 3.0], "extensions": {"KHR_lights_punctual": {"light": 0}}},
        {"name": "floor", "mesh": 0},
        {"name": "glass ball", "mesh": 1, "translation": [0.8, 1.0, 0.5]},
        {"name": "gold box", "mesh": 2, "translation": [-1.6, 0.6, -0.8], "rotation": [0.0, 0.3826834, 0.0, 0.9238795], "scale": [0.6, 0.6, 0.6]},
    ],
    "cameras": [{"type": "perspective", "perspective": {"yfov": 0.7, "aspectRatio": 1.5, "znear": 0.1}}],
    "meshes": [
        {"primitives": [{"attributes": floor_attrs, "indices": floor_idx, "material": 0}]},
        {"primitives": [{"attributes": sphere_attrs, "indices": sphere_idx, "material": 1}]},
        {"primitives": [{"attributes": cube_attrs, "indices": cube_idx, "material": 2}]},
    ],
    "materials": [
        {"name": "checks", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0.0, "roughnessFactor": 0.9}},
        {"name": "glass", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0, "roughnessFactor": 0.05},
         "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}, "KHR_materials_ior": {"ior": 1.5}}},
        {"name": "gold", "pbrMetallicRoughness": {"baseColorFactor": [1.0, 0.77, 0.34, 1], "metallicFactor": 1.0, "roughnessFactor": 0.2}},
    ],
    "textures": [{"source": 0, "sampler": 0}],
    "samplers": [{"magFilter": 9728, "minFilter": 9728}],
    "images": [{"uri": "data:image/png;base64," + base64.b64encode(checker).decode()}],
    "accessors": accessors,
    "bufferViews": views,
    "buffers": [{"byteLength": len(buffer), "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(buffer)).decode()}],
}

with open("scenes/gltf/glass.gltf", "w") as f:
    json.dump(doc, f, indent=1)
print("wrote scenes/gltf/glass.gltf:", len(sf), "sphere triangles")
