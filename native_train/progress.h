// progress.h: a one-line terminal progress bar for long CLI jobs.
//
//   Progress bar("building", total);
//   for (...) bar.update(done, "file.bvh");
//   bar.finish();
//
// Draws to stderr with '\r' when stderr is a terminal, else prints a line at
// every 10 % so logs stay readable.
#pragma once

#include <chrono>
#include <string>

namespace mg {

class Progress {
 public:
  Progress(std::string label, long long total);
  void update(long long done, const std::string& note = std::string());
  void finish(const std::string& note = std::string());
  double elapsed_s() const;

 private:
  std::string label_;
  long long total_;
  int last_decile_ = -1;
  bool tty_;
  std::chrono::steady_clock::time_point start_;
};

std::string format_duration(double seconds);

}  // namespace mg
