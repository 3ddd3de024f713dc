#include "mesh_loader.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <exception>
#include <filesystem>
#include <new>
#include <string>

#include "impostor/impostor.h"
#include "mesh_readers.h"
#include "mesh_validation.h"

namespace pcso {
namespace detail {

void SourceHash::add(const void* data, size_t size) {
  value_ = imp_checksum64(data, size, first_ ? 0 : value_);
  first_ = false;
}

std::string read_file_bytes(const std::string& path, const std::string& file_name,
                            uint64_t max_bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    throw InputError(file_name + ": cannot open " + path + ": " + std::strerror(errno));
  }
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    throw InputError(file_name + ": cannot stat " + path + ": " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode)) throw InputError(file_name + ": " + path + " is not a regular file");
  if (uint64_t(st.st_size) > max_bytes) {
    throw InputError(file_name + ": " + path + " is " + std::to_string(st.st_size) +
                     " bytes, over the limit of " + std::to_string(max_bytes) +
                     " bytes for a mesh (LoadLimits::max_file_bytes)");
  }
  std::string bytes(size_t(st.st_size), '\0');
  size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::read(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw InputError(file_name + ": read error: " + std::strerror(errno));
    if (n == 0) break;  // the file shrank while we read it: parse what is there
    done += size_t(n);
  }
  bytes.resize(done);
  return bytes;
}

}  // namespace detail

namespace {

std::string lower_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  for (char& c : ext) c = (c >= 'A' && c <= 'Z') ? char(c - 'A' + 'a') : c;
  return ext;
}

bool is_supported_extension(const std::string& ext) {
  return ext == ".obj" || ext == ".ply" || ext == ".off" || ext == ".stl" || ext == ".gltf" ||
         ext == ".glb";
}

// `path` is empty for a load from memory (no external glTF buffers).
Mesh read_by_extension(const std::string& path, const std::string& ext, const std::string& name,
                       std::string_view bytes, const LoadLimits& limits, LoadStats& stats,
                       detail::SourceHash& hash) {
  if (ext == ".obj") return detail::read_obj(name, bytes, stats);
  if (ext == ".ply") return detail::read_ply(name, bytes, stats);
  if (ext == ".off") return detail::read_off(name, bytes, stats);
  if (ext == ".stl") return detail::read_stl(name, bytes, stats);
  return detail::read_gltf(path, name, bytes, /*binary=*/ext == ".glb", limits, stats, hash);
}

// The common part of load_mesh and load_mesh_from_memory: `read_bytes` returns the main file.
template <class ReadBytes>
LoadedMesh load(const std::string& path, const std::string& name, const LoadLimits& limits,
                ReadBytes read_bytes) {
  LoadedMesh result;
  result.source_name = name;
  // Every failure leaves as InputError naming the file: parsers are not trusted to throw only
  // InputError, and a bad_alloc here means the input asked for more than we could give.
  try {
    const std::string ext = lower_extension(std::filesystem::path(name));
    if (!is_supported_extension(ext)) {
      throw InputError(name + ": unknown mesh file extension '" + ext +
                       "' (supported: .obj .ply .off .stl .gltf .glb)");
    }
    const std::string_view bytes = read_bytes();
    if (bytes.size() > limits.max_file_bytes) {
      throw InputError(name + ": " + std::to_string(bytes.size()) + " bytes, over the limit of " +
                       std::to_string(limits.max_file_bytes) +
                       " bytes for a mesh (LoadLimits::max_file_bytes)");
    }
    detail::SourceHash hash;
    hash.add(bytes.data(), bytes.size());
    result.mesh = read_by_extension(path, ext, name, bytes, limits, result.stats, hash);
    result.source_hash = hash.value();
    if (result.mesh.triangles.size() > limits.max_triangles) {
      throw InputError(name + ": " + std::to_string(result.mesh.triangles.size()) +
                       " triangles, over the limit of " + std::to_string(limits.max_triangles) +
                       " (LoadLimits::max_triangles)");
    }
    validate_mesh(result.mesh, result.stats, name);
  } catch (const InputError&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw InputError(name + ": out of memory while loading");
  } catch (const std::exception& e) {
    throw InputError(name + ": " + e.what());
  } catch (...) {
    throw InputError(name + ": unknown error while loading");
  }
  return result;
}

}  // namespace

LoadedMesh load_mesh(const std::string& path, const LoadLimits& limits) {
  const std::string name = std::filesystem::path(path).filename().string();
  std::string bytes;
  return load(path, name, limits, [&]() -> std::string_view {
    bytes = detail::read_file_bytes(path, name, limits.max_file_bytes);
    return bytes;
  });
}

LoadedMesh load_mesh_from_memory(const std::string& name, std::string_view bytes,
                                 const LoadLimits& limits) {
  const std::string file_name = std::filesystem::path(name).filename().string();
  return load(/*path=*/"", file_name, limits, [&] { return bytes; });
}

}  // namespace pcso
