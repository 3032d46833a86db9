// The front ends' file side (native_train/io.h): bounded reads, writes that
// never replace what is not a regular file, checksums.
#include <catch2/catch.hpp>
#include <fcntl.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <cstdlib>

#include "bvh.h"
#include "io.h"
#include "test_util.h"

namespace {
std::string temp_dir() {
  char tmpl[] = "/tmp/mg_io_XXXXXX";
  REQUIRE(mkdtemp(tmpl) != nullptr);
  return tmpl;
}
}  // namespace

// Issue 14 (5): /dev/zero, /dev/urandom and a 3 GiB sparse file were read up
// to 2 GiB before the size limit refused them.
TEST_CASE("io: reads are refused before they allocate past the caller's limit", "[io][bad][hostile]") {
  std::string s;
  mg::Status st = mg::file_read("/dev/zero", &s, 1 << 20);
  CHECK_THAT(st.message(), Catch::Contains("larger than the 1048576 bytes"));
  st = mg::file_read_safetensors("/dev/zero", &s, mg::kMaxModelBytes);
  CHECK_THAT(st.message(), Catch::Contains("header is empty"));
  st = mg::file_read_safetensors("/dev/urandom", &s, mg::kMaxModelBytes);
  CHECK_FALSE(st.ok());
  CHECK(s.empty());
  const std::string dir = temp_dir(), sparse = dir + "/sparse.safetensors";
  {
    int fd = ::open(sparse.c_str(), O_WRONLY | O_CREAT, 0644);
    REQUIRE(fd >= 0);
    REQUIRE(::ftruncate(fd, 3LL << 30) == 0);  // 3 GiB of holes: nothing is written
    ::close(fd);
  }
  st = mg::file_read(sparse, &s, mg::kMaxModelBytes);
  CHECK_THAT(st.message(), Catch::Contains("is 3221225472 bytes"));
  st = mg::file_read_safetensors(sparse, &s, mg::kMaxModelBytes);
  CHECK_THAT(st.message(), Catch::Contains("is 3221225472 bytes"));
  // A BVH reader's start check stops at the first 64 KiB of zeros.
  st = mg::file_read("/dev/zero", &s, mg::kMaxBvhBytes, mg::bvh_check_start);
  CHECK_THAT(st.message(), Catch::Contains("not a BVH file"));
  CHECK_THAT(mg::file_read(dir, &s, 100).message(), Catch::Contains("is a folder"));
  // A header claiming more than the file holds, and one claiming more than the limit.
  const std::string model = read_src("models/tiny.safetensors");
  REQUIRE(mg::file_write_atomic(dir + "/cut.safetensors", model.substr(0, model.size() - 10)).ok());
  CHECK_THAT(mg::file_read_safetensors(dir + "/cut.safetensors", &s, mg::kMaxModelBytes).message(), Catch::Contains("truncated"));
  REQUIRE(mg::file_write_atomic(dir + "/ok.safetensors", model).ok());
  CHECK_THAT(mg::file_read_safetensors(dir + "/ok.safetensors", &s, 1000).message(), Catch::Contains("larger than"));
  REQUIRE(mg::file_read_safetensors(dir + "/ok.safetensors", &s, mg::kMaxModelBytes).ok());
  CHECK(s == model);
  std::system(("rm -rf " + dir).c_str());
}

// Issue 14 (2): the atomic write renamed its temporary file over whatever
// was at the path: a device node or a symbolic link became a regular file.
TEST_CASE("io: writes replace regular files only, follow links, stream into devices", "[io][bad][hostile]") {
  const std::string dir = temp_dir();
  struct stat st;
  // A symbolic link stays a link; its target gets the bytes.
  REQUIRE(mg::file_write_atomic(dir + "/target.bvh", "old").ok());
  REQUIRE(::symlink((dir + "/target.bvh").c_str(), (dir + "/link.bvh").c_str()) == 0);
  REQUIRE(mg::file_write_atomic(dir + "/link.bvh", "new").ok());
  REQUIRE(::lstat((dir + "/link.bvh").c_str(), &st) == 0);
  CHECK(S_ISLNK(st.st_mode));
  std::string s;
  REQUIRE(mg::file_read(dir + "/target.bvh", &s, 100).ok());
  CHECK(s == "new");
  // A dangling link is refused, not replaced.
  REQUIRE(::symlink((dir + "/nothing").c_str(), (dir + "/dangling").c_str()) == 0);
  CHECK_THAT(mg::file_write_atomic(dir + "/dangling", "x").message(), Catch::Contains("link to nothing"));
  REQUIRE(::lstat((dir + "/dangling").c_str(), &st) == 0);
  CHECK(S_ISLNK(st.st_mode));
  // A FIFO is written into, and stays a FIFO.
  const std::string fifo = dir + "/fifo";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  int rd = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  REQUIRE(rd >= 0);
  REQUIRE(mg::file_write_atomic(fifo, "through the pipe").ok());
  char buf[64] = {};
  CHECK(::read(rd, buf, sizeof buf) == 16);
  ::close(rd);
  CHECK(std::string(buf) == "through the pipe");
  REQUIRE(::stat(fifo.c_str(), &st) == 0);
  CHECK(S_ISFIFO(st.st_mode));
  // A copy of /dev/full (a character device; needs CAP_MKNOD) reports the full disk and stays a device.
  const std::string full = dir + "/full";
  if (::mknod(full.c_str(), S_IFCHR | 0666, makedev(1, 7)) == 0) {
    CHECK_THAT(mg::file_write_atomic(full, "x").message(), Catch::Contains("disk full"));
    REQUIRE(::stat(full.c_str(), &st) == 0);
    CHECK(S_ISCHR(st.st_mode));
  } else {
    WARN("mknod not permitted here: the /dev/full copy case is skipped (the FIFO case covers devices)");
  }
  // A folder is refused; no temporary file is left anywhere.
  CHECK_THAT(mg::file_write_atomic(dir, "x").message(), Catch::Contains("not a regular file"));
  CHECK(std::system(("test -z \"$(ls " + dir + " | grep tmp)\"").c_str()) == 0);
  std::system(("rm -rf " + dir).c_str());
}

TEST_CASE("io: the checksum sees every flipped byte", "[io]") {
  std::string b(100003, 'a');
  for (size_t i = 0; i < b.size(); ++i) b[i] = static_cast<char>(i * 131 % 251);
  const uint64_t h = mg::checksum64(b.data(), b.size());
  CHECK(mg::checksum64(b.data(), b.size()) == h);
  for (size_t i : {size_t(0), size_t(7), size_t(8), b.size() / 2, b.size() - 1}) {
    std::string c = b;
    c[i] = static_cast<char>(c[i] ^ 1);
    CHECK(mg::checksum64(c.data(), c.size()) != h);
  }
  CHECK(mg::checksum64(b.data(), b.size() - 1) != h);
}
