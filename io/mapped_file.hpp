// A read-only view of a file's bytes through a memory map: the pages are read
// as a parser reaches them and, being clean file pages, can be dropped by the
// kernel again, so a file of any size costs no heap memory and no copy.
#pragma once

#include <cstddef>
#include <expected>
#include <string>
#include <string_view>

namespace swinglab::io {

class MappedFile {
 public:
  MappedFile() = default;  // empty
  ~MappedFile();
  MappedFile(MappedFile&& other) noexcept;
  MappedFile& operator=(MappedFile&& other) noexcept;
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;

  // Why a file was not mapped: the system's reason, and whether it is simply
  // not a regular file (a pipe, a device), which a caller may read another way.
  struct Error {
    std::string message;
    bool not_regular = false;
  };
  // Maps the regular file at path.
  static std::expected<MappedFile, Error> open(const std::string& path);

  // Maps what the open descriptor holds, from its start to its current size;
  // the descriptor stays the caller's (the map outlives its closing).
  static std::expected<MappedFile, Error> of_descriptor(int fd);

  std::string_view view() const { return {static_cast<const char*>(map_), size_}; }
  std::size_t size() const { return size_; }

 private:
  MappedFile(void* map, std::size_t size) : map_(map), size_(size) {}
  void release();

  // An empty file has no map: view() is empty.
  void* map_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace swinglab::io
