/*
 * impostor.h -- libimpostor, the runtime reader of .pcso prefiltered cross-section occluders.
 *
 * One C99 header, no dependency beyond the C standard library. A renderer opens an impostor
 * (a .pcso file, see format/SPEC.md), builds shafts and asks how much of each shaft the
 * impostor blocks:
 *
 *   imp_asset* asset;
 *   char err[256];
 *   if (imp_asset_open_file("teapot.pcso", NULL, &asset, err, sizeof err) != IMP_OK) {
 *     fprintf(stderr, "%s\n", err);
 *     return 1;
 *   }
 *   imp_shaft shaft;
 *   imp_shaft_point_to_sphere(shading_point, light_center, light_radius, &shaft);
 *   float visibility;
 *   imp_asset_query(asset, NULL, &shaft, &visibility, NULL);
 *   imp_asset_close(asset);
 *
 * Conventions:
 * - Every fallible call returns an imp_result; IMP_OK is 0. No call throws, aborts or prints.
 * - Outputs are caller-owned memory passed by pointer. On failure an output handle is set to
 *   NULL and other outputs are left in an unspecified (but never uninitialised-NaN) state.
 * - `err`/`err_size` parameters receive a NUL-terminated, human-readable message that quotes
 *   the offending values; either may be NULL/0 when the caller does not want it.
 * - Files are validated completely at open (every count, enum, offset and size, in 64-bit
 *   arithmetic, against the file size and the limits of imp_open_options): opening is safe
 *   for untrusted input. After a successful open the query path performs no checks.
 * - Threads: an open asset and a committed scene are read-only; any number of threads may
 *   query them at once without locks. Opening, closing, adding instances, setting masks,
 *   committing and destroying must not race with queries on the same object.
 * - Stack: a query takes up to about 80 KiB of its thread's stack (a batch's block of
 *   candidate pairs, 58 KiB, and the sphere forms' chunk of shafts, 16 KiB); the tests run
 *   every query entry point on a thread with a 128 KiB stack. Give fibers and job-system
 *   threads that ask queries at least that.
 * - Vectors are float[3] in the asset's object space (for asset queries) or in world space
 *   (for scene queries), in the same length unit as the baked mesh.
 */
#ifndef IMPOSTOR_IMPOSTOR_H
#define IMPOSTOR_IMPOSTOR_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(_WIN32) && defined(IMP_BUILDING_LIBRARY)
#define IMP_API __declspec(dllexport)
#elif defined(_WIN32) && defined(IMP_SHARED)
#define IMP_API __declspec(dllimport)
#elif defined(__GNUC__)
#define IMP_API __attribute__((visibility("default")))
#else
#define IMP_API
#endif

/* ------------------------------------------------------------------------------------------ */
/* Results                                                                                    */
/* ------------------------------------------------------------------------------------------ */

typedef enum imp_result {
  IMP_OK = 0,
  IMP_ERROR_INVALID_ARGUMENT = 1,    /* NULL handle, NaN/inf, zero length, negative radius */
  IMP_ERROR_IO = 2,                  /* the file could not be opened, sized or mapped */
  IMP_ERROR_OUT_OF_MEMORY = 3,       /* an allocation failed */
  IMP_ERROR_TRUNCATED = 4,           /* the data ends before the structures it declares */
  IMP_ERROR_BAD_MAGIC = 5,           /* not a .pcso file */
  IMP_ERROR_UNSUPPORTED_VERSION = 6, /* a major version this reader does not know */
  IMP_ERROR_CHECKSUM = 7,            /* records or payload checksum mismatch */
  IMP_ERROR_CORRUPT = 8,             /* a field is inconsistent (offset, size, enum, float) */
  IMP_ERROR_LIMIT = 9,               /* a count or size exceeds a limit of imp_open_options */
  IMP_ERROR_OUT_OF_RANGE = 10,       /* a plane, level, texel or instance index past the end */
  IMP_ERROR_INTERNAL = 11,           /* a bug in libimpostor; please report it */
  IMP_ERROR_SCENE_NOT_COMMITTED = 12 /* a scene query before imp_scene_commit(), or after the
                                        scene changed since its last commit */
} imp_result;

/* A static, English, one-line name of a result ("IMP_ERROR_TRUNCATED: file is truncated").
 * Never NULL; unknown values give "unknown imp_result". */
IMP_API const char* imp_result_string(imp_result result);

/* XXH64 of size bytes at data (data may be NULL when size is 0). The checksum of the
 * .pcso format (seed 0); exported so producers and tools compute it the same way. */
IMP_API uint64_t imp_checksum64(const void* data, size_t size, uint64_t seed);

/* ------------------------------------------------------------------------------------------ */
/* Opening assets                                                                             */
/* ------------------------------------------------------------------------------------------ */

typedef struct imp_asset imp_asset; /* an open, validated impostor; opaque */

/* Flags of imp_open_options.flags. */
#define IMP_OPEN_VERIFY_PAYLOADS                             \
  0x1u /* also check every level's payload checksum and that \
          every texel decodes to a finite value in [0, 1] */
/* Decode block-compressed (BC4) levels, coverage and depth, once at open into memory the
 * asset owns, one byte a texel, and query those copies. The answers (values, flags, sigma)
 * are the same bit for bit: a BC4 texel decodes to the byte a UNORM8 texel would store. The
 * queries run at UNORM8 speed (docs/results.md, "Query speed"). The copy costs a byte for
 * every texel of every BC4 level, elided uniform blocks included: at most max_total_texels
 * for coverage and as much again for depth, however small the file (lower that limit for
 * untrusted files). Decoding takes about 1 ms per million texels (2 ms for a default bake of
 * 144 x 64). Introspection (imp_level_info, imp_depth_info) still describes the file: BC4
 * encoding, payload pointers into its bytes. Files without BC4 levels ignore the flag. */
#define IMP_OPEN_DECODE_BLOCKS 0x2u

/* Open options. Always start from imp_open_options_default() and change fields: struct_size
 * lets later library versions add fields without breaking callers compiled against this
 * header. The limits bound what an untrusted file may declare; files beyond them are
 * refused with IMP_ERROR_LIMIT before anything is allocated for them. */
typedef struct imp_open_options {
  uint32_t struct_size;         /* sizeof(imp_open_options) */
  uint32_t flags;               /* IMP_OPEN_* */
  uint32_t max_planes;          /* default 1024 */
  uint32_t max_levels;          /* levels per plane, default 32 */
  uint32_t max_level_dimension; /* texels along either side of a level, default 65536;
                                   values above 2^24 act as 2^24 */
  uint32_t reserved0;           /* 0 */
  uint64_t max_file_size;       /* bytes, default 2^40; 0 means the default */
  float unit_tolerance;         /* allowed | |n| - 1 | of normals and axes, default 1e-3 */
  uint32_t reserved1;           /* 0 */
  uint64_t max_total_texels;    /* texels over all levels, default 2^32; 0 means the default */
  uint32_t max_nodes;           /* nodes of a format-2.0 tree, default 65536; 0 means the
                                   default (a 1.x file is one node) */
  uint32_t reserved2;           /* 0 */
} imp_open_options;

/* The default options. Inline on purpose: it is compiled against the caller's view of the
 * struct, so struct_size always tells the library which fields the caller knows. */
static inline imp_open_options imp_open_options_default(void) {
  imp_open_options o;
  o.struct_size = (uint32_t)sizeof(imp_open_options);
  o.flags = 0;
  o.max_planes = 1024;
  o.max_levels = 32;
  o.max_level_dimension = 65536;
  o.reserved0 = 0;
  o.max_file_size = (uint64_t)1 << 40;
  o.unit_tolerance = 1e-3f;
  o.reserved1 = 0;
  o.max_total_texels = (uint64_t)1 << 32;
  o.max_nodes = 65536;
  o.reserved2 = 0;
  return o;
}

/* Opens the .pcso file at `path` by mapping it read-only and validates it. The reader is
 * POSIX: `path` goes unchanged to open() and the file is mapped with mmap(), so it is a byte
 * string in the file system's own encoding (no conversion from UTF-8 or to wide names).
 * Systems without mmap() read the whole file with fopen(), which takes `path` in the C
 * runtime's narrow encoding; libimpostor is built and tested on POSIX systems only.
 * Preconditions: path and out_asset non-NULL; options NULL (defaults) or initialised from
 * imp_open_options_default(). On success *out_asset is a new asset, to be released with
 * imp_asset_close(); on failure it is NULL and `err` says why. The file must
 * not be truncated or rewritten while it is open (a shrinking mapped file faults on access);
 * pcso's own writers replace files atomically, which is safe. */
IMP_API imp_result imp_asset_open_file(const char* path, const imp_open_options* options,
                                       imp_asset** out_asset, char* err, size_t err_size);

/* Opens a .pcso image held in memory, without copying it. Preconditions: data points to
 * `size` readable bytes that stay alive and unchanged until imp_asset_close(); data may be
 * NULL only when size is 0 (which fails with IMP_ERROR_TRUNCATED); no alignment is required.
 * Otherwise as imp_asset_open_file(). */
IMP_API imp_result imp_asset_open_memory(const void* data, size_t size,
                                         const imp_open_options* options, imp_asset** out_asset,
                                         char* err, size_t err_size);

/* Releases an asset and its mapping. NULL is a no-op. Precondition: no scene that references
 * the asset is used afterwards and no query on it is in flight. */
IMP_API void imp_asset_close(imp_asset* asset);

/* Checks every level payload against its recorded checksum, decodes every texel (finite,
 * in [0, 1]) and checks that the bytes no payload covers are zero (format/SPEC.md; files of a
 * newer minor version are exempt); what `pcso verify` runs. Touches the whole file, so it
 * costs a full read. Returns IMP_ERROR_CHECKSUM or IMP_ERROR_CORRUPT naming the first bad
 * level or byte. */
IMP_API imp_result imp_asset_verify_payloads(const imp_asset* asset, char* err, size_t err_size);

/* ------------------------------------------------------------------------------------------ */
/* Introspection                                                                              */
/* ------------------------------------------------------------------------------------------ */

/* Texel encodings (values of the format's pcso_encoding). */
typedef enum imp_encoding {
  IMP_ENCODING_UNORM8 = 1,  /* uint8, q / 255 */
  IMP_ENCODING_UNORM16 = 2, /* uint16, q / 65535 */
  IMP_ENCODING_HALF = 3,    /* IEEE-754 binary16 */
  IMP_ENCODING_FLOAT = 4,   /* IEEE-754 binary32 */
  IMP_ENCODING_BC4 = 5      /* 4 x 4 BC4 blocks behind a block map, uniform blocks elided */
} imp_encoding;

/* Blur kernel rules (values of the format's pcso_kernel_rule). */
#define IMP_KERNEL_GAUSS_POW2 1u /* level i >= 1: Gaussian of radius 2^(i-1) level-0 texels */

/* What an asset's header and bake record say. Strings point into the asset (NUL-terminated,
 * valid until imp_asset_close). Settings are what the baker was asked for. The box, centre
 * and triangle count are node 0's (the whole mesh); imp_asset_get_node describes the others. */
typedef struct imp_asset_info {
  uint32_t version_major, version_minor; /* of the file */
  uint64_t file_size;                    /* bytes */
  uint64_t records_checksum;             /* as stored (and verified) */
  uint32_t plane_count;
  uint32_t level_count; /* per plane: the levels of the full pyramid (a node of a 2.0 file
                           stores a range of them, see imp_node_info) */
  float bbox_min[3], bbox_max[3];
  float center[3];           /* where every plane passes through */
  uint32_t kernel_rule;      /* IMP_KERNEL_* */
  float sigma_scale;         /* sigma_i = sigma_scale * blur radius */
  float covering_similarity; /* min over directions of the best |dot(d, n)| */
  const char* source_name;   /* mesh file name, may be "" */
  uint64_t source_hash;
  uint64_t triangle_count;
  uint64_t degenerate_count;
  uint32_t skipped_primitives;
  uint32_t setting_planes;
  uint32_t setting_resolution;
  uint32_t setting_levels;
  uint32_t setting_encoding;
  uint32_t setting_supersample;
  const char* tool_version; /* producer, e.g. "pcso 0.1.0" */
} imp_asset_info;

/* Fills *info. Preconditions: asset and info non-NULL. */
IMP_API imp_result imp_asset_get_info(const imp_asset* asset, imp_asset_info* info);

typedef struct imp_plane_info {
  float normal[3];    /* unit; the plane serves normal and -normal */
  float axis_u[3];    /* unit, texel columns grow along it */
  float axis_v[3];    /* unit, rows grow along it */
  float covered_area; /* integral of level-0 coverage, length units squared */
} imp_plane_info;

/* Fills *info for plane `plane` (< plane_count, else IMP_ERROR_OUT_OF_RANGE) of node 0. */
IMP_API imp_result imp_asset_get_plane(const imp_asset* asset, uint32_t plane,
                                       imp_plane_info* info);

typedef struct imp_level_info {
  uint32_t plane, level;
  uint32_t width, height;   /* texels along axis_u, axis_v */
  uint32_t encoding;        /* imp_encoding */
  uint32_t bytes_per_texel; /* 0 for BC4 (a block encoding) */
  float origin_u, origin_v; /* plane coordinates of the outer corner of texel (0, 0) */
  float texel_size;         /* length units per texel */
  float blur_radius;        /* length units, 0 at level 0 */
  float sigma;              /* length units */
  uint64_t payload_offset;  /* in the file */
  uint64_t payload_size;    /* width * height * bytes_per_texel; BC4: block map + blocks */
  uint64_t payload_checksum;
  const void* payload; /* the raw texels (row-major, row 0 first, little-endian; BC4: the
                          block map and blocks of format/SPEC.md), valid until
                          imp_asset_close; not necessarily aligned beyond 1 byte when the
                          asset was opened from unaligned memory */
} imp_level_info;

/* Fills *info for level `level` of plane `plane` of node 0 (IMP_ERROR_OUT_OF_RANGE past the
 * ends, or for a level node 0 does not store). */
IMP_API imp_result imp_asset_get_level(const imp_asset* asset, uint32_t plane, uint32_t level,
                                       imp_level_info* info);

/* Decodes texel (x, y) of a level of node 0 (coverage, whatever the encoding). Out-of-range
 * indices of any kind give 0, like the zero border of the format. Precondition: asset
 * non-NULL. */
IMP_API float imp_level_texel(const imp_asset* asset, uint32_t plane, uint32_t level, uint32_t x,
                              uint32_t y);

/* Decodes row `row` of a level of node 0 into out[0 .. width). Preconditions: out holds width
 * floats. */
IMP_API imp_result imp_level_decode_row(const imp_asset* asset, uint32_t plane, uint32_t level,
                                        uint32_t row, float* out);

/* Bilinear sample of a level of node 0 at plane coordinates (u, v) (relative to the centre),
 * between texel centres, 0 outside the grid: the lookup the query performs. */
IMP_API float imp_level_sample(const imp_asset* asset, uint32_t plane, uint32_t level, float u,
                               float v);

/* Nodes. A format-2.0 asset is a tree of impostors: node 0 is the whole mesh, children come
 * after their parent, every node has the asset's planes (same normal and axes) through its own
 * centre, with its own pyramids, and stores the levels [level_begin, level_end) of the
 * pyramid. A 1.x asset is one node storing every level. */

/* The number of nodes (>= 1). Precondition: asset non-NULL (NULL gives 0). */
IMP_API uint32_t imp_asset_node_count(const imp_asset* asset);

/* What a node record says. Set struct_size to sizeof(imp_node_info) before the call: a later
 * library fills only the fields the caller's struct has. */
typedef struct imp_node_info {
  uint32_t struct_size; /* sizeof(imp_node_info), set by the caller */
  uint32_t first_child; /* children: nodes [first_child, first_child + child_count) */
  uint32_t child_count; /* 0: a leaf */
  uint32_t level_begin; /* levels stored: [level_begin, level_end) */
  uint32_t level_end;
  float bbox_min[3], bbox_max[3];
  float center[3];             /* where the node's planes pass */
  float cutover_radius;        /* a shaft this wide (footprint radius) or wider at the node
                                  is answered by its impostor; 0 at leaves */
  uint64_t triangle_count;     /* triangles baked into the node */
  uint64_t first_level_record; /* index of its first level record in the file */
  float contact_margin;        /* not stored, the reader's: an end whose ball comes this near
                                  the node's box and the polytope that bounds its mesh is in
                                  contact (IMP_FLAG_ENDPOINT_INSIDE). The larger of 1e-3 of
                                  the box diagonal and the largest texel of the finest level
                                  the node stores: nearer than a texel, the impostor cannot
                                  tell an end off the surface from one on it */
} imp_node_info;

/* Fills *info for node `node` (< imp_asset_node_count, else IMP_ERROR_OUT_OF_RANGE).
 * Preconditions: asset and info non-NULL, info->struct_size at least 8 (else
 * IMP_ERROR_INVALID_ARGUMENT). */
IMP_API imp_result imp_asset_get_node(const imp_asset* asset, uint32_t node, imp_node_info* info);

/* imp_asset_get_plane for a node: the shared frame and the node's own covered area. */
IMP_API imp_result imp_node_get_plane(const imp_asset* asset, uint32_t node, uint32_t plane,
                                      imp_plane_info* info);

/* imp_asset_get_level for a node: `level` is the level's index in the pyramid, in
 * [level_begin, level_end) of the node (else IMP_ERROR_OUT_OF_RANGE). */
IMP_API imp_result imp_node_get_level(const imp_asset* asset, uint32_t node, uint32_t plane,
                                      uint32_t level, imp_level_info* info);

/* imp_level_decode_row for a level of a node. */
IMP_API imp_result imp_node_level_decode_row(const imp_asset* asset, uint32_t node, uint32_t plane,
                                             uint32_t level, uint32_t row, float* out);

/* The depth channel of a level (format 2.2 with depth: levels from the header's
 * depth_level_begin up; format/SPEC.md, "Depth"). Its grid and encoding are the level's
 * (imp_node_get_level); a texel d is c (1 + z / depth_range) / 2 for the level's coverage c and
 * the mean occluder depth z along the normal from the node's centre. */
typedef struct imp_depth_info {
  float depth_range;       /* h of the node and plane: depths lie in [-h, h] */
  uint32_t reserved;       /* 0 */
  uint64_t payload_offset; /* in the file */
  uint64_t payload_size;   /* by the level's encoding rules */
  uint64_t payload_checksum;
  const void* payload; /* the raw texels, as imp_level_info's payload */
} imp_depth_info;

/* Fills *info for the depth channel of a level of a node; IMP_ERROR_OUT_OF_RANGE for a level
 * the node does not store or that has no depth (every level of a file without depth). */
IMP_API imp_result imp_node_get_depth(const imp_asset* asset, uint32_t node, uint32_t plane,
                                      uint32_t level, imp_depth_info* info);

/* Decodes row `row` of a level's depth channel: its raw texel values d in [0, 1]. */
IMP_API imp_result imp_node_depth_decode_row(const imp_asset* asset, uint32_t node, uint32_t plane,
                                             uint32_t level, uint32_t row, float* out);

/* ------------------------------------------------------------------------------------------ */
/* Shafts                                                                                     */
/* ------------------------------------------------------------------------------------------ */

/* A shaft: a centre line o + t d for t in [t0, t1] with two widths, one form for a ray, a
 * cone from a point to a ball and the frustum between two balls:
 * - the envelope radius r(t) = r0 + k t bounds every ray of the shaft (used for culling);
 * - the footprint radius w(t) = sqrt(c0 + c1 t + c2 t^2) is the spread of the rays'
 *   crossing points at t (used to choose the blur level).
 * Invariants (the constructors guarantee them; queries do not re-check): every field finite,
 * |dir| = 1, t0 < t1, r(t) >= 0 and w(t)^2 >= 0 on [t0, t1]. A shaft that breaks them gives
 * an unspecified visibility (still finite, in [0, 1]). 64 bytes; arrays of shafts are
 * tightly packed for the batch queries. */
typedef struct imp_shaft {
  float origin[3];
  float dir[3];
  float t0, t1;
  float r0, k;
  float c0, c1, c2;
  float reserved[3]; /* 0 */
} imp_shaft;

/* A ray segment from point a to point b (r = w = 0: level 0, bilinear). Fails with
 * IMP_ERROR_INVALID_ARGUMENT on non-finite input or a == b. */
IMP_API imp_result imp_shaft_point_to_point(const float a[3], const float b[3], imp_shaft* out);

/* A cone from point a to the ball of radius rb around b: r0 = 0, k = rb / D, footprint =
 * envelope. rb >= 0 (0 gives the point-to-point shaft). */
IMP_API imp_result imp_shaft_point_to_sphere(const float a[3], const float b[3], float rb,
                                             imp_shaft* out);

/* The cone frustum tangent to the balls (a, ra) and (b, rb): r(t) = ra + (rb - ra) t / D
 * along the centre line from a to b; footprint w(t)^2 = ((1-tau) ra)^2 + (tau rb)^2 with
 * tau = t / D. The shaft is built in a canonical orientation (from the smaller ball; equal
 * radii: from the lexicographically smaller centre) so that swapping the two balls gives the
 * same shaft bit for bit, and V(A, B) == V(B, A) exactly. ra, rb >= 0, a != b. */
IMP_API imp_result imp_shaft_sphere_to_sphere(const float a[3], float ra, const float b[3],
                                              float rb, imp_shaft* out);

/* Any shaft. dir must have length 1 within 1e-3 (it is renormalised); t0 < t1; r(t) >= 0
 * and w(t)^2 >= 0 (within a 1e-6 relative tolerance; tiny negatives are clamped) on
 * [t0, t1]. */
IMP_API imp_result imp_shaft_general(const float origin[3], const float dir[3], float t0, float t1,
                                     float r0, float k, float c0, float c1, float c2,
                                     imp_shaft* out);

/* Checks the invariants of a shaft built by hand; IMP_OK or IMP_ERROR_INVALID_ARGUMENT. */
IMP_API imp_result imp_shaft_check(const imp_shaft* shaft);

/* ------------------------------------------------------------------------------------------ */
/* Queries                                                                                    */
/* ------------------------------------------------------------------------------------------ */

/* Which width picks the blur level. */
typedef enum imp_level_selection {
  IMP_LEVEL_BY_FOOTPRINT = 0, /* w(t) at the plane hit (default; less biased for c2c) */
  IMP_LEVEL_BY_ENVELOPE = 1   /* r(t) at the plane hit (the paper's choice) */
} imp_level_selection;

/* What to do when no plane reaches the similarity threshold (grazing directions when the
 * planes' covering similarity is below the threshold). IMP_FLAG_NO_CANDIDATE is set either
 * way. */
typedef enum imp_fallback {
  IMP_FALLBACK_NEAREST_PLANES = 0, /* use the fallback_plane_count most similar planes with
                                      the same similarity weights (default) */
  IMP_FALLBACK_UNOCCLUDED = 1      /* report visibility 1: let the caller trace rays */
} imp_fallback;

/* What a shaft wider than the pyramid's top level sees. */
typedef enum imp_wide_rule {
  IMP_WIDE_AREA_LIMIT = 0, /* tend to covered_area / (pi w^2) (default; see imp_asset_query) */
  IMP_WIDE_CLAMP_TOP = 1   /* keep the top level's value (the paper's behaviour) */
} imp_wide_rule;

/* The default similarity threshold: for each asset, its own covering similarity (see
 * imp_asset_info) less 0.002, and at least 0.85. The plane set's angular density then decides
 * how far from the shaft a plane may lie: a dense set (e.g. 144 planes, covering 0.985) only
 * averages planes within about 10 degrees, a sparse one (16 planes, 0.869) keeps the paper's
 * 0.85. imp_asset_similarity_threshold says what it resolves to. */
#define IMP_SIMILARITY_AUTO (-1.0f)

/* How candidate planes are weighted (T: the similarity threshold, s_j = |dot(d, n_j)|). */
typedef enum imp_weighting {
  IMP_WEIGHT_ABOVE_THRESHOLD = 0, /* s_j - T (default): a plane enters and leaves the
                                     candidates with weight 0, so answers are continuous in
                                     the direction */
  IMP_WEIGHT_SIMILARITY = 1       /* s_j (the paper's): jumps by T as a plane crosses the
                                     threshold, a visible seam in soft shadows */
} imp_weighting;

/* Which instruction set a batch query runs on (imp_query_config.simd). Every path gives the
 * same answers bit for bit (values and flags); only the speed differs. A path the CPU lacks
 * is lowered to the best it has. */
typedef enum imp_simd {
  IMP_SIMD_AUTO = 0,   /* default: the CPU's best (cpuid, once per process), or the lower
                          path that the environment variable IMPOSTOR_SIMD names: `scalar`,
                          `sse2` or `avx2` */
  IMP_SIMD_SCALAR = 1, /* one shaft at a time */
  IMP_SIMD_SSE2 = 2,   /* four shafts at a time (every x86-64 CPU) */
  IMP_SIMD_AVX2 = 3    /* eight shafts at a time */
} imp_simd;

/* "No instance", the default of imp_query_config.skip_instance. */
#define IMP_INSTANCE_NONE 0xFFFFFFFFu
/* Every mask bit: the mask of a new instance and the default imp_query_config.instance_mask. */
#define IMP_MASK_ALL 0xFFFFFFFFu

/* Query settings. NULL in a query means imp_query_config_default(). instance_mask and
 * skip_instance are read by scene queries only (asset queries ignore them); min_visibility by
 * scene queries and by the descent of a hierarchical asset (a one-node asset ignores it).
 * A caller compiled against an
 * older, shorter struct passes its own struct_size: the fields it does not know take their
 * defaults. */
typedef struct imp_query_config {
  uint32_t struct_size;          /* sizeof(imp_query_config) */
  float similarity_threshold;    /* candidates have |dot(d, n)| >= this, in [0, 1], or
                                    IMP_SIMILARITY_AUTO (default) */
  uint32_t level_selection;      /* imp_level_selection */
  uint32_t fallback;             /* imp_fallback */
  uint32_t fallback_plane_count; /* 1..8, default 3 */
  uint32_t wide_rule;            /* imp_wide_rule */
  uint32_t weighting;            /* imp_weighting */
  uint32_t instance_mask;        /* scenes: visit instance i only when
                                    (mask_i & instance_mask) != 0; default IMP_MASK_ALL */
  uint32_t skip_instance;        /* scenes: this instance id is ignored (a shading point lying
                                    on it asks the scene without it); default
                                    IMP_INSTANCE_NONE */
  float min_visibility;          /* opacity cut in [0, 1]; a scene's traversal (and a
                                    hierarchical asset's descent) may stop as soon as the
                                    product of the visibilities met falls below it (the answer
                                    is then that partial product, < the cut); answers at or
                                    above the cut are the full answer, bit for bit; default 0:
                                    off */
  uint32_t simd;                 /* imp_simd, default IMP_SIMD_AUTO */
} imp_query_config;

static inline imp_query_config imp_query_config_default(void) {
  imp_query_config c;
  c.struct_size = (uint32_t)sizeof(imp_query_config);
  c.similarity_threshold = IMP_SIMILARITY_AUTO;
  c.level_selection = IMP_LEVEL_BY_FOOTPRINT;
  c.fallback = IMP_FALLBACK_NEAREST_PLANES;
  c.fallback_plane_count = 3;
  c.wide_rule = IMP_WIDE_AREA_LIMIT;
  c.weighting = IMP_WEIGHT_ABOVE_THRESHOLD;
  c.instance_mask = IMP_MASK_ALL;
  c.skip_instance = IMP_INSTANCE_NONE;
  c.min_visibility = 0.0f;
  c.simd = IMP_SIMD_AUTO;
  return c;
}

/* Reliability flags, a bit set per query. A renderer typically traces rays instead when
 * (flags & IMP_FLAG_UNRELIABLE_MASK) != 0. */
#define IMP_FLAG_CULLED                                      \
  0x1u /* informational: the shaft misses the (expanded) box \
          of every impostor; visibility is exactly 1 */
#define IMP_FLAG_NO_CANDIDATE                            \
  0x2u /* no plane reached the similarity threshold; the \
          fallback policy answered */
#define IMP_FLAG_WIDER_THAN_PYRAMID                        \
  0x4u /* the width at a plane hit exceeds the top level's \
          blur radius; the wide rule answered */
#define IMP_FLAG_ENDPOINT_INSIDE                                 \
  0x8u /* an end of the shaft (its ball of radius r(t0) or       \
          r(t1)) reaches into an impostor's box, grown by 1e-3   \
          of its diagonal, and into the polytope that bounds     \
          the mesh there (the box cut by                         \
          the extents of the planes' silhouettes): self or       \
          contact shadow, where cross-sections are a poor model. \
          An end in the box but off that polytope (a ground      \
          point under a crown) is answered as from outside */
#define IMP_FLAG_SHORT_SHAFT                                \
  0x10u /* the shaft is shorter than the box diagonal of an \
           impostor it meets: perspective effects that the  \
           orthographic cross-sections do not capture */
#define IMP_FLAG_UNRELIABLE_MASK                                                    \
  (IMP_FLAG_NO_CANDIDATE | IMP_FLAG_WIDER_THAN_PYRAMID | IMP_FLAG_ENDPOINT_INSIDE | \
   IMP_FLAG_SHORT_SHAFT)

/* Visibility in [0, 1] of a shaft (in the asset's object space) against one impostor, and
 * the reliability flags (flags may be NULL). The algorithm, in four steps:
 * 1. cull: the bbox grown on every side by max(2 r(t_c), r(t_w)), t_c = dot(c - o, d) and t_w
 *    the same for the bbox corner where r is largest, both clamped to [t0, t1]; a centre line
 *    that misses it within [t0, t1] sees visibility 1 (IMP_FLAG_CULLED). Exact: a culled
 *    shaft's envelope does not reach the bbox;
 * 2. candidates: planes with s_j = |dot(d, n_j)| >= threshold T, weighted by imp_weighting
 *    (normalised to sum 1);
 * 3. per candidate: the centre line meets the plane at t_j (no contribution outside
 *    [t0, t1]; with depth, where it meets the texel's occluders at their mean depth, and no
 *    contribution where that lies outside [t0, t1]); the width w at t_j picks the two levels
 *    whose blur radii bracket it (level 0 has radius 0), each sampled bilinearly, blended
 *    linearly in the radius;
 * 4. occlusion = sum of weight * coverage, visibility = 1 - occlusion, clamped to [0, 1].
 * Fallback: see imp_fallback. Wide shafts (w > R_top, the top level's blur radius; with a
 * single level, half its texel): with q = R_top / w, the plane's coverage is
 *   c = q^4 c_top + (1 - q^2) min(1, A / (pi w^2)),
 * where c_top is the top level's bilinear value and A the plane's covered area. It equals
 * c_top at w = R_top (continuous), stays in [0, 1], and tends to the area-ratio limit
 * A / (pi w^2) as w grows (the q^4 term vanishes faster than the limit). The limit assumes
 * the shaft's disc covers the whole silhouette, so wide shafts passing beside the object
 * over-estimate occlusion; they are flagged IMP_FLAG_WIDER_THAN_PYRAMID.
 * Preconditions: asset, shaft, visibility non-NULL; config NULL or valid (threshold in
 * [0, 1] or IMP_SIMILARITY_AUTO, enums known, fallback_plane_count 1..8, min_visibility in
 * [0, 1]; else IMP_ERROR_INVALID_ARGUMENT). */
IMP_API imp_result imp_asset_query(const imp_asset* asset, const imp_query_config* config,
                                   const imp_shaft* shaft, float* visibility, uint32_t* flags);

/* Would a shaft with an end here, if it meets the asset (a culled shaft is never flagged),
 * be flagged IMP_FLAG_ENDPOINT_INSIDE by `asset`: does the ball of `radius` about `center`
 * (object space) reach into the box of a leaf node (node 0 of a one-node asset), grown by its
 * contact margin (imp_node_info), and into the polytope that bounds that node's mesh?
 * *inside receives 1 or 0. The query's own test (for a tree of impostors, the leaves': a
 * descent that an inner node answers, that an opacity cut stops, or that culls a leaf whose
 * margin the end is in but whose box the shaft leaves behind, may not reach the leaf), for
 * renderers that predict flags before they ask (to skip shafts that would fall back anyway).
 * The first call for a node builds its polytope (a few milliseconds for 144 planes; once per
 * node, thread-safe).
 * Preconditions: asset, center, inside non-NULL, radius finite and >= 0 (else
 * IMP_ERROR_INVALID_ARGUMENT). */
IMP_API imp_result imp_asset_end_inside(const imp_asset* asset, const float center[3], float radius,
                                        int* inside);

/* The similarity threshold that queries of `asset` with `config` (NULL: the default) use,
 * in *out_threshold: config's own, or what IMP_SIMILARITY_AUTO resolves to for this asset.
 * Preconditions: asset and out_threshold non-NULL (else IMP_ERROR_INVALID_ARGUMENT); config
 * NULL or valid as for imp_asset_query (else IMP_ERROR_INVALID_ARGUMENT). *out_threshold is
 * left as it was on error. */
IMP_API imp_result imp_asset_similarity_threshold(const imp_asset* asset,
                                                  const imp_query_config* config,
                                                  float* out_threshold);

/* imp_asset_query over count shafts: visibility[i] and flags[i] (flags may be NULL) answer
 * shafts[i]. Arrays are tightly packed (stride sizeof(imp_shaft), 4, 4 bytes) and must not
 * overlap. count may be 0. */
IMP_API imp_result imp_asset_query_batch(const imp_asset* asset, const imp_query_config* config,
                                         const imp_shaft* shafts, size_t count, float* visibility,
                                         uint32_t* flags);

/* Builds count shafts from pairs of balls and answers them in one call, as the constructors
 * and imp_asset_query_batch would, bit for bit, without a shaft array: shaft i joins the ball
 * (a + 3 i, ra[i * ra_stride]) to the ball (b + 3 i, rb[i * rb_stride]) as
 * imp_shaft_sphere_to_sphere builds it, so the radii choose the kind (both 0: the ray from a
 * to b; one 0: the cone from that point to the other ball; both > 0: the frustum; a radius
 * of -0 counts as 0). a and b hold count points of 3 floats, tightly packed. ra_stride is the
 * distance in floats from one radius of a to the next: 1 for an array of count radii, 0 to
 * use ra[0] for every shaft; rb_stride likewise. visibility[i] and flags[i] (flags may be
 * NULL) answer shaft i; no output may overlap an input.
 * A pair the constructor refuses (a non-finite coordinate, a negative or non-finite radius,
 * a == b, or proportions a float shaft cannot hold) stops the call with
 * IMP_ERROR_INVALID_ARGUMENT and *bad_shaft = its index: the shafts before it are answered,
 * the outputs from it on are left untouched. On success, and on every other error, *bad_shaft
 * = count (bad_shaft may be NULL). The other errors come before any shaft is built, with
 * nothing written: IMP_ERROR_INVALID_ARGUMENT for a NULL asset, a NULL array with count > 0
 * or an invalid config (as imp_asset_query). count may be 0. */
IMP_API imp_result imp_asset_query_spheres(const imp_asset* asset, const imp_query_config* config,
                                           const float* a, const float* ra, size_t ra_stride,
                                           const float* b, const float* rb, size_t rb_stride,
                                           size_t count, float* visibility, uint32_t* flags,
                                           size_t* bad_shaft);

/* Predicted error. imp_asset_query_sigma and imp_asset_query_batch_sigma answer exactly as
 * imp_asset_query and imp_asset_query_batch (the same visibility and flags, bit for bit) and
 * also write sigma (may be NULL: then they cost what the plain calls cost), an estimate of the
 * answer's RMS error against exact ray-traced visibility, finite and >= 0, 0 for a culled
 * shaft. It grows with V (1 - V) (answers strictly between 0 and 1 straddle an edge of the
 * silhouette) and with the disagreement of the candidate planes (imp_sigma_terms), is largest
 * for rays and narrow footprints, larger for ends near or in the box, for shafts far from their
 * nearest plane and for flagged answers, and is calibrated by `pcso eval` (docs/results.md,
 * "Calibrated error"): on meshes it was not fitted on, at least 93 % of the errors lie within
 * 2 sigma in every regime but cones with an end on the surface (92 %); it is conservative at
 * one sigma (77-100 % within). A renderer traces rays where sigma is large; min(1, V + 2 sigma)
 * bounds most answers. Computed beside the answer from the shaft, the answer and node 0's box
 * and candidate planes (their step is run a second time: about one more query's cost). */
IMP_API imp_result imp_asset_query_sigma(const imp_asset* asset, const imp_query_config* config,
                                         const imp_shaft* shaft, float* visibility, uint32_t* flags,
                                         float* sigma);
IMP_API imp_result imp_asset_query_batch_sigma(const imp_asset* asset,
                                               const imp_query_config* config,
                                               const imp_shaft* shafts, size_t count,
                                               float* visibility, uint32_t* flags, float* sigma);
/* What the predicted error of an answer is computed from besides the answer's value and
 * flags (the model is libimpostor's, fitted by `pcso eval` runs; docs/results.md): for a
 * caller who wants to see why sigma is large, and for refitting the model. Set struct_size to
 * sizeof(imp_sigma_terms) before the call: a shorter, older struct gets its own fields. */
typedef struct imp_sigma_terms {
  uint32_t struct_size;  /* sizeof(imp_sigma_terms), set by the caller */
  uint32_t kind;         /* 0: a ray, 1: a cone from a point, 2: a frustum between two balls */
  uint32_t candidates;   /* candidate planes of node 0 (0: no plane reached the threshold) */
  float spread;          /* standard deviation of the candidates' coverages, in the query's
                            weights: 0 when the planes agree on the answer */
  float best_similarity; /* the largest |dot(d, n)| of a candidate (0 without candidates) */
  float threshold;       /* the similarity threshold the query used */
  float footprint;       /* footprint radius at node 0's box centre / its diagonal (0: rays) */
  float end_distance;    /* the nearer end's ball's distance to node 0's box / its diagonal */
  uint32_t contact;      /* 1 when an end's ball reaches the box of a one-node asset (grown
                            by its contact margin), flagged or not: the contact term; for a
                            tree of impostors it is IMP_FLAG_ENDPOINT_INSIDE's instead (0) */
  uint32_t partial;      /* 1 when node 0's box centre projects onto the centre line outside
                            [t0, t1]: the planes cross the shaft's line beyond an end, and the
                            answer may leave out or misplace what lies there */
} imp_sigma_terms;

/* The terms of one shaft. Preconditions: asset, shaft, terms non-NULL, terms->struct_size at
 * least 8, config NULL or valid (else IMP_ERROR_INVALID_ARGUMENT). */
IMP_API imp_result imp_asset_sigma_terms(const imp_asset* asset, const imp_query_config* config,
                                         const imp_shaft* shaft, imp_sigma_terms* terms);

/* imp_asset_query_spheres with the predicted error of each answer (sigma may be NULL: then it
 * is imp_asset_query_spheres). */
IMP_API imp_result imp_asset_query_spheres_sigma(const imp_asset* asset,
                                                 const imp_query_config* config, const float* a,
                                                 const float* ra, size_t ra_stride, const float* b,
                                                 const float* rb, size_t rb_stride, size_t count,
                                                 float* visibility, uint32_t* flags, float* sigma,
                                                 size_t* bad_shaft);

/* ------------------------------------------------------------------------------------------ */
/* Scenes                                                                                     */
/* ------------------------------------------------------------------------------------------ */

typedef struct imp_scene imp_scene; /* instances of assets in world space; opaque */

/* Scenes are built, committed, then queried:
 *
 *   imp_scene* scene;
 *   imp_scene_create(&scene);
 *   for (...) imp_scene_add_instance(scene, asset, xform, NULL);
 *   imp_scene_commit(scene);                  // builds the BVH over the instances
 *   imp_scene_query(scene, NULL, &shaft, &visibility, &flags);
 *
 * Any change (an instance added, a mask changed) uncommits the scene: queries then fail with
 * IMP_ERROR_SCENE_NOT_COMMITTED until the next imp_scene_commit(). Changes and commits are
 * not thread-safe against queries on the same scene; a committed scene is read-only and any
 * number of threads may query it at once. */

/* Creates an empty scene. Precondition: out_scene non-NULL. */
IMP_API imp_result imp_scene_create(imp_scene** out_scene);

/* Adds an instance of `asset` under the affine object-to-world transform `xform`, a 3x4
 * row-major matrix (world = xform[0..2] . p + xform[3], ...). Many instances may share one
 * asset; the asset must stay open while the scene exists. The transform must be finite and
 * invertible (|det| > 1e-12 times the cube of its largest entry; else
 * IMP_ERROR_INVALID_ARGUMENT and the scene is unchanged). Shafts are carried into object
 * space; their radii scale with the transform: exactly by 1/s for a uniform scale s; for a
 * non-uniform scale the envelope uses the largest stretch of the inverse (never culls a shaft
 * that could touch the instance) and the footprint keeps the area of the shaft's
 * cross-section (an ellipse replaced by the circle of the same area). The instance's mask is
 * IMP_MASK_ALL. *instance_id (may be NULL) receives the instance's index, 0, 1, ... in order
 * of addition. Uncommits the scene. Not thread-safe against queries on the same scene. */
IMP_API imp_result imp_scene_add_instance(imp_scene* scene, const imp_asset* asset,
                                          const float xform[12], uint32_t* instance_id);

/* Sets the 32-bit mask of instance `instance` (IMP_MASK_ALL when added): queries visit it
 * only when (mask & imp_query_config.instance_mask) != 0. Uncommits the scene.
 * IMP_ERROR_OUT_OF_RANGE for an id not returned by imp_scene_add_instance,
 * IMP_ERROR_INVALID_ARGUMENT for a NULL scene. Not thread-safe against queries. */
IMP_API imp_result imp_scene_set_instance_mask(imp_scene* scene, uint32_t instance, uint32_t mask);

/* Builds the scene's acceleration structure (a BVH over the instances' world boxes, O(N log N)
 * in the instance count; the same instances give the same tree). Required before queries;
 * call again after any change. An empty scene commits fine (and answers 1). Committing a
 * committed scene is a cheap no-op. Not thread-safe against queries on the same scene.
 * IMP_ERROR_INVALID_ARGUMENT for a NULL scene, IMP_ERROR_OUT_OF_MEMORY when the tree does not
 * fit (the scene stays uncommitted). */
IMP_API imp_result imp_scene_commit(imp_scene* scene);

/* The number of instances. */
IMP_API uint32_t imp_scene_instance_count(const imp_scene* scene);

/* Visibility of a world-space shaft through a committed scene: the product of the
 * visibilities of the instances it meets (occluders assumed uncorrelated), skipping
 * config->skip_instance and the instances whose mask shares no bit with
 * config->instance_mask; flags OR-ed over the instances met (IMP_FLAG_CULLED only when it
 * meets none). An empty scene answers 1. Instances are found through the BVH, so the cost
 * grows with the number of instances near the shaft, not with the scene's size; they are
 * met in an order fixed by the tree, so the answer is the same bits whatever the thread or
 * the call. With config->min_visibility > 0 the traversal stops as soon as the product falls
 * below it (answers below the cut are partial products; answers at or above it are the full
 * product). IMP_ERROR_SCENE_NOT_COMMITTED (outputs untouched) when the scene is not
 * committed. Other preconditions as imp_asset_query. */
IMP_API imp_result imp_scene_query(const imp_scene* scene, const imp_query_config* config,
                                   const imp_shaft* shaft, float* visibility, uint32_t* flags);

/* imp_scene_query over count shafts; layout as imp_asset_query_batch. Each answer is the
 * bits imp_scene_query gives for its shaft. Large batches through large scenes are answered
 * in chunks of up to 65536 shafts, each chunk in the order of its shafts' origins along a
 * space-filling curve (answers still land at their own index); the instances a chunk's shafts
 * meet are asked in batches of up to 1024 through imp_asset_query_batch. The order's buffers
 * take up to 1 MiB and a chunk's products and gathered instances up to about 0.7 MiB more,
 * and IMP_ERROR_OUT_OF_MEMORY is returned when they cannot be had (answers of earlier chunks
 * may already be written). */
IMP_API imp_result imp_scene_query_batch(const imp_scene* scene, const imp_query_config* config,
                                         const imp_shaft* shafts, size_t count, float* visibility,
                                         uint32_t* flags);

/* imp_asset_query_spheres through a scene: world-space pairs of balls, answered as
 * imp_scene_query_batch answers their shafts. Also IMP_ERROR_SCENE_NOT_COMMITTED (nothing
 * written, *bad_shaft = count) before any shaft is built. */
IMP_API imp_result imp_scene_query_spheres(const imp_scene* scene, const imp_query_config* config,
                                           const float* a, const float* ra, size_t ra_stride,
                                           const float* b, const float* rb, size_t rb_stride,
                                           size_t count, float* visibility, uint32_t* flags,
                                           size_t* bad_shaft);

/* imp_scene_query and imp_scene_query_batch with the predicted error (see
 * imp_asset_query_sigma; sigma may be NULL). The instances' sigmas combine as the errors of a
 * product of independent factors: var(V v) = var(V) v^2 + V^2 sigma_v^2, to first order. */
IMP_API imp_result imp_scene_query_sigma(const imp_scene* scene, const imp_query_config* config,
                                         const imp_shaft* shaft, float* visibility, uint32_t* flags,
                                         float* sigma);
IMP_API imp_result imp_scene_query_batch_sigma(const imp_scene* scene,
                                               const imp_query_config* config,
                                               const imp_shaft* shafts, size_t count,
                                               float* visibility, uint32_t* flags, float* sigma);
/* imp_scene_query_spheres with the predicted error of each answer (sigma may be NULL). */
IMP_API imp_result imp_scene_query_spheres_sigma(const imp_scene* scene,
                                                 const imp_query_config* config, const float* a,
                                                 const float* ra, size_t ra_stride, const float* b,
                                                 const float* rb, size_t rb_stride, size_t count,
                                                 float* visibility, uint32_t* flags, float* sigma,
                                                 size_t* bad_shaft);

/* Destroys a scene (not its assets). NULL is a no-op. */
IMP_API void imp_scene_destroy(imp_scene* scene);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* IMPOSTOR_IMPOSTOR_H */
