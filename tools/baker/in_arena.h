// Runs work in a TBB arena of a given size: the `--threads` of the tools.
#pragma once

#include <tbb/task_arena.h>

namespace pcso {

// f() with at most `threads` worker threads (0: TBB's default, all cores).
template <class F>
void in_arena(int threads, F&& f) {
  if (threads > 0) {
    tbb::task_arena arena(threads);
    arena.execute(f);
  } else {
    f();
  }
}

}  // namespace pcso
