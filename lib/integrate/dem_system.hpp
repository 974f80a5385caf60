#pragma once
// The DEM time loop: explicit velocity-Verlet integration of translation and rotation with
// contact forces from one of the contact laws. Velocity-dependent forces (dashpots) use the
// second-order velocity estimate v^{n+1} = v^{n+1/2} + dt/2 a^n, so they are not lagged half a step;
// spring increments use the exact displacement over the step (dt v^{n+1/2}).
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "contact/bond_state.hpp"
#include "contact/linear_peer.hpp"
#include "contact/unbonded_jiang.hpp"
#include "core/vec2.hpp"
#include "fluid/sea_water.hpp"
#include "integrate/energy_ledger.hpp"
#include "neighbors/contact_list.hpp"
#include "particles/particle_store.hpp"
#include "walls/wall.hpp"

namespace mhslide {

enum class ContactLaw { unbonded_jiang, linear_peer };
// Which velocity the dashpots see: the second-order estimate at the end of the step (default) or
// the half-step velocity (the peers' convention, LAMMPS/LIGGGHTS nve/sphere).
enum class DashpotVelocity { predicted, half_step };

struct DemSettings {
  ContactLaw law = ContactLaw::unbonded_jiang;
  UnbondedJiangParams jiang;
  LinearPeerParams peer;
  DashpotVelocity dashpot_velocity = DashpotVelocity::predicted;
  double time_step = 0;            // s; 0 = time_step_factor * critical
  double time_step_factor = 0.2;   // dt / dt_crit
  double skin = 0;                 // m; 0 = 0.1 * d_max
  double local_damping = 0.0;      // alpha of non-viscous local damping (0 = off)
  double max_speed = 1e3;          // m/s: above it the run stops (RunError)
  bool sort_particles = true;      // reorder by cell at rebuilds (cache locality)
  int threads = 0;                 // 0 = OpenMP default
  long min_particles_per_thread = 4000;  // smaller scenes use fewer threads
  // Accumulate the Love-Weber sum of branch vector x contact force at every force evaluation
  // (DemSystem::contact_stress_sum); off unless a stage measures stress.
  bool accumulate_stress = false;
  // Particles whose centre leaves this rectangle are removed, counted and logged.
  bool use_domain = false;
  double domain_x0 = 0, domain_x1 = 0, domain_y0 = 0, domain_y1 = 0;
};

// Static buoyancy (docs/physics.md section 7 step 3): an upward force V_disk rho_h(y) |g| on every
// disk below the sea level, with rho_h the fluid's own compressible hydrostatic density,
// 1/rho_h = 1/rho_top - |g| (sea_level - y)/K_f for rho = rho_ref exp((p - p_ref)/K_f).
struct StaticBuoyancy {
  bool enabled = false;
  double sea_level = 3.2;          // y of the sea surface, m
  double surface_density = sea_water::kDensity;  // rho at the sea surface (p = p_ref), kg/m^3
  double bulk_modulus = sea_water::kBulkModulus;  // K_f, Pa
  double density_at(double y, double g) const {
    if (y >= sea_level) return 0.0;
    return sea_water::density_at_depth(surface_density, g, sea_level - y, bulk_modulus);
  }
};

// Forces from outside the contact model, per disk (the fluid coupling): an explicit force held
// between updates, and a linear drag a = drag_rate (u - v) toward a velocity u, integrated
// implicitly in both half kicks so that any drag_rate * dt is stable (small particles,
// density ratio near 1).
struct ExternalForces {
  bool enabled = false;
  std::vector<double> fx, fy;          // N/m
  std::vector<double> drag_rate;       // 1/s
  std::vector<double> ux, uy;          // m/s
  // m/(m + m_w): the disk's translational inertia gains the pore water m_w that rides with it where
  // the fluid is drained (fluid/fluid_regime.hpp); its weight does not. 1 = none (or empty).
  std::vector<double> inertia_factor;
  // Diagnostics of the coupling per disk, kept in the disks' order: |F_M|/W (seed Fig 10).
  std::vector<double> magnus_ratio;
  void resize(std::size_t n) {
    fx.assign(n, 0.0); fy.assign(n, 0.0); drag_rate.assign(n, 0.0); ux.assign(n, 0.0); uy.assign(n, 0.0);
    inertia_factor.assign(n, 1.0);
    magnus_ratio.assign(n, 0.0);
  }
};

// One bond break: where, when and how (the break log of the state file).
struct BondBreak {
  double time = 0, x = 0, y = 0;  // s, m
  int32_t mode = 0;               // BreakMode
  int32_t kind = 0;               // the bond's kind before it broke
  uint64_t id_i = 0, id_j = 0;    // particle ids
};

struct StepMeasures {
  double max_speed = 0;              // m/s
  double mean_unbalanced_force = 0;  // mean |F_contact + m g| over particles, N/m
  double mean_contact_force = 0;     // mean |F| over touching contacts, N/m
  // Unbalanced over contact force; infinite while forces act but no contact carries any (free fall).
  double unbalanced_ratio() const {
    if (mean_contact_force > 0) return mean_unbalanced_force / mean_contact_force;
    return mean_unbalanced_force > 0 ? std::numeric_limits<double>::infinity() : 0.0;
  }
  std::size_t touching_contacts = 0;
};

class DemSystem {
 public:
  ParticleStore particles;
  std::vector<Wall> walls;
  ContactList contacts;
  DemSettings settings;
  Vec2 gravity{0.0, -9.81};  // m/s^2
  double time = 0;           // s, the stage clock
  uint64_t step_count = 0;
  uint64_t removed_particles = 0;
  StaticBuoyancy buoyancy;
  ExternalForces external;  // sized and filled by the coupling; indexed like the particles
  std::vector<BondState> bonds;     // indexed by ContactHistory::bond
  std::vector<BondBreak> breaks;    // every break since the stage started
  // Love-Weber sum over contacts of l (x) f, compression positive (xx, xy, yx, yy), N m per metre:
  // disk pairs with l = x_j - x_i and f the force on j, wall contacts with l from the disk centre to
  // the contact point and f the force on the wall. Divided by an area it is the mean stress (Pa).
  double contact_stress_sum[4] = {0, 0, 0, 0};
  // Set by a state reader that restored the neighbour lists (with history and reference
  // positions) and the forces of the last evaluation verbatim: initialize() then keeps them, so
  // a resumed run continues bit for bit.
  bool lists_restored = false;
  bool forces_restored = false;
  // Work and dissipation since energy.reset() (integrate/energy_ledger.hpp); accumulated by
  // advance() while energy.enabled. Turn it on before initialize() (or before the run's first
  // force evaluation) so the first half kick knows the dashpot part of its forces.
  EnergyLedger energy;

  // State energies, J/m: translational + rotational kinetic energy of the disks, and the energy
  // stored in every contact spring (hysteretic normal on its current branch, tangential, rolling,
  // bond springs; disk-disk and disk-wall) as the last force evaluation left them.
  double kinetic_energy() const;
  double elastic_energy() const;
  // energy.reset() and remembers kinetic and elastic energy now as the ledger's reference.
  void reset_energy_ledger();
  // kinetic + elastic - (both at reset_energy_ledger()) - work + dissipated: zero up to the
  // integration error (integrate/energy_ledger.hpp).
  double energy_residual() const;
  // The ledger's working state between steps (the dashpot part of the last evaluation's forces,
  // per disk and wall, and the reference energies), for checkpoints: restoring it makes a resumed
  // ledger continue bit for bit.
  std::vector<double> energy_ledger_state() const;
  void restore_energy_ledger_state(const std::vector<double>& s);

  // Prepares derived arrays, the time step (refusing one above critical with InputError) and the
  // first neighbour list. Call after particles, walls and settings are set.
  void initialize();
  double critical_time_step() const;  // sqrt(m_min / k_max)
  double dt() const { return dt_; }
  double skin() const { return skin_; }

  // Advances n steps. If measure is set, the measures of the last step are returned.
  StepMeasures advance(uint64_t n, bool measure = false);
  // Measures of the current state (forces of the last evaluation).
  StepMeasures measure() const;

  void rebuild_neighbors();
  // Holding (a deposit's deep layers while the next is poured): disks in the neighbour grid's cell
  // rows wholly below hold_below_y (m) are held fixed from the next neighbour rebuild on: not
  // integrated (velocities zero), their mutual contacts not evaluated, their contacts with free
  // disks evaluated for the free side. Needs settings.sort_particles (the held disks are then the
  // first held_count() in the arrays). -inf (the default): none held, the behaviour bit for bit.
  double hold_below_y = -std::numeric_limits<double>::infinity();
  std::size_t held_count() const { return held_; }
  // Removes the particles with keep[k] == 0 with their contacts (bonds included) and rebuilds
  // the lists; returns how many went.
  std::size_t remove_particles(const std::vector<uint8_t>& keep);
  // Refuses (InputError) a time step above the critical one once bonds are installed.
  void check_time_step() const;
  std::size_t intact_bonds(int32_t kind) const;
  // Evaluates the contact forces of the current state without advancing any contact history
  // (used at start-up so the first half kick sees f^0).
  void evaluate_forces_frozen_history();
  std::vector<ContactRecord> export_contacts() const;            // touching or with history
  void import_contacts(const std::vector<ContactRecord>& records); // after initialize()
  // Contacts read from a file before initialize(): imported once the first lists are built.
  void set_pending_contacts(std::vector<ContactRecord> records);
  std::size_t touching_contacts() const;
  // Largest overlap over the smaller radius among the touching disk pairs and disk-wall contacts
  // (a soft contact law or a violent load shows here first: above 0.1 the tools warn).
  double max_overlap_ratio() const;
  int threads() const;

 private:
  // kLedger: also the dashpot forces per disk and wall and the laws' energy terms, added to the
  // ledger when book is set (not for a frozen evaluation). measure: also the sum of the contact
  // force magnitudes (StepMeasures::mean_contact_force; a square root per contact, so only on the
  // steps that report it).
  template <bool kLedger, class Law>
  void compute_forces(const Law& law, bool book, bool measure);
  template <bool kLedger>
  void first_half_kick_and_drift();
  template <bool kLedger>
  void second_half_kick(bool measure, StepMeasures* out);
  void compute_forces_dispatch(bool book, bool measure);
  void book_wall_work_half();
  void compact_bonds();
  bool needs_rebuild() const;
  void remove_escaped();

  std::vector<ContactRecord> pending_records_;
  double dt_ = 0;
  double skin_ = 0;
  double max_disp2_ = 0;
  struct Ghost { uint32_t j; double fx, fy, tq; };
  std::vector<std::vector<Ghost>> ghosts_;
  std::vector<std::vector<Vec2>> wall_reaction_thread_;
  std::vector<std::vector<BondBreak>> breaks_thread_;
  // Energy ledger working storage: the dashpot part of each disk's contact force and torque and of
  // each wall's reaction at the last evaluation (valid only after a ledger evaluation), each wall's
  // displacement over the current step, per-thread sums (combined in thread order), the reference.
  struct Dash { double fx, fy, tq; };
  std::vector<Dash> dash_;
  std::vector<std::vector<Ghost>> dash_ghosts_;
  std::vector<std::vector<Vec2>> wall_dash_thread_;
  std::vector<Vec2> wall_dash_;
  std::vector<Vec2> wall_step_;
  bool dash_valid_ = false;
  struct alignas(64) LedgerSums { double s[4] = {0, 0, 0, 0}; };
  std::vector<LedgerSums> ledger_thread_;
  double energy_kinetic0_ = 0, energy_elastic0_ = 0;
  double contact_force_sum_ = 0;
  std::size_t touching_ = 0;
  // Held prefix (hold_below_y): disks [0, held_) are held; the force loop starts at
  // held_boundary_ (the held disks of the row below the first free one, whose pairs reach it).
  uint32_t held_ = 0, held_boundary_ = 0;
};

}  // namespace mhslide
