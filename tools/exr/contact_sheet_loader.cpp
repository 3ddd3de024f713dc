// write_contact_sheet: opens libpcso_contact_sheet.so (contact_sheet.cpp, which links
// OpenImageIO) on first use, so that only `pcso inspect --contact-sheet` pays for loading
// OpenImageIO and its dependencies.
#include <dlfcn.h>
#include <unistd.h>

#include <cstdlib>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "contact_sheet.h"

namespace pcso {
namespace {

using EntryPoint = int (*)(const imp_asset*, const std::string*, const ContactSheetOptions*,
                           ContactSheetReport*, std::string*);

std::string executable_directory() {
  std::vector<char> buffer(4096);
  const ssize_t n = ::readlink("/proc/self/exe", buffer.data(), buffer.size() - 1);
  if (n <= 0) return "";
  const std::string exe(buffer.data(), size_t(n));
  return exe.substr(0, exe.find_last_of('/'));
}

// Where the module may be: $PCSO_CONTACT_SHEET_MODULE, the installed layout beside the
// running program (bin/../lib/pcso/), then the build tree this library was built in.
std::vector<std::string> module_candidates() {
  std::vector<std::string> paths;
  if (const char* env = std::getenv("PCSO_CONTACT_SHEET_MODULE"); env && *env) {
    paths.push_back(env);
  }
  if (const std::string dir = executable_directory(); !dir.empty()) {
    paths.push_back(dir + "/../" PCSO_CONTACT_SHEET_INSTALL_PATH);
  }
  paths.push_back(PCSO_CONTACT_SHEET_BUILD_PATH);
  return paths;
}

EntryPoint load_entry_point() {
  static std::once_flag once;
  static EntryPoint entry = nullptr;
  static std::string failure;
  std::call_once(once, [] {
    for (const std::string& path : module_candidates()) {
      if (::access(path.c_str(), R_OK) != 0) continue;
      void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);  // kept open for good
      if (handle == nullptr) {
        failure = "cannot load " + path + ": " + ::dlerror();
        return;
      }
      entry = reinterpret_cast<EntryPoint>(::dlsym(handle, "pcso_contact_sheet_v1"));
      if (entry == nullptr) failure = path + " has no entry point pcso_contact_sheet_v1";
      return;
    }
    failure = "the contact sheet module " PCSO_CONTACT_SHEET_FILE_NAME
              " is not installed (looked beside the program and in the build tree; set "
              "PCSO_CONTACT_SHEET_MODULE to its path)";
  });
  if (entry == nullptr) throw std::runtime_error(failure);
  return entry;
}

}  // namespace

ContactSheetReport write_contact_sheet(const imp_asset* asset, const std::string& path,
                                       const ContactSheetOptions& options) {
  const EntryPoint entry = load_entry_point();
  ContactSheetReport report;
  std::string error;
  if (entry(asset, &path, &options, &report, &error) != 0) throw std::runtime_error(error);
  return report;
}

}  // namespace pcso
