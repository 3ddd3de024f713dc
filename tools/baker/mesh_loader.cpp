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

std::string read_file_bytes(const std::string& path, const std::string& file_name) {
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

Mesh read_by_extension(const std::string& path, const std::string& ext, const std::string& name,
                       const std::string& bytes, LoadStats& stats, detail::SourceHash& hash) {
  if (ext == ".obj") return detail::read_obj(name, bytes, stats);
  if (ext == ".ply") return detail::read_ply(name, bytes, stats);
  if (ext == ".off") return detail::read_off(name, bytes, stats);
  if (ext == ".stl") return detail::read_stl(name, bytes, stats);
  if (ext == ".gltf") return detail::read_gltf(path, name, bytes, /*binary=*/false, stats, hash);
  return detail::read_gltf(path, name, bytes, /*binary=*/true, stats, hash);  // ".glb"
}

}  // namespace

LoadedMesh load_mesh(const std::string& path) {
  const std::filesystem::path fs_path(path);
  LoadedMesh result;
  result.source_name = fs_path.filename().string();
  const std::string& name = result.source_name;
  // Every failure leaves as InputError naming the file: parsers are not trusted to throw only
  // InputError, and a bad_alloc here means the input asked for more than we could give.
  try {
    const std::string ext = lower_extension(fs_path);
    if (!is_supported_extension(ext)) {
      throw InputError(name + ": unknown mesh file extension '" + ext +
                       "' (supported: .obj .ply .off .stl .gltf .glb)");
    }
    const std::string bytes = detail::read_file_bytes(path, name);
    detail::SourceHash hash;
    hash.add(bytes.data(), bytes.size());
    result.mesh = read_by_extension(path, ext, name, bytes, result.stats, hash);
    result.source_hash = hash.value();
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

}  // namespace pcso
