#pragma once
#include <string>

#include "io.h"

inline std::string src_path(const std::string& rel) { return std::string(MG_SOURCE_DIR) + "/" + rel; }
inline std::string read_src(const std::string& rel) {
  std::string s;
  mg::Status st = mg::file_read(src_path(rel), &s);
  if (!st) throw std::runtime_error(st.message());
  return s;
}
