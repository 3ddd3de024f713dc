// Splitting one batch over many processes: `--shard I/N`, a Slurm job array or a Kubernetes
// Indexed Job. Every shard builds the same sorted asset list and keeps the entries whose key
// hashes to its index, so the shards need no coordination beyond a shared file system.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

namespace pcso::batch {

struct Shard {
  uint32_t index = 0;  // 0 <= index < count
  uint32_t count = 1;
  std::string source;  // where it came from, for messages and the report ("--shard", ...)
};

// Parses "I/N" (0 <= I < N). Throws BatchInputError.
Shard parse_shard(const std::string& text);

// Looks up an environment variable; nullptr when unset. Tests pass a fake environment.
using EnvLookup = std::function<const char*(const char*)>;

// The shard this process bakes, first match wins:
//   1. `shard_option` ("I/N", from --shard) when non-empty;
//   2. Slurm job array: index SLURM_ARRAY_TASK_ID (as is: use --array=0-(N-1));
//   3. Kubernetes Indexed Job: index JOB_COMPLETION_INDEX;
//   4. any other launcher: index PCSO_SHARD_INDEX;
//   5. otherwise the whole batch, 0/1.
// The count of 2-4 is `count_option` (from --shard-count; 0 = not given), else
// PCSO_SHARD_COUNT, else (Slurm only) SLURM_ARRAY_TASK_COUNT. Kubernetes does not export the
// Job's `completions`: set PCSO_SHARD_COUNT to it. Throws BatchInputError for malformed or
// inconsistent values (an index without a count, an index past the count), naming them.
Shard resolve_shard(const std::string& shard_option, uint32_t count_option, const EnvLookup& env);

// Whether the asset with shard key `key` (its path relative to its input root) belongs to
// `shard`: XXH64 of the key modulo the count. The key, not the list position, decides, so an
// asset stays on its shard when others are added or removed.
bool in_shard(const std::string& key, const Shard& shard);

}  // namespace pcso::batch
