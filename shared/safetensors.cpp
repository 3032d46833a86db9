#include "safetensors.h"

#include <algorithm>
#include <cstring>
#include <nlohmann/json.hpp>

#include "checked.h"

namespace mg {

using json = nlohmann::json;

const char* st_dtype_name(StDtype d) {
  switch (d) {
    case StDtype::F32: return "F32";
    case StDtype::F16: return "F16";
    case StDtype::I32: return "I32";
    case StDtype::I64: return "I64";
    case StDtype::U8: return "U8";
  }
  return "?";
}

size_t st_dtype_size(StDtype d) {
  switch (d) {
    case StDtype::F32: case StDtype::I32: return 4;
    case StDtype::F16: return 2;
    case StDtype::I64: return 8;
    case StDtype::U8: return 1;
  }
  return 1;
}

int64_t StTensor::numel() const {
  int64_t n = 0;
  return checked_product(shape.data(), shape.size(), &n) ? n : -1;  // the parser admits only shapes that fit
}

const StTensor* StFile::find(const std::string& name) const {
  for (const StTensor& t : tensors)
    if (t.name == name) return &t;
  return nullptr;
}

Status safetensors_header_length(const uint8_t* bytes, size_t size, uint64_t* length, const StLimits& lim) {
  if (bytes == nullptr || size < 8) return errorf("file is %zu bytes; a safetensors file starts with an 8-byte header length", size);
  uint64_t n = 0;
  for (int i = 7; i >= 0; --i) n = (n << 8) | bytes[i];
  if (n > lim.max_header_bytes) return errorf("header length %llu is larger than the limit of %zu bytes (not a safetensors file?)", static_cast<unsigned long long>(n), lim.max_header_bytes);
  if (n < 2) return Status::error("the JSON header is empty (not a safetensors file?)");
  *length = n;
  return Status();
}

namespace {

// The JSON header object of the first 8 + n bytes, and n.
Status header_json(const uint8_t* bytes, size_t size, const StLimits& lim, json* h, uint64_t* n) {
  MG_TRY(safetensors_header_length(bytes, size, n, lim));
  if (*n > size - 8) return errorf("header length %llu runs past the end of the %zu-byte file (truncated?)", static_cast<unsigned long long>(*n), size);
  const char* hb = reinterpret_cast<const char*>(bytes + 8);
  *h = json::parse(hb, hb + *n, nullptr, /*allow_exceptions=*/false);
  if (h->is_discarded()) return Status::error("the header is not valid JSON (not a safetensors file?)");
  if (!h->is_object()) return Status::error("the header is not a JSON object");
  return Status();
}

}  // namespace

Status safetensors_span(const uint8_t* bytes, size_t size, uint64_t* total, const StLimits& lim) {
  uint64_t n = 0;
  json h;
  MG_TRY(header_json(bytes, size, lim, &h, &n));
  uint64_t end = 0;
  for (auto it = h.begin(); it != h.end(); ++it) {
    auto off = it.value().is_object() ? it.value().find("data_offsets") : it.value().end();
    if (it.key() == "__metadata__" || off == it.value().end() || !off->is_array() || off->size() != 2 || !(*off)[1].is_number_unsigned())
      continue;  // safetensors_parse names what is wrong with such entries
    end = std::max(end, (*off)[1].get<uint64_t>());
  }
  if (!checked_add(end, 8 + n, total)) return Status::error("the header's offsets are absurdly large");
  return Status();
}

Status safetensors_parse(const uint8_t* bytes, size_t size, StFile* out, const StLimits& lim) {
  uint64_t n = 0;
  json h;
  MG_TRY(header_json(bytes, size, lim, &h, &n));
  if (h.size() > lim.max_tensors + 1) return errorf("the header lists %zu entries; the limit is %zu", h.size(), lim.max_tensors);

  StFile f;
  f.data = bytes + 8 + n;
  f.data_size = size - 8 - static_cast<size_t>(n);
  for (auto it = h.begin(); it != h.end(); ++it) {
    const std::string& name = it.key();
    const std::string qn = quote(name);
    const json& v = it.value();
    if (name == "__metadata__") {
      if (!v.is_object()) return Status::error("__metadata__ is not a JSON object");
      for (auto m = v.begin(); m != v.end(); ++m) {
        if (!m.value().is_string()) return errorf("__metadata__ entry %s is not a string", quote(m.key()).c_str());
        f.metadata[m.key()] = m.value().get<std::string>();
      }
      continue;
    }
    if (!v.is_object()) return errorf("tensor %s: entry is not a JSON object", qn.c_str());
    auto dt = v.find("dtype");
    auto sh = v.find("shape");
    auto off = v.find("data_offsets");
    if (dt == v.end() || !dt->is_string()) return errorf("tensor %s: missing or non-string dtype", qn.c_str());
    if (sh == v.end() || !sh->is_array()) return errorf("tensor %s: missing shape array", qn.c_str());
    if (off == v.end() || !off->is_array() || off->size() != 2) return errorf("tensor %s: data_offsets must be [begin, end]", qn.c_str());
    StTensor t;
    t.name = name;
    const std::string ds = dt->get<std::string>();
    if (ds == "F32") t.dtype = StDtype::F32;
    else if (ds == "F16") t.dtype = StDtype::F16;
    else if (ds == "I32") t.dtype = StDtype::I32;
    else if (ds == "I64") t.dtype = StDtype::I64;
    else if (ds == "U8") t.dtype = StDtype::U8;
    else return errorf("tensor %s: dtype %s is not supported (F32, F16, I32, I64, U8)", qn.c_str(), quote(ds).c_str());
    if (static_cast<int>(sh->size()) > lim.max_rank) return errorf("tensor %s: rank %zu is above the limit of %d", qn.c_str(), sh->size(), lim.max_rank);
    uint64_t numel = 1;
    for (const json& d : *sh) {
      if (!d.is_number_unsigned()) return errorf("tensor %s: shape entries must be non-negative integers", qn.c_str());
      uint64_t dim = d.get<uint64_t>();
      if (dim > (1ull << 40) || !checked_mul(numel, dim, &numel) || numel > (1ull << 40)) return errorf("tensor %s: shape is absurdly large", qn.c_str());
      t.shape.push_back(static_cast<int64_t>(dim));
    }
    for (const json& o : *off)
      if (!o.is_number_unsigned()) return errorf("tensor %s: data_offsets must be non-negative integers", qn.c_str());
    uint64_t b = (*off)[0].get<uint64_t>(), e = (*off)[1].get<uint64_t>();
    if (b > e || e > f.data_size)
      return errorf("tensor %s: bytes [%llu, %llu) lie outside the %zu data bytes (truncated file?)", qn.c_str(),
                    static_cast<unsigned long long>(b), static_cast<unsigned long long>(e), f.data_size);
    if (e - b != numel * st_dtype_size(t.dtype))
      return errorf("tensor %s: %llu bytes do not hold %llu %s values", qn.c_str(), static_cast<unsigned long long>(e - b),
                    static_cast<unsigned long long>(numel), ds.c_str());
    t.begin = static_cast<size_t>(b);
    t.end = static_cast<size_t>(e);
    f.tensors.push_back(std::move(t));
  }
  std::sort(f.tensors.begin(), f.tensors.end(), [](const StTensor& a, const StTensor& b) { return a.begin < b.begin || (a.begin == b.begin && a.end < b.end); });
  for (size_t i = 1; i < f.tensors.size(); ++i)
    if (f.tensors[i].begin < f.tensors[i - 1].end)
      return errorf("tensors %s and %s overlap", quote(f.tensors[i - 1].name).c_str(), quote(f.tensors[i].name).c_str());
  *out = std::move(f);
  return Status();
}

float f16_to_f32(uint16_t h) {
  uint32_t sign = static_cast<uint32_t>(h & 0x8000) << 16;
  uint32_t exp = (h >> 10) & 0x1f, man = h & 0x3ff, bits;
  if (exp == 0) {
    if (man == 0) bits = sign;
    else {  // subnormal: normalise
      int e = -1;
      do { ++e; man <<= 1; } while (!(man & 0x400));
      bits = sign | static_cast<uint32_t>(127 - 15 - e) << 23 | (man & 0x3ff) << 13;
    }
  } else if (exp == 31) {
    bits = sign | 0x7f800000u | man << 13;
  } else {
    bits = sign | (exp + 127 - 15) << 23 | man << 13;
  }
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

uint16_t f32_to_f16(float f) {
  uint32_t x;
  std::memcpy(&x, &f, 4);
  uint32_t sign = (x >> 16) & 0x8000;
  int32_t exp = static_cast<int32_t>((x >> 23) & 0xff) - 127 + 15;
  uint32_t man = x & 0x7fffff;
  if (((x >> 23) & 0xff) == 0xff) return static_cast<uint16_t>(sign | 0x7c00 | (man ? 0x200 : 0));
  if (exp >= 31) return static_cast<uint16_t>(sign | 0x7c00);
  if (exp <= 0) {
    if (exp < -10) return static_cast<uint16_t>(sign);
    man |= 0x800000;
    uint32_t shift = static_cast<uint32_t>(14 - exp);
    uint32_t half = man >> shift, rem = man & ((1u << shift) - 1), mid = 1u << (shift - 1);
    if (rem > mid || (rem == mid && (half & 1))) ++half;
    return static_cast<uint16_t>(sign | half);
  }
  uint32_t half = sign | static_cast<uint32_t>(exp) << 10 | man >> 13;
  uint32_t rem = man & 0x1fff;
  if (rem > 0x1000 || (rem == 0x1000 && (half & 1))) ++half;  // may carry into exp: still correct
  return static_cast<uint16_t>(half);
}

Status safetensors_to_f32(const StFile& f, const StTensor& t, std::vector<float>* out) {
  const uint8_t* p = f.data + t.begin;
  size_t n = static_cast<size_t>(t.numel());
  out->resize(n);
  for (size_t i = 0; i < n; ++i) {
    switch (t.dtype) {
      case StDtype::F32: { float v; std::memcpy(&v, p + 4 * i, 4); (*out)[i] = v; break; }
      case StDtype::F16: { uint16_t v; std::memcpy(&v, p + 2 * i, 2); (*out)[i] = f16_to_f32(v); break; }
      case StDtype::I32: { int32_t v; std::memcpy(&v, p + 4 * i, 4); (*out)[i] = static_cast<float>(v); break; }
      case StDtype::I64: { int64_t v; std::memcpy(&v, p + 8 * i, 8); (*out)[i] = static_cast<float>(v); break; }
      case StDtype::U8: (*out)[i] = p[i]; break;
    }
  }
  return Status();
}

Status safetensors_to_i64(const StFile& f, const StTensor& t, std::vector<int64_t>* out) {
  const uint8_t* p = f.data + t.begin;
  size_t n = static_cast<size_t>(t.numel());
  out->resize(n);
  for (size_t i = 0; i < n; ++i) {
    switch (t.dtype) {
      case StDtype::I64: std::memcpy(&(*out)[i], p + 8 * i, 8); break;
      case StDtype::I32: { int32_t v; std::memcpy(&v, p + 4 * i, 4); (*out)[i] = v; break; }
      case StDtype::U8: (*out)[i] = p[i]; break;
      default: return errorf("tensor %s is %s, expected an integer type", quote(t.name).c_str(), st_dtype_name(t.dtype));
    }
  }
  return Status();
}

void StWriter::add(const std::string& name, StDtype dtype, std::vector<int64_t> shape, const void* bytes, size_t nbytes) {
  entries_.push_back({name, dtype, std::move(shape), std::string(static_cast<const char*>(bytes), nbytes)});
}

void StWriter::add_f32(const std::string& name, std::vector<int64_t> shape, const float* data) {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  add(name, StDtype::F32, std::move(shape), data, static_cast<size_t>(n) * 4);
}

void StWriter::add_f16(const std::string& name, std::vector<int64_t> shape, const float* data) {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  std::vector<uint16_t> h(static_cast<size_t>(n));
  for (size_t i = 0; i < h.size(); ++i) h[i] = f32_to_f16(data[i]);
  add(name, StDtype::F16, std::move(shape), h.data(), h.size() * 2);
}

void StWriter::add_i64(const std::string& name, std::vector<int64_t> shape, const int64_t* data) {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  add(name, StDtype::I64, std::move(shape), data, static_cast<size_t>(n) * 8);
}

std::string StWriter::serialize() const {
  json h = json::object();
  size_t off = 0;
  for (const Entry& e : entries_) {
    h[e.name] = {{"dtype", st_dtype_name(e.dtype)}, {"shape", e.shape}, {"data_offsets", {off, off + e.bytes.size()}}};
    off += e.bytes.size();
  }
  if (!metadata.empty()) h["__metadata__"] = metadata;
  std::string hs = h.dump();
  while ((hs.size() + 8) % 8) hs += ' ';  // keep tensor data 8-byte aligned
  std::string out(8, '\0');
  uint64_t n = hs.size();
  for (int i = 0; i < 8; ++i) out[i] = static_cast<char>((n >> (8 * i)) & 0xff);
  out += hs;
  out.reserve(out.size() + off);
  for (const Entry& e : entries_) out += e.bytes;
  return out;
}

}  // namespace mg
