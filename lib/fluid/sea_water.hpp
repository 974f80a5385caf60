#pragma once
// The sea water of the study (Table 1; docs/physics.md section 5), declared once: its properties at
// the sea surface and its compressible hydrostatic column, which the fluid, the static buoyancy of
// a run without the fluid and the MH bonds' in-situ pressure all use.
#include <cmath>

namespace mhslide {

namespace sea_water {
inline constexpr double kDensity = 1000.0;            // kg/m^3 at 1 atm (Table 1)
inline constexpr double kViscosity = 1e-3;            // Pa s (Table 1)
inline constexpr double kBulkModulus = 2.2e9;         // Pa (EOS-80's secant value at the surface is 2.21e9)
inline constexpr double kSurfacePressure = 101325.0;  // Pa at the sea surface
inline constexpr double kMaxBulkModulus = 1e13;       // Pa: the options' upper bound (stiffer is incompressible)

// The column under the surface: rho = rho_top exp((p - p_top)/K) and dp/dz = rho g give
// 1/rho = 1/rho_top - g z/K at depth z (m below the surface), and p = p_top + K ln(rho/rho_top).
inline double density_at_depth(double rho_top, double g, double depth, double K) {
  return 1.0 / (1.0 / rho_top - g * depth / K);
}
inline double pressure_of_density(double p_top, double rho_top, double rho, double K) {
  return p_top + K * std::log(rho / rho_top);
}
}  // namespace sea_water

// What the drag laws and the fluid's equations need of the water.
struct FluidProperties {
  double density = sea_water::kDensity;      // rho_f, kg/m^3
  double viscosity = sea_water::kViscosity;  // mu_f, Pa s
};

}  // namespace mhslide
