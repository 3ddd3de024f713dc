/*
 * c_example -- the smallest C99 program that uses libimpostor: open a .pcso impostor, print
 * what it holds, and ask how much of a point-to-sphere shaft through it is blocked.
 *
 *   c_example ASSET.pcso
 *
 * Exits 0 on success, 1 on any error (with the library's message on stderr).
 */
#include <impostor/impostor.h>

#include <stdio.h>

int main(int argc, char** argv) {
  imp_asset* asset = NULL;
  imp_asset_info info;
  imp_shaft shaft;
  imp_result r;
  char err[512];
  float a[3], b[3], light_radius, visibility;
  uint32_t flags;
  int i;

  if (argc != 2) {
    fprintf(stderr, "usage: %s ASSET.pcso\n", argv[0]);
    return 1;
  }
  r = imp_asset_open_file(argv[1], NULL, &asset, err, sizeof err);
  if (r != IMP_OK) {
    fprintf(stderr, "c_example: %s (%s)\n", err, imp_result_string(r));
    return 1;
  }
  imp_asset_get_info(asset, &info);
  printf("%s: version %u.%u, %llu bytes, %u planes x %u levels, source '%s'\n", argv[1],
         (unsigned)info.version_major, (unsigned)info.version_minor,
         (unsigned long long)info.file_size, (unsigned)info.plane_count, (unsigned)info.level_count,
         info.source_name);
  printf("bbox [%g %g %g] - [%g %g %g], covering similarity %.3f\n", info.bbox_min[0],
         info.bbox_min[1], info.bbox_min[2], info.bbox_max[0], info.bbox_max[1], info.bbox_max[2],
         info.covering_similarity);

  /* A shading point below the object and a light of a tenth of its size above it, both two
   * box diagonals away from the centre: a p2c shaft straight through the middle. */
  light_radius = 0.0f;
  for (i = 0; i < 3; ++i) {
    float extent = info.bbox_max[i] - info.bbox_min[i];
    light_radius += 0.1f * extent / 3.0f;
    a[i] = b[i] = 0.5f * (info.bbox_min[i] + info.bbox_max[i]);
  }
  a[2] = info.bbox_min[2] - 2.0f * (info.bbox_max[2] - info.bbox_min[2]) - 1.0f;
  b[2] = info.bbox_max[2] + 2.0f * (info.bbox_max[2] - info.bbox_min[2]) + 1.0f;
  r = imp_shaft_point_to_sphere(a, b, light_radius, &shaft);
  if (r == IMP_OK) r = imp_asset_query(asset, NULL, &shaft, &visibility, &flags);
  if (r != IMP_OK) {
    fprintf(stderr, "c_example: query failed: %s\n", imp_result_string(r));
    imp_asset_close(asset);
    return 1;
  }
  printf("p2c shaft through the centre: visibility %.4f, flags 0x%x%s\n", visibility,
         (unsigned)flags,
         (flags & IMP_FLAG_UNRELIABLE_MASK) ? " (outside the reliable domain)" : "");
  imp_asset_close(asset);
  return 0;
}
