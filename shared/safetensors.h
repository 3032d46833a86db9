// safetensors.h: the container of our weight and dataset files, from and to bytes.
//
//   mg::StFile f;
//   mg::Status st = mg::safetensors_parse(bytes, size, &f);
//   const mg::StTensor* w = f.find("generator.enc0.weight");
//   std::vector<float> v; mg::safetensors_to_f32(f, *w, &v);
//
//   mg::StWriter out;  out.add_f32("x", {2, 3}, data);  out.metadata["format"] = "...";
//   std::string bytes = out.serialize();
//
// Layout (the public safetensors format): 8-byte little-endian header length
// N, N bytes of JSON {name: {dtype, shape, data_offsets: [begin, end]}, ...,
// "__metadata__": {string: string}}, then the tensor bytes, little-endian,
// offsets relative to the end of the header. The parser checks every offset,
// size, dtype and shape against the buffer and rejects overlaps; it never
// reads outside the bytes it was given.
#pragma once

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "status.h"

namespace mg {

enum class StDtype { F32, F16, I32, I64, U8 };
const char* st_dtype_name(StDtype d);
size_t st_dtype_size(StDtype d);

struct StTensor {
  std::string name;
  StDtype dtype = StDtype::F32;
  std::vector<int64_t> shape;
  size_t begin = 0, end = 0;  // byte offsets into StFile::data
  int64_t numel() const;
};

struct StFile {
  std::vector<StTensor> tensors;  // sorted by begin offset
  std::map<std::string, std::string> metadata;
  const uint8_t* data = nullptr;  // points into the parsed buffer; keep it alive
  size_t data_size = 0;
  const StTensor* find(const std::string& name) const;
};

struct StLimits {
  size_t max_header_bytes = 16u << 20;
  size_t max_tensors = 100000;
  int max_rank = 8;
};

Status safetensors_parse(const uint8_t* bytes, size_t size, StFile* out, const StLimits& limits = StLimits());

// For readers that stream a file: the JSON header's length from the first 8
// bytes (checked against the limit), and, given the first 8 + length bytes,
// the whole file's size as its header describes it (the largest tensor end).
Status safetensors_header_length(const uint8_t* bytes, size_t size, uint64_t* length, const StLimits& limits = StLimits());
Status safetensors_span(const uint8_t* bytes, size_t size, uint64_t* total, const StLimits& limits = StLimits());

// Converts a tensor's elements to float (F32, F16, I32, I64, U8 accepted).
Status safetensors_to_f32(const StFile& f, const StTensor& t, std::vector<float>* out);
Status safetensors_to_i64(const StFile& f, const StTensor& t, std::vector<int64_t>* out);

float f16_to_f32(uint16_t h);
uint16_t f32_to_f16(float f);  // round to nearest even; overflow to inf

class StWriter {
 public:
  std::map<std::string, std::string> metadata;
  void add(const std::string& name, StDtype dtype, std::vector<int64_t> shape, const void* bytes, size_t nbytes);
  void add_f32(const std::string& name, std::vector<int64_t> shape, const float* data);
  void add_f16(const std::string& name, std::vector<int64_t> shape, const float* data);  // converts
  void add_i64(const std::string& name, std::vector<int64_t> shape, const int64_t* data);
  std::string serialize() const;

 private:
  struct Entry {
    std::string name;
    StDtype dtype;
    std::vector<int64_t> shape;
    std::string bytes;
  };
  std::vector<Entry> entries_;
};

}  // namespace mg
