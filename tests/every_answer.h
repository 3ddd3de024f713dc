// Every answer a renderer can get for a set of shafts, for tests that hold two ways of
// answering to the same bits (two opens of one file, the main thread and a small stack): the
// asset's batch on every SIMD path, its single queries and its sphere form, and a scene's
// batch, single queries and sphere form, all with sigma.
#pragma once

#include <gtest/gtest.h>

#include <cstring>
#include <utility>
#include <vector>

#include "impostor/impostor.h"

namespace pcso::test {

// Shaft ends: a and b as xyz triples and their ball radii (0: a point).
struct ShaftEnds {
  std::vector<float> a, ra, b, rb;
  size_t size() const { return ra.size(); }
};

struct Answers {
  std::vector<float> visibility, sigma;
  std::vector<uint32_t> flags;
  explicit Answers(size_t n) : visibility(n), sigma(n), flags(n) {}
  bool operator==(const Answers& o) const {  // bit for bit
    return visibility.size() == o.visibility.size() &&
           std::memcmp(visibility.data(), o.visibility.data(), visibility.size() * 4) == 0 &&
           std::memcmp(sigma.data(), o.sigma.data(), sigma.size() * 4) == 0 && flags == o.flags;
  }
};

// The shafts of `ends`, as the sphere forms build them.
inline std::vector<imp_shaft> shafts_of(const ShaftEnds& e) {
  std::vector<imp_shaft> shafts(e.size());
  for (size_t i = 0; i < e.size(); ++i) {
    EXPECT_EQ(imp_shaft_sphere_to_sphere(&e.a[3 * i], e.ra[i], &e.b[3 * i], e.rb[i], &shafts[i]),
              IMP_OK)
        << "shaft " << i;
  }
  return shafts;
}

// One query a shaft (`query` is imp_asset_query_sigma or imp_scene_query_sigma).
template <typename Target, typename Query>
Answers one_by_one(const Target* target, Query query, const std::vector<imp_shaft>& shafts) {
  Answers out(shafts.size());
  for (size_t i = 0; i < shafts.size(); ++i) {
    EXPECT_EQ(query(target, nullptr, &shafts[i], &out.visibility[i], &out.flags[i], &out.sigma[i]),
              IMP_OK);
  }
  return out;
}

// The sphere form (`query` is imp_asset_query_spheres_sigma or imp_scene_query_spheres_sigma).
template <typename Target, typename Query>
Answers by_spheres(const Target* target, Query query, const ShaftEnds& e) {
  Answers out(e.size());
  EXPECT_EQ(query(target, nullptr, e.a.data(), e.ra.data(), 1, e.b.data(), e.rb.data(), 1, e.size(),
                  out.visibility.data(), out.flags.data(), out.sigma.data(), nullptr),
            IMP_OK);
  return out;
}

inline std::vector<Answers> every_answer(const imp_asset* asset, const imp_scene* scene,
                                         const ShaftEnds& ends) {
  const std::vector<imp_shaft> shafts = shafts_of(ends);
  const size_t n = shafts.size();
  std::vector<Answers> out;
  for (const uint32_t simd : {IMP_SIMD_SCALAR, IMP_SIMD_SSE2, IMP_SIMD_AVX2}) {
    imp_query_config config = imp_query_config_default();
    config.simd = simd;
    Answers batch(n);
    EXPECT_EQ(imp_asset_query_batch_sigma(asset, &config, shafts.data(), n, batch.visibility.data(),
                                          batch.flags.data(), batch.sigma.data()),
              IMP_OK);
    out.push_back(std::move(batch));
  }
  out.push_back(one_by_one(asset, imp_asset_query_sigma, shafts));
  out.push_back(by_spheres(asset, imp_asset_query_spheres_sigma, ends));
  Answers scene_batch(n);
  EXPECT_EQ(
      imp_scene_query_batch_sigma(scene, nullptr, shafts.data(), n, scene_batch.visibility.data(),
                                  scene_batch.flags.data(), scene_batch.sigma.data()),
      IMP_OK);
  out.push_back(std::move(scene_batch));
  out.push_back(one_by_one(scene, imp_scene_query_sigma, shafts));
  out.push_back(by_spheres(scene, imp_scene_query_spheres_sigma, ends));
  return out;
}

}  // namespace pcso::test
