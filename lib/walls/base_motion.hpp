#pragma once
// Base shaking of the soil box (docs/physics.md section 4): the rigid box translates horizontally as one
// body with a prescribed, drift-free displacement. The fluid does not see the walls, so the input is
// a wall motion (inertial frame), never a body force.
//
// Two inputs:
//  - the study's sine: A(t) rises linearly over ramp_up cycles to the peak, holds, falls over
//    ramp_down cycles; x_w(t) = -(A(t)/w^2) sin(w t), w = 2 pi f (drift-free: x_w = 0 whenever
//    A = 0, and at the end);
//  - an acceleration record (CSV: prototype time in s, acceleration in g), integrated twice with a
//    least-squares quadratic baseline removed from the displacement, so the box comes to rest
//    where it started the correction (the standard baseline correction of strong-motion records).
// All times and accelerations here are model scale (SI); the prototype -> model conversion
// (t / N, a N) happens once, in make_base_motion.
#include <string>
#include <vector>

namespace mhslide {

struct BaseShakingParams {
  bool enabled = false;  // shake-couple's option `shaking` defaults to on
  // The study's input, prototype scale (converted with scale_N in make_base_motion).
  double frequency = 3.0;        // Hz (prototype)
  double amplitude = 0.5;        // peak acceleration, g (prototype)
  double ramp_up_cycles = 15;    // linear rise to the peak
  double hold_cycles = 20;       // at the peak
  double ramp_down_cycles = 10;  // linear fall to zero
  double start_time = 0;         // s (prototype) on the stage clock at which the input begins
  std::string record;            // CSV (time s, acceleration g; prototype); replaces the sine when set
};

class BaseMotion {
 public:
  // Displacement (m), velocity (m/s), acceleration (m/s^2) of the box at model time t (stage clock).
  double displacement(double t) const;
  double velocity(double t) const;
  double acceleration(double t) const;
  // Nominal input acceleration (the sine's A(t) sin(wt), or the record as read), m/s^2 model.
  double nominal_acceleration(double t) const;
  double end_time() const { return end_; }  // model s: after it the box is at rest
  bool active(double t) const { return enabled_ && t >= start_ && t <= end_; }
  bool enabled() const { return enabled_; }
  std::string describe() const;

  friend BaseMotion make_base_motion(const BaseShakingParams& p, double scale_N, double gravity_unit);

 private:
  bool enabled_ = false;
  bool from_record_ = false;
  double start_ = 0, end_ = 0;
  // sine
  double omega_ = 0, peak_ = 0, t_up_ = 0, t_hold_ = 0, t_down_ = 0;
  double amplitude_at(double tau) const;  // A(tau), tau from the input start
  double amplitude_rate(double tau) const;
  // record: displacement samples on a uniform grid (after baseline correction), cubic Hermite in between
  double record_dt_ = 0;
  std::vector<double> rec_disp_, rec_vel_, rec_acc_, rec_nominal_;
  std::string description_;
};

// g is the unit of the amplitude and the record (9.81 m/s^2); scale_N the centrifuge factor.
// Throws InputError for an unreadable or malformed record.
BaseMotion make_base_motion(const BaseShakingParams& p, double scale_N, double gravity_unit = 9.81);

}  // namespace mhslide
