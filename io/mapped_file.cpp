#include "io/mapped_file.hpp"

#include <cerrno>
#include <cstring>
#include <utility>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

namespace swinglab::io {

MappedFile::~MappedFile() { release(); }

MappedFile::MappedFile(MappedFile&& other) noexcept
    : map_(std::exchange(other.map_, nullptr)), size_(std::exchange(other.size_, 0)) {}

MappedFile& MappedFile::operator=(MappedFile&& other) noexcept {
  if (this != &other) {
    release();
    map_ = std::exchange(other.map_, nullptr);
    size_ = std::exchange(other.size_, 0);
  }
  return *this;
}

void MappedFile::release() {
  if (map_ != nullptr) ::munmap(map_, size_);
  map_ = nullptr;
  size_ = 0;
}

std::expected<MappedFile, MappedFile::Error> MappedFile::open(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return std::unexpected(Error{std::string("cannot open: ") + std::strerror(errno)});
  std::expected<MappedFile, Error> mapped = of_descriptor(fd);
  ::close(fd);
  return mapped;
}

std::expected<MappedFile, MappedFile::Error> MappedFile::of_descriptor(int fd) {
  struct stat info {};
  if (::fstat(fd, &info) != 0) return std::unexpected(Error{std::string("cannot stat: ") + std::strerror(errno)});
  if (!S_ISREG(info.st_mode)) return std::unexpected(Error{"not a regular file", true});
  if (info.st_size == 0) return MappedFile{};
  const auto size = static_cast<std::size_t>(info.st_size);
  void* map = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
  if (map == MAP_FAILED) return std::unexpected(Error{std::string("cannot map: ") + std::strerror(errno)});
  ::madvise(map, size, MADV_SEQUENTIAL);  // a hint: read ahead, drop behind
  return MappedFile{map, size};
}

}  // namespace swinglab::io
