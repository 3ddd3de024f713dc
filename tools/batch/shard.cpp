#include "shard.h"

#include "asset_list.h"
#include "impostor/impostor.h"

namespace pcso::batch {
namespace {

// The value of a numeric variable; 0 and *present false when it is unset or empty.
uint32_t env_u32(const EnvLookup& env, const char* name, bool* present) {
  const char* v = env(name);
  *present = v && *v;
  if (!*present) return 0;
  uint32_t n = 0;
  if (!parse_decimal(v, &n)) {
    throw BatchInputError(std::string(name) + "=" + v + " is not a non-negative integer");
  }
  return n;
}

Shard checked(uint32_t index, uint32_t count, std::string source) {
  if (count == 0) throw BatchInputError(source + ": the shard count must be at least 1");
  if (index >= count) {
    throw BatchInputError(source + ": shard index " + std::to_string(index) +
                          " is not below the shard count " + std::to_string(count));
  }
  return {index, count, std::move(source)};
}

}  // namespace

Shard parse_shard(const std::string& text) {
  const size_t slash = text.find('/');
  uint32_t index = 0, count = 0;
  if (slash == std::string::npos || !parse_decimal(text.substr(0, slash), &index) ||
      !parse_decimal(text.substr(slash + 1), &count)) {
    throw BatchInputError("--shard " + text + ": expected I/N, e.g. 0/4");
  }
  return checked(index, count, "--shard " + text);
}

Shard resolve_shard(const std::string& shard_option, uint32_t count_option, const EnvLookup& env) {
  if (!shard_option.empty()) {
    if (count_option != 0) throw BatchInputError("give either --shard I/N or --shard-count");
    return parse_shard(shard_option);
  }
  bool have = false;
  const uint32_t env_count = env_u32(env, "PCSO_SHARD_COUNT", &have);
  const uint32_t count = count_option ? count_option : env_count;
  // The array task ID is the shard index as it is: a rerun of some tasks (--array=3,7) then
  // bakes the same shards as the first run did, given the same --shard-count.
  const uint32_t slurm_id = env_u32(env, "SLURM_ARRAY_TASK_ID", &have);
  if (have) {
    const uint32_t slurm_count = env_u32(env, "SLURM_ARRAY_TASK_COUNT", &have);
    if (count == 0 && slurm_count == 0) {
      throw BatchInputError(
          "SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not: give --shard-count");
    }
    return checked(slurm_id, count ? count : slurm_count, "SLURM_ARRAY_TASK_ID");
  }
  for (const char* name : {"JOB_COMPLETION_INDEX", "PCSO_SHARD_INDEX"}) {
    const uint32_t index = env_u32(env, name, &have);
    if (!have) continue;
    if (count == 0) {
      throw BatchInputError(std::string(name) +
                            " is set but the shard count is not: set PCSO_SHARD_COUNT (the "
                            "Job's completions) or give --shard-count");
    }
    return checked(index, count, name);
  }
  if (count_option) {
    throw BatchInputError(
        "--shard-count needs a shard index: --shard I/N or one of "
        "SLURM_ARRAY_TASK_ID, JOB_COMPLETION_INDEX, PCSO_SHARD_INDEX");
  }
  return {0, 1, ""};
}

bool in_shard(const std::string& key, const Shard& shard) {
  if (shard.count <= 1) return true;
  return imp_checksum64(key.data(), key.size(), 0) % shard.count == shard.index;
}

}  // namespace pcso::batch
