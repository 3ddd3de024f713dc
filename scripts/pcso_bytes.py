#!/usr/bin/env python3
"""Where the bytes of .pcso files go: header, records, block maps, stored blocks, depth, padding.

    scripts/pcso_bytes.py FILE.pcso... [--markdown]

Reads the files directly (format/SPEC.md's layout, any 1.x or 2.x file), no build needed.
"""
import struct
import sys

HEADER = struct.Struct("<8sHHIQQQIIIIII4Q3f3f3fIffIIQQQIIQII")
DEPTH = struct.Struct("<QQQ")  # the 24 B 2.2 depth record: offset, size, checksum
FLAG_DEPTH = 1
LEVEL = struct.Struct("<IIIIIfffffQQQ")  # the 64 B 1.0 level record (2.0 appends the node)
LEVEL_2_1 = struct.Struct("<IIIfffffQQQ")  # the 56 B 2.1 record: no plane, level or node
BC4_ENCODING = 5
GROUP_SIZE = 24
BLOCK_SIZE = 8

COLUMNS = ["file", "header", "planes", "level records", "bake info", "nodes", "depth records",
           "records pad", "block maps", "stored blocks", "texels", "depth payload", "payload pad"]


def breakdown(path):
    data = open(path, "rb").read()
    h = HEADER.unpack_from(data, 0)
    (magic, major, minor, header_size, file_size, _ck, records_size, _flags, planes, levels,
     plane_rs, level_rs, bake_rs, planes_off, levels_off, bake_off, payload_off) = h[:17]
    node_count, node_rs, nodes_off, node_planes_off, level_record_count, node_plane_rs = (
        h[29], h[30], h[31], h[32], h[33], h[34])
    depth = (major, minor) >= (2, 2) and (_flags & FLAG_DEPTH) != 0
    depth_off, depth_rs = h[36], h[37]
    records = level_record_count if major >= 2 else planes * levels
    out = dict.fromkeys(COLUMNS[1:], 0)
    out["header"] = header_size
    out["planes"] = planes * plane_rs
    out["level records"] = records * level_rs
    out["bake info"] = bake_rs
    if major >= 2:
        out["nodes"] = node_count * node_rs + node_count * planes * node_plane_rs
    if depth:
        out["depth records"] = records * depth_rs
    out["records pad"] = payload_off - records_size
    payload = 0
    for r in range(records):
        at = levels_off + r * level_rs
        if (major, minor) >= (2, 1):
            f = LEVEL_2_1.unpack_from(data, at)
            width, height, encoding, size = f[0], f[1], f[2], f[9]
        else:
            f = LEVEL.unpack_from(data, at)
            width, height, encoding, size = f[2], f[3], f[4], f[11]
        payload += size
        if encoding == BC4_ENCODING:
            blocks = ((width + 3) // 4) * ((height + 3) // 4)
            groups = (blocks + 63) // 64
            out["block maps"] += groups * GROUP_SIZE
            out["stored blocks"] += size - groups * GROUP_SIZE
        else:
            out["texels"] += size
        if depth:
            d = DEPTH.unpack_from(data, depth_off + r * depth_rs)
            out["depth payload"] += d[1]
            payload += d[1]
    out["payload pad"] = file_size - payload_off - payload
    assert sum(out.values()) == file_size == len(data), path
    out["version"] = f"{major}.{minor}"
    out["total"] = file_size
    return out


def main(argv):
    markdown = "--markdown" in argv
    paths = [a for a in argv if a != "--markdown"]
    if not paths:
        sys.exit(__doc__)
    cols = COLUMNS[1:]
    if markdown:
        print("| " + " | ".join(["file", "format", "total"] + cols[:-1] + [cols[-1]]) + " |")
        print("|---|---|" + "---:|" * (len(cols) + 1))
    for p in paths:
        b = breakdown(p)
        cells = [p.split("/")[-1], b["version"], f"{b['total']:,}"] + [f"{b[c]:,}" for c in cols]
        if markdown:
            print("| " + " | ".join(cells) + " |")
        else:
            print("  ".join(cells))


if __name__ == "__main__":
    main(sys.argv[1:])
