#!/usr/bin/env python3
"""Checks the files written by pcso-make-samples, with nothing but the Python standard library.

    python3 check_sample_assets.py OUTDIR

It is an independent reader, written from the format specifications rather than from the
generator, so a bug the generator shares with the baker's loaders still shows up here:
- OBJ: every index (absolute or negative/relative) is in range when its face is read;
- PLY (ASCII and binary little-endian): the header, exact payload size, index ranges;
- glTF / GLB: asset.version, GLB chunk layout and padding, buffers, bufferViews and accessors in
  range and aligned, POSITION min/max equal to the stored floats, index maxima, unit rotation
  quaternions, node hierarchy without cycles, and the world-space bounds of the scene;
- closed meshes are watertight and wound outwards (every edge used once in each direction,
  positive volume).
Prints one line per asset and exits non-zero on the first problem.
"""

import base64
import json
import math
import os
import struct
import sys


class CheckError(Exception):
    pass


def require(condition, message):
    if not condition:
        raise CheckError(message)


# ----- Mesh properties -----------------------------------------------------------------------


def bounds(points):
    return ([min(p[k] for p in points) for k in range(3)],
            [max(p[k] for p in points) for k in range(3)])


def fmt_bounds(box):
    lo, hi = box
    return "[" + ", ".join(f"{a:.3f}..{b:.3f}" for a, b in zip(lo, hi)) + "]"


def check_closed(name, positions, triangles):
    """Every directed edge once and its reverse once: closed, manifold, consistently wound."""
    edges = {}
    for t in triangles:
        for a, b in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
            require((a, b) not in edges, f"{name}: edge {a}->{b} used twice in one direction")
            edges[(a, b)] = True
    for a, b in edges:
        require((b, a) in edges, f"{name}: edge {a}->{b} has no opposite (mesh not closed)")
    volume = 0.0
    for a, b, c in triangles:
        pa, pb, pc = positions[a], positions[b], positions[c]
        volume += (pa[0] * (pb[1] * pc[2] - pb[2] * pc[1]) - pa[1] * (pb[0] * pc[2] - pb[2] * pc[0])
                   + pa[2] * (pb[0] * pc[1] - pb[1] * pc[0])) / 6.0
    require(volume > 0, f"{name}: volume {volume} is not positive (faces wound inwards)")
    return volume


def fan(face):
    return [(face[0], face[k], face[k + 1]) for k in range(1, len(face) - 1)]


# ----- OBJ -----------------------------------------------------------------------------------


def check_obj(path):
    positions, absolute_faces, relative_faces = [], [], []
    with open(path, "r", encoding="ascii") as f:
        for line_number, line in enumerate(f, 1):
            words = line.split()
            if not words or words[0].startswith("#"):
                continue
            where = f"{os.path.basename(path)}:{line_number}"
            if words[0] == "v":
                require(len(words) == 4, f"{where}: v wants 3 coordinates")
                positions.append(tuple(float(w) for w in words[1:]))
            elif words[0] == "f":
                require(len(words) >= 4, f"{where}: a face needs 3 corners")
                raw = [int(w.split("/")[0]) for w in words[1:]]
                require(all(i != 0 for i in raw), f"{where}: index 0")
                require(all(i > 0 for i in raw) or all(i < 0 for i in raw),
                        f"{where}: mixes absolute and relative indices")
                face = [i - 1 if i > 0 else len(positions) + i for i in raw]
                require(all(0 <= i < len(positions) for i in face),
                        f"{where}: index out of range ({len(positions)} vertices so far)")
                require(len(set(face)) == len(face), f"{where}: repeated corner")
                (relative_faces if raw[0] < 0 else absolute_faces).append(face)
            else:
                raise CheckError(f"{where}: unexpected record '{words[0]}'")
    faces = absolute_faces + relative_faces
    require(faces, f"{path}: no faces")
    sizes = {}
    for face in faces:
        sizes[len(face)] = sizes.get(len(face), 0) + 1
    triangles = sum(len(face) - 2 for face in faces)
    notes = [f"faces by corner count {dict(sorted(sizes.items()))}",
             f"{len(relative_faces)} with relative indices"]
    return positions, absolute_faces, relative_faces, triangles, notes


# ----- PLY -----------------------------------------------------------------------------------


def check_ply(path):
    data = open(path, "rb").read()
    end = data.find(b"end_header\n")
    require(data.startswith(b"ply\n") and end > 0, f"{path}: not a PLY file")
    header = data[:end].decode("ascii").split("\n")
    body = data[end + len(b"end_header\n"):]
    fmt = header[1].split()
    require(fmt[0] == "format" and fmt[2] == "1.0", f"{path}: bad format line")
    lines = [line for line in header[2:] if line and not line.startswith("comment")]
    expected = ["element vertex", "property float x", "property float y", "property float z",
                "element face", "property list uchar int vertex_indices"]
    require(len(lines) == 6 and all(line.startswith(e) for line, e in zip(lines, expected)),
            f"{path}: unexpected header {lines}")
    vertex_count, face_count = int(lines[0].split()[2]), int(lines[4].split()[2])
    positions, faces = [], []
    if fmt[1] == "binary_little_endian":
        offset = 12 * vertex_count
        require(len(body) >= offset, f"{path}: vertex data truncated")
        positions = [struct.unpack_from("<3f", body, 12 * i) for i in range(vertex_count)]
        for _ in range(face_count):
            require(offset < len(body), f"{path}: face data truncated")
            n = body[offset]
            faces.append(list(struct.unpack_from(f"<{n}i", body, offset + 1)))
            offset += 1 + 4 * n
        require(offset == len(body), f"{path}: {len(body) - offset} bytes after the faces")
    elif fmt[1] == "ascii":
        rows = body.decode("ascii").strip().split("\n")
        require(len(rows) == vertex_count + face_count, f"{path}: {len(rows)} rows")
        positions = [tuple(float(w) for w in row.split()) for row in rows[:vertex_count]]
        for row in rows[vertex_count:]:
            values = [int(w) for w in row.split()]
            require(values[0] == len(values) - 1, f"{path}: face row '{row}'")
            faces.append(values[1:])
    else:
        raise CheckError(f"{path}: format {fmt[1]}")
    for face in faces:
        require(all(0 <= i < vertex_count for i in face), f"{path}: index out of range {face}")
    return positions, faces, fmt[1]


# ----- glTF / GLB ----------------------------------------------------------------------------

COMPONENTS = {5121: ("B", 1), 5123: ("H", 2), 5125: ("I", 4), 5126: ("f", 4)}
TYPE_SIZES = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}


def read_glb(path):
    data = open(path, "rb").read()
    require(len(data) >= 20, f"{path}: shorter than a GLB header")
    magic, version, length = struct.unpack_from("<III", data, 0)
    require(magic == 0x46546C67 and version == 2, f"{path}: bad GLB magic or version")
    require(length == len(data), f"{path}: header length {length}, file size {len(data)}")
    chunks, offset = [], 12
    while offset < len(data):
        require(offset + 8 <= len(data), f"{path}: chunk header truncated at {offset}")
        chunk_length, chunk_type = struct.unpack_from("<II", data, offset)
        require(chunk_length % 4 == 0, f"{path}: chunk length {chunk_length} not 4-aligned")
        require(offset + 8 + chunk_length <= len(data), f"{path}: chunk past the end")
        chunks.append((chunk_type, data[offset + 8:offset + 8 + chunk_length]))
        offset += 8 + chunk_length
    require(chunks and chunks[0][0] == 0x4E4F534A, f"{path}: first chunk is not JSON")
    text = chunks[0][1].decode("utf-8")
    require(text == text.rstrip(" ") + " " * (len(text) - len(text.rstrip(" "))),
            f"{path}: JSON chunk padding is not spaces")
    doc = json.loads(text)
    require(len(chunks) == 2 and chunks[1][0] == 0x004E4942, f"{path}: second chunk is not BIN")
    bin_chunk = chunks[1][1]
    declared = doc["buffers"][0]["byteLength"]
    require("uri" not in doc["buffers"][0], f"{path}: GLB buffer 0 has a uri")
    require(declared <= len(bin_chunk) <= declared + 3, f"{path}: BIN chunk size vs byteLength")
    require(all(b == 0 for b in bin_chunk[declared:]), f"{path}: BIN padding is not zeros")
    return doc, [bin_chunk[:declared]]


def read_gltf(path):
    doc = json.load(open(path, "r", encoding="utf-8"))
    buffers = []
    for buffer in doc["buffers"]:
        prefix = "data:application/octet-stream;base64,"
        require(buffer["uri"].startswith(prefix), f"{path}: buffer is not an embedded data URI")
        payload = base64.b64decode(buffer["uri"][len(prefix):], validate=True)
        require(len(payload) == buffer["byteLength"], f"{path}: data URI decodes to "
                f"{len(payload)} B, byteLength says {buffer['byteLength']}")
        buffers.append(payload)
    return doc, buffers


def read_accessor(name, doc, buffers, index):
    accessor = doc["accessors"][index]
    view = doc["bufferViews"][accessor["bufferView"]]
    buffer = buffers[view["buffer"]]
    require(view.get("byteOffset", 0) + view["byteLength"] <= len(buffer),
            f"{name}: bufferView {accessor['bufferView']} ends past its buffer")
    require(accessor["componentType"] in (5126, 5125, 5123), f"{name}: componentType")
    code, size = COMPONENTS[accessor["componentType"]]
    width = TYPE_SIZES[accessor["type"]]
    element = size * width
    stride = view.get("byteStride", element)
    if "byteStride" in view:
        require(element <= stride <= 252 and stride % 4 == 0, f"{name}: byteStride {stride}")
    start = view.get("byteOffset", 0) + accessor.get("byteOffset", 0)
    require(start % size == 0, f"{name}: accessor {index} misaligned")
    count = accessor["count"]
    require(accessor.get("byteOffset", 0) + (count - 1) * stride + element <= view["byteLength"],
            f"{name}: accessor {index} ends past its bufferView")
    return [struct.unpack_from("<" + code * width, buffer, start + i * stride)
            for i in range(count)]


def mat_mul(a, b):  # 4x4 row-major
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def node_matrix(name, node):
    if "matrix" in node:
        require(not any(k in node for k in ("translation", "rotation", "scale")),
                f"{name}: node has both matrix and TRS")
        m = node["matrix"]
        require(len(m) == 16, f"{name}: matrix needs 16 values")
        return [[m[c * 4 + r] for c in range(4)] for r in range(4)]  # column-major in glTF
    tx, ty, tz = node.get("translation", [0, 0, 0])
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    require(abs(x * x + y * y + z * z + w * w - 1) < 1e-6, f"{name}: rotation is not unit")
    sx, sy, sz = node.get("scale", [1, 1, 1])
    r = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    s = (sx, sy, sz)
    return [[r[i][0] * s[0], r[i][1] * s[1], r[i][2] * s[2], (tx, ty, tz)[i]] for i in range(3)] + \
        [[0, 0, 0, 1]]


def check_gltf_document(path, doc, buffers):
    name = os.path.basename(path)
    require(doc["asset"]["version"] == "2.0", f"{name}: asset.version")
    meshes = []
    for mesh_index, mesh in enumerate(doc["meshes"]):
        for primitive in mesh["primitives"]:
            require(primitive.get("mode", 4) == 4, f"{name}: mode is not TRIANGLES")
            position_index = primitive["attributes"]["POSITION"]
            positions = read_accessor(name, doc, buffers, position_index)
            accessor = doc["accessors"][position_index]
            lo, hi = bounds(positions)
            require(accessor.get("min") == lo and accessor.get("max") == hi,
                    f"{name}: POSITION min/max {accessor.get('min')} {accessor.get('max')} "
                    f"differ from the data {lo} {hi}")
            if "NORMAL" in primitive["attributes"]:
                normals = read_accessor(name, doc, buffers, primitive["attributes"]["NORMAL"])
                require(all(abs(math.hypot(*n) - 1) < 1e-5 for n in normals),
                        f"{name}: a normal is not unit length")
            indices = [i[0] for i in read_accessor(name, doc, buffers, primitive["indices"])]
            require(len(indices) % 3 == 0, f"{name}: index count not a multiple of 3")
            require(max(indices) < len(positions), f"{name}: index {max(indices)} out of range")
            triangles = [tuple(indices[i:i + 3]) for i in range(0, len(indices), 3)]
            check_closed(f"{name} mesh {mesh_index}", positions, triangles)
            meshes.append((mesh_index, positions, triangles))
    # Walk the default scene; a node reached twice would be a cycle or a shared subtree.
    seen, instances, world = set(), [], []
    stack = [(n, [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
             for n in doc["scenes"][doc.get("scene", 0)]["nodes"]]
    while stack:
        index, parent = stack.pop()
        require(index not in seen, f"{name}: node {index} reached twice")
        seen.add(index)
        node = doc["nodes"][index]
        matrix = mat_mul(parent, node_matrix(f"{name} node {index}", node))
        if "mesh" in node:
            instances.append(index)
            for mesh_index, positions, _ in meshes:
                if mesh_index == node["mesh"]:
                    world += [tuple(sum(matrix[r][c] * (p + (1,))[c] for c in range(4))
                                    for r in range(3)) for p in positions]
        stack += [(child, matrix) for child in node.get("children", [])]
    triangles = sum(len(t) for m, _, t in meshes for i in instances if doc["nodes"][i]["mesh"] == m)
    return triangles, [f"{len(doc['meshes'])} mesh(es), {len(instances)} instance(s)",
                       f"world bounds {fmt_bounds(bounds(world))}"]


# ----- Driver --------------------------------------------------------------------------------


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    try:
        report = []

        positions, wood, leaves, triangles, notes = check_obj(os.path.join(out, "tree.obj"))
        box = bounds(positions)
        require(abs(box[1][1] - 4.0) < 1e-3 and box[0][1] >= -1e-6,
                f"tree.obj: height range {box[0][1]}..{box[1][1]}, want 0..4")
        check_closed("tree.obj wood", positions, [t for f in wood for t in fan(f)])
        report.append(("tree.obj", triangles, notes + [f"bounds {fmt_bounds(box)}"]))

        positions, absolute, relative, triangles, notes = check_obj(
            os.path.join(out, "leafcard.obj"))
        require(triangles == 2 and len(positions) == 4, "leafcard.obj: not a single quad")
        report.append(("leafcard.obj", triangles, [f"bounds {fmt_bounds(bounds(positions))}"]))

        for file, want_format in (("fence.ply", "binary_little_endian"), ("pillar.ply", "ascii")):
            positions, faces, fmt = check_ply(os.path.join(out, file))
            require(fmt == want_format, f"{file}: format {fmt}, want {want_format}")
            check_closed(file, positions, [t for f in faces for t in fan(f)])
            report.append((file, sum(len(f) - 2 for f in faces),
                           [fmt, f"bounds {fmt_bounds(bounds(positions))}"]))

        for file, reader in (("blob.gltf", read_gltf), ("rocks.glb", read_glb)):
            path = os.path.join(out, file)
            doc, buffers = reader(path)
            triangles, notes = check_gltf_document(path, doc, buffers)
            report.append((file, triangles, notes))
    except (CheckError, OSError, ValueError, KeyError, IndexError, struct.error) as e:
        sys.exit(f"check failed: {e}")
    for file, triangles, notes in report:
        print(f"ok {file:13s} {triangles:7d} triangles; " + "; ".join(notes))


if __name__ == "__main__":
    main()
