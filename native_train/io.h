// io.h: the file side that the core leaves to front ends.
#pragma once

#include <string>

#include "status.h"

namespace mg {

// Reads a whole file; refuses files above max_bytes with a message.
Status file_read(const std::string& path, std::string* out, size_t max_bytes = size_t(1) << 31);
// Writes via a temporary file in the same folder and a rename, so readers see
// the old or the new file, never half of one.
Status file_write_atomic(const std::string& path, const std::string& bytes);
std::string path_dirname(const std::string& path);
std::string path_join(const std::string& dir, const std::string& rel);

}  // namespace mg
