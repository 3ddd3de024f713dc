// libimpostor's queries on threads with small stacks, as renderers' job systems run them
// (fibers and task threads of 64 KiB to 1 MiB): every query entry point, on assets of every
// shape (BC4 read in place and decoded, with depth, a tree of impostors) and on a scene of
// many instances, from a thread whose stack is kQueryStackBytes. An overflow crashes the
// test; the answers must equal those of the main thread.
#include <gtest/gtest.h>
#include <pthread.h>

#include <functional>
#include <random>
#include <vector>

#include "bake.h"
#include "every_answer.h"
#include "generated_meshes.h"
#include "impostor/impostor.h"
#include "impostor/impostor.hpp"
#include "sanitized.h"

namespace {

// What impostor.h promises (the queries measured about 84 KiB: 80 KiB crashed this test, 88
// passed). Sanitizer builds put redzones around every stack object, so they get more.
constexpr size_t kQueryStackBytes = (pcso::test::kSanitized ? 512 : 128) * 1024;

// Runs `work` on a new thread with a stack of `bytes` and waits for it.
void on_stack_of(size_t bytes, const std::function<void()>& work) {
  pthread_attr_t attr;
  ASSERT_EQ(pthread_attr_init(&attr), 0);
  auto run = [](void* p) -> void* {
    (*static_cast<const std::function<void()>*>(p))();
    return nullptr;
  };
  pthread_t thread;
  const int sized = pthread_attr_setstacksize(&attr, bytes);
  const int created =
      sized != 0 ? sized
                 : pthread_create(&thread, &attr, run, const_cast<std::function<void()>*>(&work));
  pthread_attr_destroy(&attr);
  ASSERT_EQ(sized, 0);
  ASSERT_EQ(created, 0);
  ASSERT_EQ(pthread_join(thread, nullptr), 0);
}

// Ends of every kind around a scene of spacing `spread`: far, near, inside boxes, as rays
// (both radii 0), cones and frusta.
pcso::test::ShaftEnds mixed_ends(size_t count, float spread) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f), radius(0.0f, 0.5f);
  pcso::test::ShaftEnds e;
  for (size_t i = 0; i < count; ++i) {
    for (int k = 0; k < 3; ++k) {
      e.a.push_back(spread * unit(rng));
      e.b.push_back(spread * unit(rng) + (k == 1 ? 3.0f : 0.0f));
    }
    e.ra.push_back(i % 3 == 2 ? radius(rng) : 0.0f);
    e.rb.push_back(i % 3 == 0 ? 0.0f : radius(rng));
  }
  return e;
}

// Bakes `settings` of two overlapping balls, opens it (`flags`), places 400
// instances on a 20 x 20 grid, and asks everything on the main thread and on a small stack.
void expect_small_stack_answers(const pcso::BakeSettings& settings, uint32_t flags) {
  const pcso::LoadedMesh mesh = pcso::test::two_balls(1.0, {0, 0, 0}, {1.6, 0.3, 0}, 12, 24);
  const std::vector<uint8_t> bytes = pcso::bake_impostor(mesh, settings);
  imp_open_options options = imp_open_options_default();
  options.flags = flags;
  const impostor::Asset asset = impostor::Asset::open_memory(bytes.data(), bytes.size(), options);
  impostor::Scene scene;
  for (int i = 0; i < 400; ++i) {
    const float x = 4.0f * float(i % 20 - 10), z = 4.0f * float(i / 20 - 10);
    scene.add(asset, {1, 0, 0, x, 0, 1, 0, 0, 0, 0, 1, z});
  }
  scene.commit();
  const pcso::test::ShaftEnds ends = mixed_ends(1500, 40.0f);
  const std::vector<pcso::test::Answers> want =
      pcso::test::every_answer(asset.get(), scene.get(), ends);
  std::vector<pcso::test::Answers> got;
  on_stack_of(kQueryStackBytes,
              [&] { got = pcso::test::every_answer(asset.get(), scene.get(), ends); });
  ASSERT_EQ(got.size(), want.size());
  for (size_t k = 0; k < want.size(); ++k) EXPECT_TRUE(got[k] == want[k]) << "entry point " << k;
  size_t occluded = 0;
  for (float v : want.back().visibility) occluded += v < 0.9f;
  EXPECT_GT(occluded, ends.ra.size() / 20);  // the scene's shafts do meet instances
}

TEST(SmallStacks, TheDefaultBakeReadInPlace) {
  expect_small_stack_answers(pcso::BakeSettings{}, 0);
}

TEST(SmallStacks, TheDefaultBakeDecodedWithDepth) {
  pcso::BakeSettings s;
  s.depth = true;
  expect_small_stack_answers(s, IMP_OPEN_DECODE_BLOCKS);
}

TEST(SmallStacks, ATreeOfImpostors) {
  pcso::BakeSettings s;
  s.leaf_triangles = 24;  // a deep tree: the descent's recursion
  s.planes = 32;
  s.resolution = 32;
  expect_small_stack_answers(s, 0);
}

}  // namespace
