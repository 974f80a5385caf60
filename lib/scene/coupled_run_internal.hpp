#pragma once
// Internal to lib/scene/coupled_run.cpp and lib/scene/coupled_run_io.cpp (the run loop and its
// output/checkpoint I/O): what both halves share. Not part of the library's interface.

namespace mhslide {

// The order of the /history columns (docs/architecture.md names first).
inline const char* const kHistoryNames[] = {
    "time", "max_particle_speed", "input_acc", "input_acc_nominal", "base_displacement", "acc_A", "acc_B", "disp_C",
    "disp_D", "disp_C_y", "disp_D_y", "mh_bonds_intact_fraction", "mh_bonds_intact", "contact_bonds_intact",
    "excess_pressure_min", "excess_pressure_max", "fluid_mass_residual", "magnus_fraction_above_005",
    "magnus_max_ratio", "energy_kinetic", "energy_elastic", "energy_work_gravity", "energy_work_walls",
    "energy_work_fluid", "energy_dashpot", "energy_friction", "energy_hysteresis", "energy_rolling",
    "energy_bond_breakage", "energy_local_damping", "energy_residual", "coupling_interval", "particles_removed",
    "amp_input", "amp_A", "amp_B", "soil_pressure_p01", "soil_pressure_p50", "soil_pressure_p99",
    "soil_pressure_amp_p50", "soil_pressure_amp_p99", "soil_cells"};

}  // namespace mhslide
