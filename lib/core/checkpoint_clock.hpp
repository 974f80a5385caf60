#pragma once
// When a long stage writes its next checkpoint (shake-couple, consolidate): once `minutes` of wall
// time have passed since the last one, or when the stage's step count passes a multiple of
// `every_steps` (testing: the same places in a resumed run as in an uninterrupted one).
#include <chrono>
#include <cstdint>

namespace mhslide {

class CheckpointClock {
 public:
  CheckpointClock(double minutes, long every_steps)
      : minutes_(minutes), every_(every_steps > 0 ? static_cast<uint64_t>(every_steps) : 0),
        last_(std::chrono::steady_clock::now()) {}
  // Due after the step count went from steps - advanced to steps.
  bool due(uint64_t steps, uint64_t advanced = 1) const {
    const bool by_steps = every_ > 0 && steps / every_ != (steps - advanced) / every_;
    return by_steps || (minutes_ > 0 && minutes_since_last() >= minutes_);
  }
  void written() { last_ = std::chrono::steady_clock::now(); }
  double minutes_since_last() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - last_).count() / 60.0;
  }

 private:
  double minutes_;
  uint64_t every_;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace mhslide
