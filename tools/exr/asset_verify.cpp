#include "asset_verify.h"

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "impostor/impostor.hpp"

namespace pcso {

namespace fs = std::filesystem;

std::string VerifyResult::line() const {
  return ok ? "OK " + path : "FAIL " + path + ": " + reason;
}

VerifyResult verify_asset(const std::string& path) {
  VerifyResult result;
  result.path = path;
  imp_open_options options = imp_open_options_default();
  options.flags |= IMP_OPEN_VERIFY_PAYLOADS;
  try {
    impostor::Asset::open_file(path, options);
  } catch (const impostor::Error& e) {
    std::string reason = e.what();
    // libimpostor prefixes the path; the line already starts with it.
    if (reason.compare(0, path.size() + 2, path + ": ") == 0) reason.erase(0, path.size() + 2);
    result.reason = reason;
    result.result = e.code();
    return result;
  }
  result.ok = true;
  return result;
}

std::vector<AssetEntry> collect_assets(const std::vector<std::string>& arguments) {
  std::vector<AssetEntry> entries;
  for (const std::string& arg : arguments) {
    std::error_code ec;
    if (fs::is_directory(arg, ec)) {
      std::vector<std::string> found;
      fs::recursive_directory_iterator it(arg, fs::directory_options::skip_permission_denied, ec);
      for (; !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
        if (it->is_regular_file(ec) && it->path().extension() == ".pcso") {
          found.push_back(it->path().string());
        }
      }
      if (ec) {
        entries.push_back({arg, "cannot walk the directory: " + ec.message()});
      } else if (found.empty()) {
        entries.push_back({arg, "no .pcso files in this directory"});
      } else {
        std::sort(found.begin(), found.end());
        for (std::string& f : found) entries.push_back({std::move(f), ""});
      }
    } else if (fs::exists(arg, ec)) {
      entries.push_back({arg, ""});
    } else {
      entries.push_back({arg, "no such file or directory"});
    }
  }
  return entries;
}

}  // namespace pcso
