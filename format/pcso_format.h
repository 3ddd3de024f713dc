/*
 * pcso_format.h -- the on-disk structs of the .pcso impostor format, versions 1.0, 2.0, 2.1
 * and 2.2.
 *
 * This header is the contract between producers (the baker in tools/) and readers
 * (libimpostor/). It holds plain-old-data records only; the prose lives in
 * format/SPEC.md. Every field of every record has a static assertion on its offset, so a
 * change to the layout cannot go unnoticed: it bumps PCSO_VERSION_MAJOR (an incompatible
 * change) or PCSO_VERSION_MINOR (a field taken from reserved space) and adds a golden file
 * under tests/golden/.
 *
 * All integers and floats are little-endian; floats are IEEE-754 binary32. Offsets are
 * absolute byte offsets from the start of the file, never pointers.
 *
 * Memory map of a 2.0 file with P planes, N nodes and R = sum over nodes of P * (level_end -
 * level_begin) level records (a 1.0 file has no node or node-plane records, and R = P * L
 * level records of 64 B; a 2.1 file has the 2.0 layout with level records of 56 B,
 * pcso_level_record2_1, and payloads packed on multiples of 8 B, in record order; a 2.2 file
 * is a 2.1 file that may carry a depth channel: PCSO_FLAG_DEPTH, a pcso_depth_record per
 * level record after the node-plane records, and each depth payload right after its level's
 * coverage payload):
 *
 *   0x0000  +----------------------------------+
 *           | pcso_file_header      (256 B)    |  magic, versions, counts, offsets, bbox,
 *           |                                  |  kernel rule, records checksum
 *   0x0100  +----------------------------------+
 *           | pcso_plane_record[P]  (64 B each)|  normal, in-plane axes (shared by all nodes)
 *           +----------------------------------+
 *           | pcso_level_record2[R] (80 B each)|  node-major, then plane-major: node n's
 *           |                                  |  plane p level l at first_level_record +
 *           |                                  |  p * (level_end - level_begin) +
 *           |                                  |  (l - level_begin); size, encoding,
 *           |                                  |  texel->world mapping, blur radius, payload
 *           +----------------------------------+
 *           | pcso_bake_info        (512 B)    |  source name and hash, triangle counts,
 *           |                                  |  bake settings, tool version
 *           +----------------------------------+
 *           | pcso_node_record[N]   (128 B each)|  box, centre, children, level range,
 *           |                                  |  cut-over radius, first level record
 *           +----------------------------------+
 *           | pcso_node_plane_record[N*P] (8 B)|  covered area of node n, plane p at n*P+p
 *           +----------------------------------+  (2.2: and the depth range)
 *           | pcso_depth_record[R] (24 B each) |  2.2 with PCSO_FLAG_DEPTH: depth payloads
 *           +----------------------------------+  <- records_size (end of checksummed part)
 *           | zero padding to 64 B             |
 *           +----------------------------------+  <- payload_offset (multiple of 64; 2.1: 8)
 *           | level payload (record 0)         |  texels, row-major (BC4: block map and
 *           | (2.2: its depth payload)         |  blocks, below), each payload starts
 *           | zero padding to 64 B (2.1: 8 B)  |  on a multiple of 64 bytes (2.1: 8)
 *           | level payload (record 1)         |
 *           | ...                              |
 *           +----------------------------------+  <- file_size
 *
 * Checksums are XXH64 (seed 0). records_checksum covers bytes [0, records_size) with the
 * eight bytes of the records_checksum field read as zero; readers check it on every open.
 * Each level's payload_checksum covers its payload_size bytes; readers check those on
 * request (libimpostor's IMP_OPEN_VERIFY_PAYLOADS, `pcso verify`).
 */
#ifndef PCSO_FORMAT_H
#define PCSO_FORMAT_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
#define PCSO_STATIC_ASSERT(cond, msg) static_assert(cond, msg)
extern "C" {
#else
#define PCSO_STATIC_ASSERT(cond, msg) _Static_assert(cond, msg)
#endif

/* "\x89PCSO\r\n\x1a": a high byte catches 7-bit transfers, CR LF catches line-ending
 * conversion in either direction, ^Z stops a DOS `type`. */
#define PCSO_MAGIC_SIZE 8
#define PCSO_MAGIC "\x89PCSO\r\n\x1a"

#define PCSO_VERSION_MAJOR 2 /* file ABI: readers refuse a newer major */
#define PCSO_VERSION_MINOR \
  2 /* additive: fields taken from reserved space (2.1: packing, 2.2: depth) */
/* The newest minor of each major this header describes (1.0 is still read and written). */
#define PCSO_VERSION_1_MINOR 0
#define PCSO_VERSION_2_MINOR 2
/* The minor of a 2.x file without depth: the baker writes 2.1 unless the file holds depth. */
#define PCSO_VERSION_2_MINOR_NO_DEPTH 1

/* Header flags (2.2; 0 before). */
#define PCSO_FLAG_DEPTH 1u /* the file has a depth channel: depth records, depth payloads */
#define PCSO_KNOWN_FLAGS PCSO_FLAG_DEPTH

/* The finest level of the pyramid that a 2.2 baker gives a depth channel (the runtime's
 * depth reads start there). */
#define PCSO_DEPTH_LEVEL_BEGIN 3

/* Payload alignment. 1.0 and 2.0 files start every payload on a multiple of 64; 2.1 files on a
 * multiple of 8 (BC4 blocks and groups are 8-byte units, and readers load through memcpy), so
 * a reader accepts any multiple of PCSO_ALIGNMENT_2_1 in every version. */
#define PCSO_ALIGNMENT 64
#define PCSO_ALIGNMENT_2_1 8

/* A reader blends a node's answer with its children's product for footprint radii in
 * [PCSO_CUTOVER_BAND * cutover_radius, cutover_radius], so a producer keeps an interior
 * node's levels down to that lower radius. */
#define PCSO_CUTOVER_BAND 0.5

#define PCSO_SOURCE_NAME_SIZE 256
#define PCSO_TOOL_VERSION_SIZE 32

/* Texel encodings. Value ranges are coverage in [0, 1]. */
enum pcso_encoding {
  PCSO_ENCODING_UNORM8 = 1,  /* uint8,  value = q / 255 */
  PCSO_ENCODING_UNORM16 = 2, /* uint16, value = q / 65535 */
  PCSO_ENCODING_HALF = 3,    /* IEEE-754 binary16 */
  PCSO_ENCODING_FLOAT = 4,   /* IEEE-754 binary32 */
  PCSO_ENCODING_BC4 = 5      /* 4 x 4 BC4 blocks, uniform blocks elided: see below */
};

/* The blur kernel rule, recorded so readers and tools can reproduce the pyramid.
 * PCSO_KERNEL_GAUSS_POW2: level i >= 1 blurs level 0 with a truncated, normalised Gaussian
 * of radius R_i = 2^(i-1) level-0 texels (support (2^i + 1) texels) and standard deviation
 * sigma_i = sigma_scale * R_i; level i's texels are 2^max(0, i-2) level-0 texels wide. */
enum pcso_kernel_rule { PCSO_KERNEL_GAUSS_POW2 = 1 };

typedef struct pcso_file_header {
  uint8_t magic[PCSO_MAGIC_SIZE]; /* PCSO_MAGIC */
  uint16_t version_major;         /* PCSO_VERSION_MAJOR */
  uint16_t version_minor;         /* PCSO_VERSION_MINOR */
  uint32_t header_size;           /* sizeof(pcso_file_header); may grow in a minor */
  uint64_t file_size;             /* total bytes; must equal the real size */
  uint64_t records_checksum;      /* XXH64 of [0, records_size), this field as zero */
  uint64_t records_size;          /* end of the last record */
  uint32_t flags;                 /* 0 */
  uint32_t plane_count;           /* P >= 1 */
  uint32_t level_count;           /* L >= 1: levels per plane (1.0); in 2.0 every node's
                                     level range lies inside [0, L] */
  uint32_t plane_record_size;     /* sizeof(pcso_plane_record) or larger */
  uint32_t level_record_size;     /* sizeof(pcso_level_record) or larger */
  uint32_t bake_info_size;        /* sizeof(pcso_bake_info) or larger */
  uint64_t planes_offset;         /* pcso_plane_record[P] */
  uint64_t levels_offset;         /* 1.0: pcso_level_record[P*L], plane-major;
                                     2.0: pcso_level_record2[level_record_count] */
  uint64_t bake_info_offset;      /* pcso_bake_info */
  uint64_t payload_offset;        /* first payload byte, multiple of PCSO_ALIGNMENT (2.1: _2_1) */
  float bbox_min[3];              /* object-space bounding box of the mesh (2.0: node 0's) */
  float bbox_max[3];
  float center[3];           /* where the planes pass (the bbox centre; 2.0: node 0's) */
  uint32_t kernel_rule;      /* enum pcso_kernel_rule */
  float sigma_scale;         /* sigma_i = sigma_scale * R_i */
  float covering_similarity; /* min over directions d of max_j |dot(d, n_j)| */
  /* 2.0, taken from the reserved space of 1.0 (all zero in a 1.0 file): */
  uint32_t node_count;             /* N >= 1 */
  uint32_t node_record_size;       /* sizeof(pcso_node_record) or larger */
  uint64_t nodes_offset;           /* pcso_node_record[N] */
  uint64_t node_planes_offset;     /* pcso_node_plane_record[N*P], node-major */
  uint64_t level_record_count;     /* R: sum over nodes of P * (level_end - level_begin) */
  uint32_t node_plane_record_size; /* sizeof(pcso_node_plane_record) or larger */
  uint32_t reserved0;
  /* 2.2, taken from reserved space (all zero without PCSO_FLAG_DEPTH): */
  uint64_t depth_records_offset; /* pcso_depth_record[level_record_count], as the level records */
  uint32_t depth_record_size;    /* sizeof(pcso_depth_record) or larger */
  uint32_t depth_level_begin;    /* levels >= this (pyramid index) have depth; <= level_count */
  uint64_t reserved[7];
} pcso_file_header;

typedef struct pcso_plane_record {
  float normal[3];    /* unit normal; the plane serves n and -n */
  float axis_u[3];    /* unit in-plane axis, texel columns grow along it */
  float axis_v[3];    /* unit in-plane axis = cross(normal, axis_u), rows grow along it */
  float covered_area; /* world units^2: integral of level-0 coverage over the plane
                         (2.0: node 0's, equal to its node-plane record's) */
  uint32_t reserved[6];
} pcso_plane_record;

typedef struct pcso_level_record {
  uint32_t plane;            /* index of the plane this level belongs to */
  uint32_t level;            /* 0 = silhouette, i >= 1 blurred */
  uint32_t width;            /* texels along axis_u */
  uint32_t height;           /* texels along axis_v */
  uint32_t encoding;         /* enum pcso_encoding */
  float origin_u;            /* plane coordinates (relative to center) of the outer */
  float origin_v;            /*   corner of texel (0, 0) */
  float texel_size;          /* world units per texel, square texels */
  float blur_radius;         /* world units: R_i * level0_texel_size, 0 at level 0 */
  float sigma;               /* world units: sigma_scale * blur_radius */
  uint64_t payload_offset;   /* absolute, multiple of PCSO_ALIGNMENT (2.1: PCSO_ALIGNMENT_2_1) */
  uint64_t payload_size;     /* width * height * bytes per texel; BC4: see below */
  uint64_t payload_checksum; /* XXH64 of the payload bytes */
} pcso_level_record;

/* A 2.0 level record: the 1.0 fields, then the node it belongs to. `base.level` is the
 * level's index in the full pyramid (blur radius R_level), not its rank in the node's range. */
typedef struct pcso_level_record2 {
  pcso_level_record base;
  uint32_t node; /* index of the node this level belongs to */
  uint32_t reserved0;
  uint64_t reserved1;
} pcso_level_record2;

/* A 2.1 level record: the 2.0 record less what its position already says (plane, level and
 * node, which a 2.0 reader requires to match the position) and less reserved space. Fields
 * mean what they mean in pcso_level_record. A 2.1 file's payloads follow one another in record
 * order (each starts at or after the end of the one before), on multiples of PCSO_ALIGNMENT_2_1. */
typedef struct pcso_level_record2_1 {
  uint32_t width;
  uint32_t height;
  uint32_t encoding;
  float origin_u;
  float origin_v;
  float texel_size;
  float blur_radius;
  float sigma;
  uint64_t payload_offset; /* absolute, multiple of PCSO_ALIGNMENT_2_1 */
  uint64_t payload_size;
  uint64_t payload_checksum;
} pcso_level_record2_1;

/* One node of the impostor tree (2.0). Node 0 is the whole mesh; children come after their
 * parent, in one contiguous range; every non-root node is the child of exactly one node.
 * Every node has the P planes of the plane records (their frames), passing through its own
 * centre, with its own pyramids. */
typedef struct pcso_node_record {
  float bbox_min[3]; /* object-space box of the node's triangles */
  float bbox_max[3];
  float center[3];             /* where the node's planes pass (its bbox centre) */
  float cutover_radius;        /* a shaft whose footprint radius at the node is at least this
                                  is answered by the node's impostor; 0 at leaves */
  uint32_t first_child;        /* children: nodes [first_child, first_child + child_count) */
  uint32_t child_count;        /* 0: a leaf (then first_child is 0) */
  uint32_t level_begin;        /* levels stored: [level_begin, level_end), inside [0, L] */
  uint32_t level_end;          /*   and not empty */
  uint64_t first_level_record; /* index of its first level record (plane 0, level_begin) */
  uint64_t triangle_count;     /* triangles rasterized into this node */
  uint64_t reserved[7];
} pcso_node_record;

/* What one node's impostor knows of one plane (2.0): node n, plane p at n * P + p. */
typedef struct pcso_node_plane_record {
  float covered_area; /* world units^2: integral of the node's level-0 coverage on plane p */
  float depth_range;  /* 2.2 with PCSO_FLAG_DEPTH: h >= 0, world units, the depth channel's
                         scale: occluder depths along the normal from the node's centre lie in
                         [-h, h] (half the node box's extent along the normal); 0 otherwise */
} pcso_node_plane_record;

/* The depth channel of one level (2.2, PCSO_FLAG_DEPTH): record i belongs to level record i.
 * A level whose pyramid index is at least the header's depth_level_begin has a depth payload
 * of the same width, height and encoding as its coverage (the same size rules; a BC4 payload
 * with its own block map); its texel value d in [0, 1] is the coverage-weighted mean occluder
 * depth z along the normal, premultiplied and offset: d = c (1 + z / h) / 2, with c the
 * level's coverage there and h the node-plane record's depth_range, so an uncovered texel
 * reads 0 and z = h (2 d / c - 1) where c > 0. Levels below depth_level_begin have a record
 * of zeros. Each depth payload starts at or after the end of its level's coverage payload,
 * and the next level's coverage payload at or after its end (record order, coverage first). */
typedef struct pcso_depth_record {
  uint64_t payload_offset;   /* absolute, multiple of PCSO_ALIGNMENT_2_1 */
  uint64_t payload_size;     /* as the coverage payload's rules for the level's encoding */
  uint64_t payload_checksum; /* XXH64 of the payload bytes */
} pcso_depth_record;

typedef struct pcso_bake_info {
  char source_name[PCSO_SOURCE_NAME_SIZE];   /* UTF-8 file name of the mesh, NUL-padded */
  uint64_t source_hash;                      /* XXH64 of the mesh file's bytes */
  uint64_t triangle_count;                   /* triangles rasterized */
  uint64_t degenerate_count;                 /* zero-area triangles dropped */
  uint32_t skipped_primitives;               /* points/lines primitives not rasterized */
  uint32_t setting_planes;                   /* requested plane count */
  uint32_t setting_resolution;               /* level-0 texels along the longer side */
  uint32_t setting_levels;                   /* requested level count */
  uint32_t setting_encoding;                 /* enum pcso_encoding */
  uint32_t setting_supersample;              /* sub-rows per texel in the rasterizer */
  char tool_version[PCSO_TOOL_VERSION_SIZE]; /* producer, e.g. "pcso 0.1.0" */
  uint64_t reserved[22];
} pcso_bake_info;

/* Layout pinned field by field. */
PCSO_STATIC_ASSERT(sizeof(float) == 4, "binary32 floats");
PCSO_STATIC_ASSERT(sizeof(pcso_file_header) == 256, "header size");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, magic) == 0, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, version_major) == 8, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, version_minor) == 10, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, header_size) == 12, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, file_size) == 16, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, records_checksum) == 24, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, records_size) == 32, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, flags) == 40, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, plane_count) == 44, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, level_count) == 48, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, plane_record_size) == 52, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, level_record_size) == 56, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, bake_info_size) == 60, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, planes_offset) == 64, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, levels_offset) == 72, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, bake_info_offset) == 80, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, payload_offset) == 88, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, bbox_min) == 96, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, bbox_max) == 108, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, center) == 120, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, kernel_rule) == 132, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, sigma_scale) == 136, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, covering_similarity) == 140, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, node_count) == 144, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, node_record_size) == 148, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, nodes_offset) == 152, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, node_planes_offset) == 160, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, level_record_count) == 168, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, node_plane_record_size) == 176, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, reserved0) == 180, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, depth_records_offset) == 184, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, depth_record_size) == 192, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, depth_level_begin) == 196, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, reserved) == 200, "header layout");

PCSO_STATIC_ASSERT(sizeof(pcso_plane_record) == 64, "plane record size");
PCSO_STATIC_ASSERT(offsetof(pcso_plane_record, normal) == 0, "plane layout");
PCSO_STATIC_ASSERT(offsetof(pcso_plane_record, axis_u) == 12, "plane layout");
PCSO_STATIC_ASSERT(offsetof(pcso_plane_record, axis_v) == 24, "plane layout");
PCSO_STATIC_ASSERT(offsetof(pcso_plane_record, covered_area) == 36, "plane layout");
PCSO_STATIC_ASSERT(offsetof(pcso_plane_record, reserved) == 40, "plane layout");

PCSO_STATIC_ASSERT(sizeof(pcso_level_record) == 64, "level record size");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record, plane) == 0, "level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record, level) == 4, "level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record, width) == 8, "level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record, height) == 12, "level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record, encoding) == 16, "level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record, origin_u) == 20, "level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record, origin_v) == 24, "level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record, texel_size) == 28, "level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record, blur_radius) == 32, "level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record, sigma) == 36, "level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record, payload_offset) == 40, "level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record, payload_size) == 48, "level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record, payload_checksum) == 56, "level layout");

PCSO_STATIC_ASSERT(sizeof(pcso_level_record2) == 80, "2.0 level record size");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2, base) == 0, "2.0 level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2, node) == 64, "2.0 level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2, reserved0) == 68, "2.0 level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2, reserved1) == 72, "2.0 level layout");

PCSO_STATIC_ASSERT(sizeof(pcso_level_record2_1) == 56, "2.1 level record size");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2_1, width) == 0, "2.1 level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2_1, height) == 4, "2.1 level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2_1, encoding) == 8, "2.1 level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2_1, origin_u) == 12, "2.1 level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2_1, origin_v) == 16, "2.1 level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2_1, texel_size) == 20, "2.1 level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2_1, blur_radius) == 24, "2.1 level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2_1, sigma) == 28, "2.1 level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2_1, payload_offset) == 32, "2.1 level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2_1, payload_size) == 40, "2.1 level layout");
PCSO_STATIC_ASSERT(offsetof(pcso_level_record2_1, payload_checksum) == 48, "2.1 level layout");

PCSO_STATIC_ASSERT(sizeof(pcso_node_record) == 128, "node record size");
PCSO_STATIC_ASSERT(offsetof(pcso_node_record, bbox_min) == 0, "node layout");
PCSO_STATIC_ASSERT(offsetof(pcso_node_record, bbox_max) == 12, "node layout");
PCSO_STATIC_ASSERT(offsetof(pcso_node_record, center) == 24, "node layout");
PCSO_STATIC_ASSERT(offsetof(pcso_node_record, cutover_radius) == 36, "node layout");
PCSO_STATIC_ASSERT(offsetof(pcso_node_record, first_child) == 40, "node layout");
PCSO_STATIC_ASSERT(offsetof(pcso_node_record, child_count) == 44, "node layout");
PCSO_STATIC_ASSERT(offsetof(pcso_node_record, level_begin) == 48, "node layout");
PCSO_STATIC_ASSERT(offsetof(pcso_node_record, level_end) == 52, "node layout");
PCSO_STATIC_ASSERT(offsetof(pcso_node_record, first_level_record) == 56, "node layout");
PCSO_STATIC_ASSERT(offsetof(pcso_node_record, triangle_count) == 64, "node layout");
PCSO_STATIC_ASSERT(offsetof(pcso_node_record, reserved) == 72, "node layout");

PCSO_STATIC_ASSERT(sizeof(pcso_node_plane_record) == 8, "node-plane record size");
PCSO_STATIC_ASSERT(offsetof(pcso_node_plane_record, covered_area) == 0, "node-plane layout");
PCSO_STATIC_ASSERT(offsetof(pcso_node_plane_record, depth_range) == 4, "node-plane layout");

PCSO_STATIC_ASSERT(sizeof(pcso_depth_record) == 24, "depth record size");
PCSO_STATIC_ASSERT(offsetof(pcso_depth_record, payload_offset) == 0, "depth record layout");
PCSO_STATIC_ASSERT(offsetof(pcso_depth_record, payload_size) == 8, "depth record layout");
PCSO_STATIC_ASSERT(offsetof(pcso_depth_record, payload_checksum) == 16, "depth record layout");

PCSO_STATIC_ASSERT(sizeof(pcso_bake_info) == 512, "bake info size");
PCSO_STATIC_ASSERT(offsetof(pcso_bake_info, source_name) == 0, "bake info layout");
PCSO_STATIC_ASSERT(offsetof(pcso_bake_info, source_hash) == 256, "bake info layout");
PCSO_STATIC_ASSERT(offsetof(pcso_bake_info, triangle_count) == 264, "bake info layout");
PCSO_STATIC_ASSERT(offsetof(pcso_bake_info, degenerate_count) == 272, "bake info layout");
PCSO_STATIC_ASSERT(offsetof(pcso_bake_info, skipped_primitives) == 280, "bake info layout");
PCSO_STATIC_ASSERT(offsetof(pcso_bake_info, setting_planes) == 284, "bake info layout");
PCSO_STATIC_ASSERT(offsetof(pcso_bake_info, setting_resolution) == 288, "bake info layout");
PCSO_STATIC_ASSERT(offsetof(pcso_bake_info, setting_levels) == 292, "bake info layout");
PCSO_STATIC_ASSERT(offsetof(pcso_bake_info, setting_encoding) == 296, "bake info layout");
PCSO_STATIC_ASSERT(offsetof(pcso_bake_info, setting_supersample) == 300, "bake info layout");
PCSO_STATIC_ASSERT(offsetof(pcso_bake_info, tool_version) == 304, "bake info layout");
PCSO_STATIC_ASSERT(offsetof(pcso_bake_info, reserved) == 336, "bake info layout");

/* Bytes per texel of a per-texel encoding; 0 for the block encoding (BC4) and unknown ones. */
static inline uint32_t pcso_encoding_texel_bytes(uint32_t encoding) {
  switch (encoding) {
    case PCSO_ENCODING_UNORM8: return 1;
    case PCSO_ENCODING_UNORM16: return 2;
    case PCSO_ENCODING_HALF: return 2;
    case PCSO_ENCODING_FLOAT: return 4;
    default: return 0;
  }
}

static inline int pcso_encoding_is_known(uint32_t encoding) {
  return pcso_encoding_texel_bytes(encoding) != 0 || encoding == PCSO_ENCODING_BC4;
}

/* PCSO_ENCODING_BC4 payload of a width x height level:
 *
 *   +--------------------------------------+  payload_offset (multiple of 64; 2.1: 8)
 *   | pcso_bc4_group[G]       (24 B each)  |  the block map: 64 blocks per group
 *   +--------------------------------------+  payload_offset + 24 G (a multiple of 8)
 *   | stored blocks[S]        (8 B each)   |  BC4 (UNORM) blocks, in block order
 *   +--------------------------------------+  payload_offset + payload_size
 *
 * Blocks are 4 x 4 texels, blocks_x = ceil(width / 4) per row, blocks_y = ceil(height / 4)
 * rows, numbered row-major: block b = (y / 4) * blocks_x + x / 4 holds texel (x, y) at
 * position (y % 4) * 4 + x % 4. G = ceil(blocks_x * blocks_y / 64); group g describes blocks
 * [64 g, 64 g + 64), block b by bit b % 64 of its masks:
 *   stored bit 1: the block's 8 bytes are stored block number stored_before + (the stored
 *                 bits below b % 64); full bit 0 there;
 *   stored bit 0: a uniform block, not stored: every texel 1 (full bit 1) or 0 (full bit 0).
 * Bits past the last block are 0, stored_before is the number of stored bits in the groups
 * before, and payload_size = 24 G + 8 S with S the number of stored bits in all groups.
 * A stored block is 2 endpoint bytes e0, e1 and 16 3-bit palette indices, 48 bits little-
 * endian (texel i at bits 3i of bytes 2..7): the layout GPUs sample as BC4_UNORM. Palette:
 * p0 = e0, p1 = e1; if e0 > e1, p(1 + i) = ((7 - i) e0 + i e1) / 7 for i = 1..6; otherwise
 * p(1 + i) = ((5 - i) e0 + i e1) / 5 for i = 1..4, p6 = 0, p7 = 255 (integer division,
 * truncating). A texel's value is p / 255. Texels of a block past the grid's edge are
 * unspecified and never read. */
#define PCSO_BC4_BLOCK_SIZE 8 /* bytes per stored block */
#define PCSO_BC4_GROUP_BLOCKS 64

typedef struct pcso_bc4_group {
  uint64_t stored;        /* bit k: block 64 g + k is stored */
  uint64_t full;          /* bit k: block 64 g + k is uniform and every texel is 1 */
  uint32_t stored_before; /* stored blocks in groups [0, g) */
  uint32_t reserved;      /* 0 */
} pcso_bc4_group;

PCSO_STATIC_ASSERT(sizeof(pcso_bc4_group) == 24, "bc4 group size");
PCSO_STATIC_ASSERT(offsetof(pcso_bc4_group, stored) == 0, "bc4 group layout");
PCSO_STATIC_ASSERT(offsetof(pcso_bc4_group, full) == 8, "bc4 group layout");
PCSO_STATIC_ASSERT(offsetof(pcso_bc4_group, stored_before) == 16, "bc4 group layout");
PCSO_STATIC_ASSERT(offsetof(pcso_bc4_group, reserved) == 20, "bc4 group layout");

/* Blocks of a width x height BC4 level (64-bit: widths and heights are 32-bit). */
static inline uint64_t pcso_bc4_block_count(uint32_t width, uint32_t height) {
  return ((uint64_t)width + 3) / 4 * (((uint64_t)height + 3) / 4);
}

/* Palette entry `code` (0..7) of a BC4 block with endpoint bytes e0, e1: q in 0..255. */
static inline uint32_t pcso_bc4_palette(uint32_t e0, uint32_t e1, uint32_t code) {
  if (code == 0) return e0;
  if (code == 1) return e1;
  if (e0 > e1) return ((8 - code) * e0 + (code - 1) * e1) / 7;
  if (code >= 6) return code == 6 ? 0u : 255u;
  return ((6 - code) * e0 + (code - 1) * e1) / 5;
}

/* The 2.1 record of a level, and back: the 1.0 fields with plane and level given by the
 * record's position (a 2.0 record adds the node, also its position). */
static inline pcso_level_record2_1 pcso_level_record_pack(const pcso_level_record* r) {
  pcso_level_record2_1 p;
  p.width = r->width;
  p.height = r->height;
  p.encoding = r->encoding;
  p.origin_u = r->origin_u;
  p.origin_v = r->origin_v;
  p.texel_size = r->texel_size;
  p.blur_radius = r->blur_radius;
  p.sigma = r->sigma;
  p.payload_offset = r->payload_offset;
  p.payload_size = r->payload_size;
  p.payload_checksum = r->payload_checksum;
  return p;
}

static inline pcso_level_record pcso_level_record_unpack(const pcso_level_record2_1* p,
                                                         uint32_t plane, uint32_t level) {
  pcso_level_record r;
  r.plane = plane;
  r.level = level;
  r.width = p->width;
  r.height = p->height;
  r.encoding = p->encoding;
  r.origin_u = p->origin_u;
  r.origin_v = p->origin_v;
  r.texel_size = p->texel_size;
  r.blur_radius = p->blur_radius;
  r.sigma = p->sigma;
  r.payload_offset = p->payload_offset;
  r.payload_size = p->payload_size;
  r.payload_checksum = p->payload_checksum;
  return r;
}

/* Bytes of the block map of a width x height BC4 level. */
static inline uint64_t pcso_bc4_map_size(uint32_t width, uint32_t height) {
  return (pcso_bc4_block_count(width, height) + PCSO_BC4_GROUP_BLOCKS - 1) / PCSO_BC4_GROUP_BLOCKS *
         sizeof(pcso_bc4_group);
}

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* PCSO_FORMAT_H */
