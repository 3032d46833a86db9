#include "io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <cstring>
#include <memory>

#include "safetensors.h"

namespace mg {
namespace {

std::string errno_text(int e) { return e == ENOSPC ? "disk full" : e == EDQUOT ? "disk quota exceeded" : std::strerror(e); }

class Fd {
 public:
  explicit Fd(int fd = -1) : fd_(fd) {}
  ~Fd() { if (fd_ >= 0) ::close(fd_); }
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  int get() const { return fd_; }
  int release() { int f = fd_; fd_ = -1; return f; }

 private:
  int fd_;
};

// A file opened for reading, with its size when it is a regular file.
struct InFile {
  std::unique_ptr<Fd> fd;
  bool regular = false;
  size_t size = 0;
};

Status open_for_read(const std::string& path, size_t max_bytes, InFile* f) {
  auto fd = std::make_unique<Fd>(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd->get() < 0) return errorf("cannot open %s: %s", quote(path, 200).c_str(), std::strerror(errno));
  struct stat st;
  if (::fstat(fd->get(), &st) != 0) return errorf("cannot read %s: %s", quote(path, 200).c_str(), std::strerror(errno));
  if (S_ISDIR(st.st_mode)) return errorf("%s is a folder, not a file", quote(path, 200).c_str());
  f->regular = S_ISREG(st.st_mode);
  f->size = f->regular ? static_cast<size_t>(st.st_size) : 0;
  if (f->regular && f->size > max_bytes) return errorf("%s is %zu bytes, larger than the %zu this input can be", quote(path, 200).c_str(), f->size, max_bytes);
  f->fd = std::move(fd);
  return Status();
}

// Appends up to n bytes; *got says how many arrived (fewer at end of file).
Status read_some(int fd, const std::string& path, size_t n, std::string* s, size_t* got) {
  const size_t start = s->size();
  s->resize(start + n);
  size_t have = 0;
  while (have < n) {
    ssize_t r = ::read(fd, &(*s)[start + have], n - have);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) {
      s->resize(start + have);
      return errorf("error reading %s: %s", quote(path, 200).c_str(), std::strerror(errno));
    }
    if (r == 0) break;
    have += static_cast<size_t>(r);
  }
  s->resize(start + have);
  *got = have;
  return Status();
}

}  // namespace

Status file_read(const std::string& path, std::string* out, size_t max_bytes, const std::function<Status(std::string_view)>& check_start) {
  InFile f;
  MG_TRY(open_for_read(path, max_bytes, &f));
  const int fd = f.fd->get();
  std::string s;
  if (f.regular) s.reserve(f.size);
  const size_t chunk = size_t(1) << 16;
  bool checked = !check_start;
  while (true) {
    size_t got = 0;
    MG_TRY(read_some(fd, path, std::min(chunk, max_bytes + 1 - s.size()), &s, &got));
    if (!checked && (s.size() >= chunk || got == 0)) {
      Status st = check_start(std::string_view(s).substr(0, chunk));
      if (!st) return Status::error(quote(path, 200) + ": " + st.message());
      checked = true;
    }
    if (s.size() > max_bytes) return errorf("%s is larger than the %zu bytes this input can be", quote(path, 200).c_str(), max_bytes);
    if (got == 0) break;
  }
  *out = std::move(s);
  return Status();
}

Status file_read_safetensors(const std::string& path, std::string* out, size_t max_bytes) {
  InFile f;
  MG_TRY(open_for_read(path, max_bytes, &f));
  const int fd = f.fd->get();
  std::string s;
  size_t got = 0;
  MG_TRY(read_some(fd, path, 8, &s, &got));
  uint64_t header = 0, total = 0;
  Status st = safetensors_header_length(reinterpret_cast<const uint8_t*>(s.data()), s.size(), &header);
  if (st && 8 + header > max_bytes) st = errorf("its header alone is %llu bytes", static_cast<unsigned long long>(header));
  if (st) st = read_some(fd, path, static_cast<size_t>(header), &s, &got);
  if (st) st = safetensors_span(reinterpret_cast<const uint8_t*>(s.data()), s.size(), &total);
  if (st && total > max_bytes) st = errorf("its header describes %llu bytes, more than the %zu this input can be", static_cast<unsigned long long>(total), max_bytes);
  if (st && f.regular && total > f.size) st = errorf("its header describes %llu bytes but the file has %zu (truncated?)", static_cast<unsigned long long>(total), f.size);
  if (st) {
    s.reserve(static_cast<size_t>(total));
    st = read_some(fd, path, static_cast<size_t>(total) - s.size(), &s, &got);
  }
  if (st && s.size() < total) st = errorf("the file ends after %zu of the %llu bytes its header describes (truncated?)", s.size(), static_cast<unsigned long long>(total));
  if (!st) return Status::error(quote(path, 200) + ": " + st.message());
  *out = std::move(s);
  return Status();
}

Status file_write_atomic(const std::string& path_in, const std::string& bytes) {
  std::string path = path_in;
  struct stat st;
  if (::lstat(path.c_str(), &st) == 0 && S_ISLNK(st.st_mode)) {
    char* real = ::realpath(path.c_str(), nullptr);
    if (!real) return errorf("%s is a symbolic link to nothing (%s); not writing through it", quote(path, 200).c_str(), std::strerror(errno));
    path = real;
    std::free(real);
  }
  if (::stat(path.c_str(), &st) == 0) {
    if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)) {  // a stream: write in place, there is nothing to replace
      Fd fd(::open(path.c_str(), O_WRONLY | O_CLOEXEC));
      if (fd.get() < 0) return errorf("cannot open %s: %s", quote(path, 200).c_str(), std::strerror(errno));
      for (size_t done = 0; done < bytes.size();) {
        ssize_t w = ::write(fd.get(), bytes.data() + done, bytes.size() - done);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) return errorf("cannot write %s: %s", quote(path, 200).c_str(), errno_text(w < 0 ? errno : EIO).c_str());
        done += static_cast<size_t>(w);
      }
      return Status();
    }
    if (!S_ISREG(st.st_mode))
      return errorf("%s exists and is not a regular file (a folder, socket or block device); not replacing it", quote(path, 200).c_str());
  }
  const std::string tmp = path + ".tmp." + std::to_string(getpid());
  Fd fd(::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_NOFOLLOW | O_CLOEXEC, 0666));
  if (fd.get() < 0) return errorf("cannot create %s: %s", quote(tmp, 200).c_str(), errno_text(errno).c_str());
  int err = 0;
  for (size_t done = 0; done < bytes.size() && !err;) {
    ssize_t w = ::write(fd.get(), bytes.data() + done, bytes.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) err = w < 0 ? errno : EIO;
    else done += static_cast<size_t>(w);
  }
  if (!err && ::fsync(fd.get()) != 0) err = errno;
  if (::close(fd.release()) != 0 && !err) err = errno;
  if (!err && std::rename(tmp.c_str(), path.c_str()) != 0) err = errno;
  if (err) {
    ::unlink(tmp.c_str());
    return errorf("cannot write %s: %s", quote(path, 200).c_str(), errno_text(err).c_str());
  }
  return Status();
}

uint64_t checksum64(const void* bytes, size_t n) {
  const unsigned char* p = static_cast<const unsigned char*>(bytes);
  uint64_t h = 0xcbf29ce484222325ull ^ n;
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    uint64_t w;
    std::memcpy(&w, p + i, 8);
    h = (h ^ w) * 0x100000001b3ull;
    h ^= h >> 29;
  }
  for (; i < n; ++i) h = (h ^ p[i]) * 0x100000001b3ull;
  h ^= h >> 33;  // final avalanche (splitmix64's)
  h *= 0xff51afd7ed558ccdull;
  h ^= h >> 33;
  return h;
}

std::vector<std::string> split_tabs(const std::string& line) {
  std::vector<std::string> f;
  size_t b = 0;
  while (true) {
    size_t t = line.find('\t', b);
    f.push_back(line.substr(b, t == std::string::npos ? std::string::npos : t - b));
    if (t == std::string::npos) return f;
    b = t + 1;
  }
}

std::string path_dirname(const std::string& p) {
  size_t s = p.find_last_of('/');
  if (s == std::string::npos) return ".";
  if (s == 0) return "/";
  return p.substr(0, s);
}

std::string path_join(const std::string& dir, const std::string& rel) {
  if (!rel.empty() && rel[0] == '/') return rel;
  if (dir.empty() || dir == ".") return rel;
  return dir + "/" + rel;
}

}  // namespace mg
