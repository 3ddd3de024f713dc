/*
 * pcso_format.h -- the on-disk structs of the .pcso impostor format, version 1.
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
 * Memory map of a file with P planes and L levels per plane:
 *
 *   0x0000  +----------------------------------+
 *           | pcso_file_header      (256 B)    |  magic, versions, counts, offsets, bbox,
 *           |                                  |  kernel rule, records checksum
 *   0x0100  +----------------------------------+
 *           | pcso_plane_record[P]  (64 B each)|  normal, in-plane axes, covered area
 *           +----------------------------------+
 *           | pcso_level_record[P*L](64 B each)|  plane-major: plane p level l at p*L+l;
 *           |                                  |  size, encoding, texel->world mapping,
 *           |                                  |  blur radius, payload offset/size/checksum
 *           +----------------------------------+
 *           | pcso_bake_info        (512 B)    |  source name and hash, triangle counts,
 *           |                                  |  bake settings, tool version
 *           +----------------------------------+  <- records_size (end of checksummed part)
 *           | zero padding to 64 B             |
 *           +----------------------------------+  <- payload_offset (multiple of 64)
 *           | level payload (plane 0, level 0) |  texels, row-major, each payload starts
 *           | zero padding to 64 B             |  on a multiple of 64 bytes
 *           | level payload (plane 0, level 1) |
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

#define PCSO_VERSION_MAJOR 1 /* file ABI: readers refuse a newer major */
#define PCSO_VERSION_MINOR 0 /* additive: fields taken from reserved space */

#define PCSO_ALIGNMENT 64 /* every payload starts on a multiple of this */

#define PCSO_SOURCE_NAME_SIZE 256
#define PCSO_TOOL_VERSION_SIZE 32

/* Texel encodings. Value ranges are coverage in [0, 1]. */
enum pcso_encoding {
  PCSO_ENCODING_UNORM8 = 1,  /* uint8,  value = q / 255 */
  PCSO_ENCODING_UNORM16 = 2, /* uint16, value = q / 65535 */
  PCSO_ENCODING_HALF = 3,    /* IEEE-754 binary16 */
  PCSO_ENCODING_FLOAT = 4    /* IEEE-754 binary32 */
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
  uint64_t records_size;          /* end of the bake info record */
  uint32_t flags;                 /* 0 in version 1 */
  uint32_t plane_count;           /* P >= 1 */
  uint32_t level_count;           /* L >= 1, levels per plane */
  uint32_t plane_record_size;     /* sizeof(pcso_plane_record) or larger */
  uint32_t level_record_size;     /* sizeof(pcso_level_record) or larger */
  uint32_t bake_info_size;        /* sizeof(pcso_bake_info) or larger */
  uint64_t planes_offset;         /* pcso_plane_record[P] */
  uint64_t levels_offset;         /* pcso_level_record[P*L], plane-major */
  uint64_t bake_info_offset;      /* pcso_bake_info */
  uint64_t payload_offset;        /* first payload byte, multiple of PCSO_ALIGNMENT */
  float bbox_min[3];              /* object-space bounding box of the mesh */
  float bbox_max[3];
  float center[3];           /* the point every plane passes through (bbox centre) */
  uint32_t kernel_rule;      /* enum pcso_kernel_rule */
  float sigma_scale;         /* sigma_i = sigma_scale * R_i */
  float covering_similarity; /* min over directions d of max_j |dot(d, n_j)| */
  uint32_t reserved0;
  uint32_t reserved1;
  uint64_t reserved[13];
} pcso_file_header;

typedef struct pcso_plane_record {
  float normal[3];    /* unit normal; the plane serves n and -n */
  float axis_u[3];    /* unit in-plane axis, texel columns grow along it */
  float axis_v[3];    /* unit in-plane axis = cross(normal, axis_u), rows grow along it */
  float covered_area; /* world units^2: integral of level-0 coverage over the plane */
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
  uint64_t payload_offset;   /* absolute, multiple of PCSO_ALIGNMENT */
  uint64_t payload_size;     /* width * height * bytes per texel */
  uint64_t payload_checksum; /* XXH64 of the payload bytes */
} pcso_level_record;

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
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, reserved0) == 144, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, reserved1) == 148, "header layout");
PCSO_STATIC_ASSERT(offsetof(pcso_file_header, reserved) == 152, "header layout");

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

/* Bytes per texel of an encoding, 0 for an unknown one. */
static inline uint32_t pcso_encoding_texel_bytes(uint32_t encoding) {
  switch (encoding) {
    case PCSO_ENCODING_UNORM8: return 1;
    case PCSO_ENCODING_UNORM16: return 2;
    case PCSO_ENCODING_HALF: return 2;
    case PCSO_ENCODING_FLOAT: return 4;
    default: return 0;
  }
}

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* PCSO_FORMAT_H */
