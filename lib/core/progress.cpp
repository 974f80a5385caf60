#include "core/progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace mhslide {

Progress::Progress(std::string label, double total_sim_time, double min_interval_seconds)
    : label_(std::move(label)),
      total_(total_sim_time),
      interval_(min_interval_seconds),
      tty_(isatty(fileno(stderr)) != 0),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

double Progress::elapsed_seconds() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

void Progress::update(double sim_time, const std::string& extra, bool force) {
  auto now = std::chrono::steady_clock::now();
  if (!force && std::chrono::duration<double>(now - last_).count() < interval_) return;
  last_ = now;
  double elapsed = elapsed_seconds();
  double frac = total_ > 0 ? sim_time / total_ : 0.0;
  double eta = frac > 1e-9 ? elapsed * (1.0 - frac) / frac : 0.0;
  std::fprintf(stderr, "%s[%s] %5.1f%%  t=%.6g s  elapsed %.0f s  ETA %.0f s  %s%s", tty_ ? "\r" : "",
               label_.c_str(), 100.0 * frac, sim_time, elapsed, eta, extra.c_str(), tty_ ? "   " : "\n");
  std::fflush(stderr);
}

void Progress::finish(const std::string& extra) {
  std::fprintf(stderr, "%s[%s] done in %.1f s  %s\n", tty_ ? "\r" : "", label_.c_str(), elapsed_seconds(),
               extra.c_str());
}

void log_info(const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); }
void log_warning(const std::string& line) { std::fprintf(stderr, "warning: %s\n", line.c_str()); }

}  // namespace mhslide
