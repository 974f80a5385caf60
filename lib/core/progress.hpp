#pragma once
// Progress lines on stderr: percent, simulated time and ETA. One line at a time when stderr is not
// a terminal (logs), an updating line when it is.
#include <chrono>
#include <string>

namespace mhslide {

class Progress {
 public:
  Progress(std::string label, double total_sim_time, double min_interval_seconds = 2.0);
  // Reports if at least min_interval has passed since the last line (or force is set).
  void update(double sim_time, const std::string& extra = "", bool force = false);
  void finish(const std::string& extra = "");
  double elapsed_seconds() const;

 private:
  std::string label_;
  double total_;
  double interval_;
  bool tty_;
  std::chrono::steady_clock::time_point start_, last_;
};

void log_info(const std::string& line);
void log_warning(const std::string& line);

}  // namespace mhslide
