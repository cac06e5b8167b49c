// io::MappedFile: the bytes of a regular file, of an open descriptor that
// outlives its name, and the refusals for what cannot be mapped.
#include "io/mapped_file.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <fcntl.h>
#include <unistd.h>

#include <gtest/gtest.h>

namespace swinglab::io {
namespace {

std::filesystem::path scratch(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("swinglab-io-" + std::to_string(::getpid()) + "-" + name);
}

TEST(MappedFile, ViewsTheBytesOfAFile) {
  const std::filesystem::path path = scratch("bytes");
  std::string bytes = "t,mx,my\n";
  bytes.push_back('\0');  // binary content is mapped as it is
  bytes += std::string(70000, 'x');
  std::ofstream(path, std::ios::binary) << bytes;
  std::expected<MappedFile, MappedFile::Error> mapped = MappedFile::open(path.string());
  std::filesystem::remove(path);
  ASSERT_TRUE(mapped) << mapped.error().message;
  EXPECT_EQ(mapped->size(), bytes.size());
  EXPECT_TRUE(mapped->view() == bytes);
  // A move hands the map over; the source is empty.
  MappedFile moved = std::move(*mapped);
  EXPECT_TRUE(mapped->view().empty());
  EXPECT_TRUE(moved.view() == bytes);
}

TEST(MappedFile, AnEmptyFileIsAnEmptyView) {
  const std::filesystem::path path = scratch("empty");
  std::ofstream(path).close();
  std::expected<MappedFile, MappedFile::Error> mapped = MappedFile::open(path.string());
  std::filesystem::remove(path);
  ASSERT_TRUE(mapped) << mapped.error().message;
  EXPECT_TRUE(mapped->view().empty());
}

TEST(MappedFile, AnUnlinkedDescriptorStaysReadable) {
  const std::filesystem::path path = scratch("unlinked");
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_TRUNC, 0600);
  ASSERT_GE(fd, 0);
  ::unlink(path.c_str());
  const std::string bytes = "spooled body";
  ASSERT_EQ(::write(fd, bytes.data(), bytes.size()), static_cast<ssize_t>(bytes.size()));
  std::expected<MappedFile, MappedFile::Error> mapped = MappedFile::of_descriptor(fd);
  ::close(fd);  // the map outlives the descriptor
  ASSERT_TRUE(mapped) << mapped.error().message;
  EXPECT_EQ(mapped->view(), bytes);
}

TEST(MappedFile, RefusesWhatCannotBeMapped) {
  std::expected<MappedFile, MappedFile::Error> missing = MappedFile::open(scratch("missing").string());
  ASSERT_FALSE(missing);
  EXPECT_FALSE(missing.error().not_regular);
  EXPECT_NE(missing.error().message.find("cannot open"), std::string::npos) << missing.error().message;

  int pipe_ends[2];
  ASSERT_EQ(::pipe(pipe_ends), 0);
  std::expected<MappedFile, MappedFile::Error> pipe = MappedFile::of_descriptor(pipe_ends[0]);
  ::close(pipe_ends[0]);
  ::close(pipe_ends[1]);
  ASSERT_FALSE(pipe);
  EXPECT_TRUE(pipe.error().not_regular);

  std::expected<MappedFile, MappedFile::Error> folder =
      MappedFile::open(std::filesystem::temp_directory_path().string());
  ASSERT_FALSE(folder);
  EXPECT_TRUE(folder.error().not_regular);
}

}  // namespace
}  // namespace swinglab::io
