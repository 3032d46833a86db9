#include "progress.h"

#include <unistd.h>

#include <cstdio>

namespace mg {

std::string format_duration(double s) {
  if (!(s >= 0) || s > 1e8) return "--:--";
  long long t = static_cast<long long>(s + 0.5);
  char buf[32];
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", t / 3600, t / 60 % 60, t % 60);
  else std::snprintf(buf, sizeof buf, "%02lld:%02lld", t / 60, t % 60);
  return buf;
}

Progress::Progress(std::string label, long long total)
    : label_(std::move(label)), total_(total > 0 ? total : 1), tty_(isatty(2)), start_(std::chrono::steady_clock::now()) {}

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::update(long long done, const std::string& note) {
  double frac = static_cast<double>(done) / total_;
  double el = elapsed_s();
  double eta = done > 0 ? el / done * (total_ - done) : -1;
  if (tty_) {
    const int width = 28;
    int fill = static_cast<int>(frac * width);
    std::string bar(fill, '#');
    bar.resize(width, '.');
    std::fprintf(stderr, "\r%s [%s] %lld/%lld %s<%s %s\x1b[K", label_.c_str(), bar.c_str(), done, total_,
                 format_duration(el).c_str(), format_duration(eta).c_str(), note.c_str());
    std::fflush(stderr);
  } else {
    int decile = static_cast<int>(frac * 10);
    if (decile != last_decile_) {
      last_decile_ = decile;
      std::fprintf(stderr, "%s %3d%% %lld/%lld elapsed %s eta %s %s\n", label_.c_str(), decile * 10, done, total_,
                   format_duration(el).c_str(), format_duration(eta).c_str(), note.c_str());
    }
  }
}

void Progress::finish(const std::string& note) {
  update(total_, note);
  if (tty_) std::fprintf(stderr, "\n");
}

}  // namespace mg
