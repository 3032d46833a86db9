#include "io.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace mg {

Status file_read(const std::string& path, std::string* out, size_t max_bytes) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return errorf("cannot open '%s': %s", path.c_str(), std::strerror(errno));
  std::string s;
  char buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) {
    if (s.size() + n > max_bytes) {
      std::fclose(f);
      return errorf("'%s' is larger than %zu bytes", path.c_str(), max_bytes);
    }
    s.append(buf, n);
  }
  bool err = std::ferror(f);
  std::fclose(f);
  if (err) return errorf("error reading '%s'", path.c_str());
  *out = std::move(s);
  return Status();
}

Status file_write_atomic(const std::string& path, const std::string& bytes) {
  std::string tmp = path + ".tmp." + std::to_string(getpid());
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) return errorf("cannot create '%s': %s", tmp.c_str(), std::strerror(errno));
  bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  ok = std::fflush(f) == 0 && ok;
  ok = fsync(fileno(f)) == 0 && ok;
  ok = std::fclose(f) == 0 && ok;
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    return errorf("cannot write '%s': %s", path.c_str(), std::strerror(errno));
  }
  return Status();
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
