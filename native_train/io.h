// io.h: the file side that the core leaves to front ends.
//
// Every read is bounded before it allocates: a regular file's size is checked
// against the caller's limit before a byte is read, a device or pipe is read
// only up to the limit, and safetensors files are read header first, so
// `--model /dev/zero` is refused at once rather than after 2 GiB.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>
#include <string_view>

#include "status.h"

namespace mg {

constexpr size_t kMaxTextBytes = size_t(64) << 20;     // manifests, path files
constexpr size_t kMaxLogBytes = size_t(1) << 30;       // a run's log.csv
constexpr size_t kMaxConfigBytes = size_t(1) << 20;    // configs, skeletons, joint maps
constexpr size_t kMaxBvhBytes = size_t(1) << 30;       // one BVH clip
constexpr size_t kMaxModelBytes = size_t(256) << 20;   // a weight file (the paper config in F32 is 31 MB)
constexpr size_t kMaxDatasetBytes = size_t(8) << 30;   // a dataset or checkpoint

// Reads a whole file of at most max_bytes. check_start, when given, sees the
// first bytes (up to 64 KiB, or the whole file) before the rest is read and
// can refuse what is plainly not the expected format.
Status file_read(const std::string& path, std::string* out, size_t max_bytes,
                 const std::function<Status(std::string_view)>& check_start = nullptr);
// Reads a safetensors file: the 8-byte length and the JSON header first
// (checked), then exactly the bytes the header's tensors span.
Status file_read_safetensors(const std::string& path, std::string* out, size_t max_bytes);
// Writes bytes to path. A regular file (or a new one) is replaced atomically:
// a temporary file in the same folder, fsync, rename, so readers see the old
// or the new file, never half of one. A symbolic link is followed and its
// target replaced the same way; a character device or FIFO (/dev/stdout,
// /dev/null, a pipe) is written in place; a folder, socket or block device is
// refused. The temporary file is removed on any failure, and ENOSPC is
// reported as "disk full".
Status file_write_atomic(const std::string& path, const std::string& bytes);
// A 64-bit checksum of bytes (FNV-1a over 8-byte words, then mixed): finds
// any flipped byte of a damaged file; not a defence against a forger.
uint64_t checksum64(const void* bytes, size_t n);
std::string path_dirname(const std::string& path);
// The fields of one line of a TSV file.
std::vector<std::string> split_tabs(const std::string& line);
std::string path_join(const std::string& dir, const std::string& rel);

}  // namespace mg
