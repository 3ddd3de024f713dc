// `pcso verify`: full structural and checksum verification of .pcso files, for CI over whole
// asset libraries.
#pragma once

#include <string>
#include <vector>

#include "impostor/impostor.h"

namespace pcso {

struct VerifyResult {
  std::string path;
  bool ok = false;
  std::string reason;          // why it failed, naming the offending values; empty when ok
  imp_result result = IMP_OK;  // libimpostor's code for the failure

  // "OK path" or "FAIL path: reason".
  std::string line() const;
};

// Opens `path` with libimpostor (every count, offset, size and the records checksum) and
// checks every level's payload checksum and texel values (IMP_OPEN_VERIFY_PAYLOADS).
VerifyResult verify_asset(const std::string& path);

// One command-line argument's contribution: a file to verify, or why there is none.
struct AssetEntry {
  std::string path;
  std::string problem;  // empty: verify `path`; else a failure to report as is
};

// Expands command-line arguments in order: files as given, directories walked recursively
// for regular files named *.pcso (sorted, so the output is stable). An argument that does not
// exist, or a directory without any .pcso file, becomes an entry with a problem.
std::vector<AssetEntry> collect_assets(const std::vector<std::string>& arguments);

}  // namespace pcso
