#pragma once
// postprocess (docs/architecture.md, "The stages"; docs/postprocess.md): figures (PNG or SVG, each with
// its gnuplot script and CSV data beside it), CSV tables and an XDMF time series of the frames,
// from any mhslide state file. Whatever the file holds is drawn; whatever it lacks is skipped with
// a one-line note. The figures follow the study's numbering (docs/physics.md section 11):
//   Fig 8   input acceleration and accelerations at A and B (g), displacements of C and D (m);
//   seismic the lock-in amplification amp_A, amp_B and the soil's one-period p' (docs/shaking.md);
//   lock-in profile: amplitude over the input's below the toe over the hold cycles, with the 1-D
//           reference 2 e^(-xi k H)|cos kz| when a shear-wave speed is given;
//   Fig 9   per frame: disks coloured by speed, MH bonds, fluid velocity arrows; excess pore pressure
//           (unfiltered, one-period low-pass or 3 Hz amplitude: --pressure_map);
//   Fig 10  per frame: F_M/W map and histogram (with the Magnus force on);
//   Fig 11  maximum particle speed against time, the input and every compared file on one plot;
//   Table 2 per frame: disks by zone, intact MH bonds, bond breaks; intact bonds per zone (CSV);
//   energy  the energy ledger and its closure residual;
//   Fig 12  the biaxial figures of a calibrate-biaxial file (lib/scene/biaxial.cpp draws them);
//   any other /history column against time.
// Times, lengths and accelerations are shown at prototype scale (Scale below, the one place the
// conversion lives); velocities and pressures are the same at both scales; energies stay as stored.
#include <cstdint>
#include <string>
#include <vector>

namespace mhslide::post {

// Model -> prototype (docs/physics.md section 9: length 1/N, dynamic time 1/N, acceleration N).
struct Scale {
  double N = 1.0;                       // the file's scale_N
  static constexpr double g = 9.81;     // accelerations are shown in units of g
  double time(double model_s) const { return model_s * N; }
  double length(double model_m) const { return model_m * N; }
  double acceleration_g(double model_m_s2) const { return model_m_s2 / (N * g); }
};

// /history: the columns in file order (`time` among them).
struct History {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;
  const std::vector<double>* find(const std::string& name) const;
};

// The fluid grid of /fluid: cell-centred, y-major, cell (j, i) centred at
// (x0 + (i + 1/2) dx, y0 + (j + 1/2) dy).
struct Grid {
  bool present = false;
  double x0 = 0, y0 = 0, dx = 0, dy = 0;
  std::size_t nx = 0, ny = 0;
};

// /bonds/breaks. The log runs across stages; each stage's times are its own clock, so the rows of
// the stage that wrote the file are taken as the tail in which time never decreases (from
// `stage_start` on); earlier rows are drawn as breaks of earlier stages.
struct Breaks {
  std::vector<double> time, x, y;  // model s, m
  std::vector<int32_t> mode, kind;
  std::size_t stage_start = 0;
};

// One picture of the particles: a /frames/<k> group, or the file's own state (/particles,
// /contacts, /fluid) when it has no frames.
struct Snapshot {
  std::string tag;    // output name stem: "frame000003", or "state"
  std::string group;  // HDF5 group holding particles/ and fluid/: "/frames/000003", or "" (root)
  double time = 0;    // model s
  std::vector<double> x, y, vx, vy, radius, omega, magnus;  // magnus: F_M/W, empty if absent
  std::vector<int32_t> zone;
  std::vector<uint64_t> id;
  bool has_bonds = false;                 // bond_* below are known (possibly empty)
  std::string bonds_from;                 // where they came from ("frame", "/contacts")
  std::vector<std::size_t> bond_i, bond_j;  // rows of this snapshot
  std::vector<int32_t> bond_kind;         // 1 contact bond, 2 MH bond
  bool has_fluid = false;                 // the three arrays below are (ny, nx[, 2]) of the grid
  std::vector<double> excess_pressure, porosity, velocity;
  // (ny, nx) if the frame has them (shake-couple): p' low-passed over the last complete input
  // period and its 3 Hz amplitude over that period; empty otherwise.
  std::vector<double> excess_pressure_lowpass, excess_pressure_amplitude;
  // The datasets of this snapshot present in the file (for the XDMF): particles/<name>, fluid/<name>.
  std::vector<std::string> particle_sets, fluid_sets;
  double speed(std::size_t k) const;
  std::size_t size() const { return x.size(); }
};

// What frames.xdmf needs of a snapshot once its arrays are gone.
struct SnapshotInfo {
  std::string tag, group;
  double time = 0;  // model s
  std::size_t n = 0;
  std::vector<std::string> particle_sets, fluid_sets;
  std::vector<double> speed;  // m/s, written to frames_speed.h5
};
SnapshotInfo info_of(const Snapshot& snap);

// What postprocess reads of one file, besides the snapshots (read one at a time).
struct Input {
  std::string path, stage;
  double time = 0, gravity = 0;  // root attributes, model s and m/s^2
  Scale scale;
  History history;
  std::vector<std::string> frames;  // /frames children, in order
  Grid grid;
  std::vector<double> profile_x, profile_y;  // /slope/profile, model m
  Breaks breaks;
  bool has_breaks = false;
  bool biaxial = false;  // /results/saturations (a calibrate-biaxial file)
  // /results/shake-couple/lockin_profile (model m, amplitude over the input's) and its attributes.
  std::vector<double> lockin_depth, lockin_ratio;
  std::vector<double> lockin_phase;  // rad, each depth's lag behind the input (empty in files of before 2026-12-18)
  double lockin_frequency = 0, lockin_column_height = 0;  // model Hz, model m
  std::size_t snapshot_count() const { return frames.empty() ? 1 : frames.size(); }
};

// Opens and checks a state file (exists, HDF5, format, version, stage, root attributes) and reads
// everything but the snapshots. Every problem is an InputError naming the file and the fix.
Input read_input(const std::string& path);
// The k-th snapshot (k < in.snapshot_count()); notes collects what it lacks.
Snapshot read_snapshot(const Input& in, std::size_t k, std::vector<std::string>& notes);

// Where the figures go, and what came of them.
struct Output {
  std::string folder;              // the (temporary) output folder
  std::vector<std::string> notes;  // one line each: what was skipped and why
  std::vector<std::string> figures;  // image files (base names), written or due
  int rendered = 0, failed = 0;
  void note(const std::string& line);
};

// ---- one function per figure: plain data in, CSV + gnuplot script + image out ----------------
// A time series of one curve (prototype time, value), e.g. the maximum speed of one file.
struct Curve {
  std::string label;
  std::vector<double> t, v;
};
void fig08_accelerations(const History& h, const Scale& s, Output& out);
void fig08_displacements(const History& h, const Scale& s, Output& out);
// amp_A and amp_B; the soil's one-period p' percentiles and 3 Hz amplitude (kPa).
void seismic_monitoring(const History& h, const Scale& s, Output& out);
// The 1-D reference of the lock-in profile (docs/physics.md 13.2): the amplitude over the input's of a
// wave that crosses a column of height H once, damped by e^(-xi k H), doubled at the free surface:
// 2 e^(-xi k H)|cos kz|, k = 2 pi f / V_s (prototype f, z, H).
double one_d_amplification(double depth, double column_height, double frequency, double shear_speed, double damping_ratio);
// lockin_profile.csv and its figure; the reference curve if shear_speed > 0.
void lockin_profile(const Input& in, double shear_speed, double damping_ratio, Output& out);
void fig11_max_speed(const std::vector<Curve>& curves, Output& out);
void energy_ledger(const History& h, const Scale& s, Output& out);
// Every /history column the figures above do not show, one panel each.
void other_histories(const History& h, const Scale& s, Output& out);
// The per-snapshot tables the maps share: <tag>_particles.csv (x, y, r in prototype m, speed,
// zone, F_M/W), <tag>_mh_bonds.csv, <tag>_fluid_pressure.csv and <tag>_fluid_arrows.csv; and
// slope_profile.csv once.
void write_snapshot_data(const Snapshot& snap, const Input& in, Output& out);
void write_slope_profile(const Input& in, Output& out);
// Which excess pore pressure Fig 9 maps.
enum class PressureMap { unfiltered, lowpass, amplitude };
PressureMap parse_pressure_map(const std::string& name);  // InputError for another name
void fig09_speed_map(const Snapshot& snap, const Input& in, Output& out, PressureMap map = PressureMap::unfiltered);
void fig10_magnus(const Snapshot& snap, const Input& in, Output& out);
void bond_map(const Snapshot& snap, const Input& in, Output& out);
// Intact bonds per kind and zone of one snapshot (a bond is in zone z if both disks are).
struct BondCount {
  double time = 0;  // model s
  std::vector<int32_t> zones;  // ascending; kMixedZone for bonds between zones
  std::vector<std::size_t> mh, contact;
};
inline constexpr int32_t kMixedZone = -1;
BondCount count_bonds(const Snapshot& snap);
void bond_counts(const std::vector<BondCount>& counts, const Scale& s, Output& out);
// Fig 12: the biaxial figures of /results (drawn by write_biaxial_figures) in fig12_biaxial/.
void fig12_biaxial(const Input& in, Output& out);
// frames.xdmf (and frames_speed.h5, the speeds ParaView cannot compute from the XDMF alone):
// one Grid per snapshot (particles as Polyvertex points; the fluid as a 2DCoRectMesh), time in
// model seconds, the data referenced in h5_reference (the input, relative to the folder if possible).
void write_frames_xdmf(const Input& in, const std::vector<SnapshotInfo>& snaps, const std::string& h5_reference,
                       Output& out);

// ---- the stage ----------------------------------------------------------------------------
struct Options {
  std::string in, out;
  std::string format = "png";         // png or svg
  std::vector<std::string> compare;   // further state files for Fig 11
  std::vector<std::string> labels;    // one per file (the input first); empty: file names
  std::string provenance;             // written to notes.txt: tool, version, git, command line
  std::string pressure_map = "unfiltered";  // Fig 9's pressure panel: unfiltered, lowpass or amplitude
  double reference_shear_speed = 0;   // m/s: draws the lock-in profile's 1-D reference (0: none)
  double reference_damping_ratio = 0; // -: its xi
};
// Splits "a,b,c" (empty items dropped).
std::vector<std::string> split_list(const std::string& text);
// Checks every input, then writes everything into a temporary folder beside opts.out and renames
// it into place (an existing folder of that name is replaced only once the new one is complete).
// InputError for bad input (nothing written), RunError/other exceptions for failures.
Output run_postprocess(const Options& opts);

}  // namespace mhslide::post
