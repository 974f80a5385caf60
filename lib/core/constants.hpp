#pragma once
// Physical constants used in more than one place.
namespace mhslide {
inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kStandardGravity = 9.81;  // m/s^2, the study's g (docs/physics.md section 10)
}  // namespace mhslide
