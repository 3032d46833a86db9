#pragma once
#include <cstring>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "io.h"

inline std::string src_path(const std::string& rel) { return std::string(MG_SOURCE_DIR) + "/" + rel; }
inline std::string read_src(const std::string& rel) {
  std::string s;
  mg::Status st = mg::file_read(src_path(rel), &s, mg::kMaxDatasetBytes);
  if (!st) throw std::runtime_error(st.message());
  return s;
}

// Rewrites a safetensors file (a model, a dataset) with one change to its
// JSON header or metadata; the tensor bytes stay as they are.
inline std::string edit_header(const std::string& bytes, const std::function<void(nlohmann::json&)>& f) {
  uint64_t n;
  std::memcpy(&n, bytes.data(), 8);
  nlohmann::json h = nlohmann::json::parse(bytes.substr(8, n));
  f(h);
  std::string hs = h.dump();
  std::string out(8, '\0');
  uint64_t m = hs.size();
  std::memcpy(&out[0], &m, 8);
  return out + hs + bytes.substr(8 + n);
}
