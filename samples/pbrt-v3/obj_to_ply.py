#!/usr/bin/env python3
"""Converts a Wavefront OBJ mesh to a binary PLY that pbrt-v3's "plymesh" reads.

    obj_to_ply.py IN.obj OUT.ply

Keeps positions and faces only; polygons are fan-triangulated (OBJ polygons of the sample
assets are convex), negative (relative) indices are resolved. Standard library only.
"""
import struct
import sys


def read_obj(path):
    vertices, triangles = [], []
    with open(path, encoding="utf-8") as f:
        for number, line in enumerate(f, 1):
            fields = line.split()
            if not fields:
                continue
            if fields[0] == "v":
                vertices.append(tuple(float(x) for x in fields[1:4]))
            elif fields[0] == "f":
                face = []
                for token in fields[1:]:
                    i = int(token.split("/")[0])
                    i = i - 1 if i > 0 else len(vertices) + i
                    if not 0 <= i < len(vertices):
                        sys.exit(f"{path}:{number}: vertex index {token} out of range")
                    face.append(i)
                if len(face) < 3:
                    sys.exit(f"{path}:{number}: a face needs 3 vertices, has {len(face)}")
                triangles.extend((face[0], face[k], face[k + 1]) for k in range(1, len(face) - 1))
    return vertices, triangles


def write_ply(path, vertices, triangles):
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(vertices)}\nproperty float x\nproperty float y\nproperty float z\n"
        f"element face {len(triangles)}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        f.write(b"".join(struct.pack("<3f", *v) for v in vertices))
        f.write(b"".join(struct.pack("<B3i", 3, *t) for t in triangles))


def main():
    if len(sys.argv) != 3:
        sys.exit(f"usage: {sys.argv[0]} IN.obj OUT.ply")
    vertices, triangles = read_obj(sys.argv[1])
    write_ply(sys.argv[2], vertices, triangles)
    print(f"{sys.argv[2]}: {len(vertices)} vertices, {len(triangles)} triangles")


if __name__ == "__main__":
    main()
