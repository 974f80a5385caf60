// State files (lib/io/state_file.hpp): a checkpoint written and read back resumes bit for bit,
// foreign and missing files are refused naming the file, a wrong stage is refused naming the stage,
// and a file with only the required datasets (as another program would write it) reads with the
// documented defaults.
#include <hdf5.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "catch2/catch.hpp"
#include "core/error.hpp"
#include "integrate/dem_system.hpp"
#include "io/hdf5.hpp"
#include "io/state_file.hpp"
#include "scene/tool_runner.hpp"
#include "mhslide/version.hpp"
#include "walls/wall.hpp"

using namespace mhslide;
namespace fs = std::filesystem;
using Catch::Matchers::Contains;

namespace {

// A scratch folder per test case, removed afterwards.
struct ScratchDir {
  fs::path dir;
  explicit ScratchDir(const std::string& name)
      : dir(fs::temp_directory_path() / ("mhslide_state_io_" + std::to_string(::getpid())) / name) {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(dir.parent_path(), ec);
  }
  std::string file(const std::string& name) const { return (dir / name).string(); }
};

// Bit patterns, so == compares bits (distinguishes -0.0 from 0.0, and NaNs compare equal to
// themselves only when identical).
std::vector<uint64_t> bits(const std::vector<double>& v) {
  std::vector<uint64_t> out(v.size());
  if (!v.empty()) std::memcpy(out.data(), v.data(), v.size() * sizeof(double));
  return out;
}
uint64_t bits(double v) {
  uint64_t u;
  std::memcpy(&u, &v, sizeof u);
  return u;
}

std::vector<uint64_t> history_bits(const std::vector<ContactHistory>& h) {
  std::vector<uint64_t> out;
  for (const auto& c : h) {
    out.push_back(bits(c.shear_force));
    out.push_back(bits(c.rolling_moment));
    out.push_back(bits(c.max_overlap));
  }
  return out;
}

// A deterministic hash in [0, 1), so the scene does not depend on the standard library's
// distributions.
double unit_hash(uint64_t k) {
  k = (k + 0x9e3779b97f4a7c15ull) * 0xbf58476d1ce4e5b9ull;
  k = (k ^ (k >> 27)) * 0x94d049bb133111ebull;
  k ^= k >> 31;
  return static_cast<double>(k >> 11) * (1.0 / 9007199254740992.0);
}

// 50 disks on a slightly overlapping lattice in a lidded box (touching the walls), with random
// velocities and spins, so pair and wall histories develop; a small skin forces rebuilds (and
// particle sorting) during the run.
DemSystem make_scene() {
  DemSystem sys;
  sys.settings.skin = 2e-4;
  sys.settings.threads = 1;  // restart invariance is claimed per thread count; one keeps CI fast
  const double d = 0.0098;
  const int nx = 10, ny = 5;
  uint64_t id = 1;
  for (int r = 0; r < ny; ++r)
    for (int c = 0; c < nx; ++c, ++id) {
      const double radius = 0.0045 + 0.001 * unit_hash(3 * id);
      const double vx = 0.5 * (2 * unit_hash(3 * id + 1) - 1), vy = 0.5 * (2 * unit_hash(3 * id + 2) - 1);
      const int32_t zone = r >= 3 ? 1 : 0;
      const int32_t monitor = (id % 13 == 0) ? static_cast<int32_t>(id / 13) : 0;
      sys.particles.add(id * 7, d / 2 + c * d, d / 2 + r * d, radius, 2650.0, vx, vy, 40.0 * (unit_hash(id) - 0.5), 0.0,
                        zone, monitor);
    }
  sys.walls = make_box_walls(0.0, nx * d, 0.0, ny * d, true);
  return sys;
}

// What read_state says of sys written with header h (and the file edited afterwards, if asked):
// the InputError's message, or "" when the file is read.
std::string read_refusal(const std::string& path, const DemSystem& sys, const StateHeader& h,
                         const std::function<void(const std::string&)>& edit = {}) {
  write_state(path, sys, h, {});
  if (edit) edit(path);
  DemSystem back;
  try {
    read_state(path, back, {});
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

void require_same_particles(const ParticleStore& a, const ParticleStore& b) {
  REQUIRE(a.id == b.id);
  REQUIRE(bits(a.x) == bits(b.x));
  REQUIRE(bits(a.y) == bits(b.y));
  REQUIRE(bits(a.vx) == bits(b.vx));
  REQUIRE(bits(a.vy) == bits(b.vy));
  REQUIRE(bits(a.angle) == bits(b.angle));
  REQUIRE(bits(a.omega) == bits(b.omega));
  REQUIRE(bits(a.radius) == bits(b.radius));
  REQUIRE(bits(a.density) == bits(b.density));
  REQUIRE(a.zone == b.zone);
  REQUIRE(a.monitor == b.monitor);
}

// Contacts keyed by particle ids (wall index offset by kWallIdOffset), independent of the order.
std::map<std::pair<uint64_t, uint64_t>, std::vector<uint64_t>> contacts_by_id(const DemSystem& s) {
  std::map<std::pair<uint64_t, uint64_t>, std::vector<uint64_t>> out;
  for (const auto& r : s.export_contacts()) {
    uint64_t i = s.particles.id[r.i];
    uint64_t j = r.is_wall ? kWallIdOffset + r.j : s.particles.id[r.j];
    if (!r.is_wall && j < i) std::swap(i, j);
    out[{i, j}] = history_bits({r.history});
  }
  return out;
}

void write_string_attribute_fixed(hid_t obj, const char* name, const std::string& value) {
  hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.size() + 4);  // padded, as some writers do
  H5Tset_strpad(type, H5T_STR_NULLPAD);
  hid_t space = H5Screate(H5S_SCALAR);
  hid_t attr = H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT);
  std::vector<char> buf(value.size() + 4, '\0');
  std::memcpy(buf.data(), value.data(), value.size());
  H5Awrite(attr, type, buf.data());
  H5Aclose(attr);
  H5Sclose(space);
  H5Tclose(type);
}

void write_double_attribute_raw(hid_t obj, const char* name, double v) {
  hid_t space = H5Screate(H5S_SCALAR);
  hid_t attr = H5Acreate2(obj, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT);
  H5Awrite(attr, H5T_NATIVE_DOUBLE, &v);
  H5Aclose(attr);
  H5Sclose(space);
}

void write_dataset_raw(hid_t file, const char* name, hid_t file_type, hid_t mem_type, const void* data,
                       std::vector<hsize_t> dims) {
  hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  hid_t dset = H5Dcreate2(file, name, file_type, space, lcpl, H5P_DEFAULT, H5P_DEFAULT);
  H5Dwrite(dset, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(dset);
  H5Pclose(lcpl);
  H5Sclose(space);
}

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST_CASE("state file round trip is bit-exact and a resumed run continues bit for bit", "[unit]") {
  ScratchDir tmp("roundtrip");
  const std::string path = tmp.file("checkpoint.h5");

  DemSystem sys = make_scene();
  sys.initialize();
  sys.advance(200);
  REQUIRE(sys.contacts.builds > 1);  // the lists were rebuilt (and particles sorted) during the run
  const auto records = sys.export_contacts();
  REQUIRE(records.size() > 20);
  REQUIRE(std::any_of(records.begin(), records.end(), [](const ContactRecord& r) { return r.is_wall; }));

  StateHeader h;
  h.stage = "deposit";
  h.time = sys.time;
  h.gravity = 9.81;
  ProvenanceEntry e{"deposit",
                    "0.1.0",
                    "abc123",
                    "deposit --out checkpoint.h5",
                    "[deposit]\nn = 50\n",
                    "2024-01-01T00:00:00Z",
                    "2024-01-01T00:01:00Z",
                    "ok",
                    ""};
  write_state(path, sys, h, {e});
  REQUIRE(fs::exists(path));
  for (const auto& entry : fs::directory_iterator(tmp.dir))
    REQUIRE(entry.path().string().find(".tmp.") == std::string::npos);  // no temporary left

  DemSystem back;
  back.settings = sys.settings;
  const StateFile sf = read_state(path, back, {"deposit"});
  CHECK(sf.header.stage == "deposit");
  CHECK(bits(sf.header.time) == bits(sys.time));
  REQUIRE(sf.provenance.size() == 1);
  CHECK(sf.provenance[0].stage == "deposit");
  CHECK(sf.provenance[0].config == e.config);
  CHECK(sf.provenance[0].status == "ok");
  REQUIRE(sf.lists_restored);
  REQUIRE(sf.forces_restored);
  REQUIRE(back.lists_restored);
  REQUIRE(back.forces_restored);
  CHECK(sf.contacts_read == records.size());
  CHECK(sf.contacts_skipped == 0);
  CHECK(bits(sf.dt) == bits(sys.dt()));

  // Every array, before initialize() touches anything.
  require_same_particles(sys.particles, back.particles);
  REQUIRE(bits(back.particles.fx) == bits(sys.particles.fx));
  REQUIRE(bits(back.particles.fy) == bits(sys.particles.fy));
  REQUIRE(bits(back.particles.torque) == bits(sys.particles.torque));
  const auto& c0 = sys.contacts;
  const auto& c1 = back.contacts;
  REQUIRE(c1.start == c0.start);
  REQUIRE(c1.partner == c0.partner);
  REQUIRE(history_bits(c1.history) == history_bits(c0.history));
  REQUIRE(c1.wall_start == c0.wall_start);
  REQUIRE(c1.wall_id == c0.wall_id);
  REQUIRE(history_bits(c1.wall_history) == history_bits(c0.wall_history));
  REQUIRE(bits(c1.reference_x) == bits(c0.reference_x));
  REQUIRE(bits(c1.reference_y) == bits(c0.reference_y));
  REQUIRE(c1.builds == c0.builds);
  REQUIRE(back.walls.size() == sys.walls.size());
  for (std::size_t w = 0; w < sys.walls.size(); ++w) {
    const Wall &a = sys.walls[w], &b = back.walls[w];
    CHECK(a.name == b.name);
    CHECK(a.active == b.active);
    for (auto m : {&Wall::a, &Wall::b, &Wall::velocity, &Wall::reaction, &Wall::displacement_since_build}) {
      CHECK(bits((a.*m).x) == bits((b.*m).x));
      CHECK(bits((a.*m).y) == bits((b.*m).y));
    }
  }
  CHECK(bits(back.time) == bits(sys.time));
  CHECK(back.step_count == sys.step_count);
  CHECK(back.removed_particles == sys.removed_particles);
  CHECK(bits(back.gravity.x) == bits(sys.gravity.x));
  CHECK(bits(back.gravity.y) == bits(sys.gravity.y));

  // Resume: both runs continue 300 steps and stay identical bit for bit.
  back.initialize();
  REQUIRE(bits(back.dt()) == bits(sys.dt()));
  require_same_particles(sys.particles, back.particles);
  REQUIRE(bits(back.particles.fx) == bits(sys.particles.fx));
  const uint64_t builds_at_restart = sys.contacts.builds;
  sys.advance(300);
  back.advance(300);
  REQUIRE(sys.contacts.builds > builds_at_restart);  // the lists were rebuilt after the restart too
  require_same_particles(sys.particles, back.particles);
  REQUIRE(history_bits(back.contacts.history) == history_bits(sys.contacts.history));
  REQUIRE(history_bits(back.contacts.wall_history) == history_bits(sys.contacts.wall_history));
}

TEST_CASE("state file without /state restores the contact history from /contacts", "[unit]") {
  ScratchDir tmp("contacts_only");
  const std::string path = tmp.file("state.h5");
  DemSystem sys = make_scene();
  sys.initialize();
  sys.advance(200);
  write_state(path, sys, {"deposit", sys.time, 9.81, 1.0}, {});
  {
    // Drop /state, as a file written by another program would lack it.
    hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    REQUIRE(f >= 0);
    REQUIRE(H5Ldelete(f, "/state", H5P_DEFAULT) >= 0);
    H5Fclose(f);
  }
  DemSystem back;
  back.settings = sys.settings;
  const StateFile sf = read_state(path, back, {});
  REQUIRE_FALSE(sf.lists_restored);
  REQUIRE_FALSE(sf.forces_restored);
  REQUIRE_FALSE(back.lists_restored);
  CHECK(back.step_count == 0);
  back.initialize();  // rebuilds the lists (may reorder the particles) and imports the records
  const auto want = contacts_by_id(sys);
  REQUIRE(!want.empty());
  REQUIRE(contacts_by_id(back) == want);
}

TEST_CASE("state writes are atomic and leave a ParaView sidecar", "[unit]") {
  ScratchDir tmp("atomic");
  const std::string path = tmp.file("scene.h5");
  DemSystem sys = make_scene();
  sys.initialize();
  write_state(path, sys, {"deposit", 0.0, 9.81, 1.0}, {}, [](hid_t f) {
    h5::write_1d(f, "/history/time", std::vector<double>{0.0, 0.5});
  });
  const std::string sidecar = tmp.file("scene.xdmf");
  REQUIRE(xdmf_path_for(path) == sidecar);
  const std::string x = slurp(sidecar);
  CHECK_THAT(x, Contains("TopologyType=\"Polyvertex\" NumberOfElements=\"50\""));
  CHECK_THAT(x, Contains("GeometryType=\"XY\""));
  CHECK_THAT(
      x, Contains(
             "Dimensions=\"50 2\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">scene.h5:/particles/position<"));
  CHECK_THAT(x,
             Contains("Dimensions=\"50\" NumberType=\"Int\" Precision=\"4\" Format=\"HDF\">scene.h5:/particles/zone<"));
  CHECK_THAT(x, Contains("Name=\"velocity\" AttributeType=\"Vector\""));
  for (const char* name : {"radius", "omega", "monitor"}) CHECK_THAT(x, Contains(std::string("Name=\"") + name + "\""));
  {
    h5::Handle f = h5::open_file(path);
    CHECK(h5::read_1d<double>(f, "/history/time") == std::vector<double>{0.0, 0.5});
    CHECK(h5::read_int_attribute(f, "format_version") == 1);
    CHECK(h5::read_string_attribute(f, "format") == "mhslide-state");
    CHECK(h5::shape(f, "/particles/position") == std::vector<hsize_t>{50, 2});
  }

  // A failing write leaves the previous file untouched and no temporary behind.
  const auto before = slurp(path);
  REQUIRE_THROWS_AS(write_state(path, sys, {"carve-slope", 1.0, 9.81, 1.0}, {},
                                [](hid_t) { throw RunError("stage failed while adding results"); }),
                    RunError);
  CHECK(slurp(path) == before);
  CHECK(read_stage(path) == "deposit");
  for (const auto& entry : fs::directory_iterator(tmp.dir))
    CHECK(entry.path().string().find(".tmp.") == std::string::npos);

  // An HDF5 error inside the write names the target file, not the temporary.
  REQUIRE_THROWS_WITH(write_state(path, sys, {"deposit", 0.0, 9.81, 1.0}, {},
                                  [](hid_t f) { h5::write_1d(f, "/particles/id", std::vector<uint64_t>{1}); }),
                      Contains(path) && !Contains(".tmp.") && Contains("/particles/id"));
  REQUIRE_THROWS_WITH(write_state(tmp.file("no/such/folder/x.h5"), sys, {"deposit", 0.0, 9.81, 1.0}, {}),
                      Contains("does not exist"));
}

TEST_CASE("foreign, missing and newer files are refused naming the file", "[unit]") {
  ScratchDir tmp("foreign");
  DemSystem sys;

  const std::string missing = tmp.file("missing.h5");
  REQUIRE_THROWS_AS(read_state(missing, sys, {}), InputError);
  REQUIRE_THROWS_WITH(read_state(missing, sys, {}), Contains(missing) && Contains("no such file"));

  const std::string text = tmp.file("notes.h5");
  std::ofstream(text) << "not an HDF5 file\n";
  REQUIRE_THROWS_WITH(read_state(text, sys, {}), Contains(text) && Contains("not an HDF5 file"));

  const std::string foreign = tmp.file("foreign.h5");
  {
    hid_t f = H5Fcreate(foreign.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    const double v[3] = {1, 2, 3};
    write_dataset_raw(f, "/data", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v, {3});
    H5Fclose(f);
  }
  REQUIRE_THROWS_AS(read_state(foreign, sys, {}), InputError);
  REQUIRE_THROWS_WITH(read_state(foreign, sys, {}), Contains(foreign) && Contains("not an mhslide state file"));
  REQUIRE_THROWS_WITH(read_stage(foreign), Contains(foreign) && Contains("not an mhslide state file"));

  const std::string newer = tmp.file("newer.h5");
  {
    h5::Handle f = h5::create_file(newer);
    h5::write_attribute(f, "format", "mhslide-state");
    h5::write_attribute(f, "format_version", 2);
    h5::write_attribute(f, "stage", "deposit");
  }
  REQUIRE_THROWS_WITH(read_state(newer, sys, {}), Contains(newer) && Contains("version 2"));

  // A float version (1.5) used to be truncated to 1 and accepted (issue 17); 1.0 stored as a float is 1.
  const std::string fractional = tmp.file("fractional.h5");
  {
    h5::Handle f = h5::create_file(fractional);
    h5::write_attribute(f, "format", "mhslide-state");
    h5::write_attribute(f, "format_version", 1.5);
    h5::write_attribute(f, "stage", "deposit");
  }
  REQUIRE_THROWS_WITH(read_state(fractional, sys, {}), Contains("format_version") && Contains("not a whole number"));
  {
    h5::Handle f = h5::open_file(fractional, true);
    h5::write_attribute(f, "format_version", 1.0);
    CHECK(h5::read_int_attribute(f, "format_version") == 1);
    h5::write_attribute(f, "format_version", std::nan(""));
    REQUIRE_THROWS_WITH(h5::read_int_attribute(f, "format_version"), Contains("not a whole number"));
  }

  // The HDF5 layer names the file and the object.
  h5::Handle f = h5::open_file(foreign);
  REQUIRE_THROWS_WITH(h5::read_1d<double>(f, "/particles/nothing"),
                      Contains(foreign) && Contains("/particles/nothing"));
  REQUIRE_THROWS_WITH(h5::read_2d<double>(f, "/data"), Contains("/data") && Contains("two dimensions"));
  CHECK_FALSE(h5::exists(f, "/particles/nothing"));
  CHECK(h5::exists(f, "/data"));
  CHECK_FALSE(h5::exists(f, "/data/below"));
  REQUIRE_THROWS_WITH(h5::open_file(missing), Contains(missing));
}

TEST_CASE("a state file of the wrong stage is refused naming the stage", "[unit]") {
  ScratchDir tmp("stage");
  const std::string path = tmp.file("deposit.h5");
  DemSystem sys = make_scene();
  sys.initialize();
  write_state(path, sys, {"deposit", 0.0, 9.81, 1.0}, {});
  CHECK(read_stage(path) == "deposit");
  DemSystem back;
  REQUIRE_THROWS_AS(read_state(path, back, {"carve-slope", "consolidate"}), InputError);
  REQUIRE_THROWS_WITH(read_state(path, back, {"carve-slope", "consolidate"}),
                      Contains(path) && Contains("'deposit'") && Contains("carve-slope, consolidate"));
  CHECK(back.particles.size() == 0);  // a refused file leaves the system untouched
  CHECK_NOTHROW(read_state(path, back, {"carve-slope", "deposit"}));
  CHECK(back.particles.size() == 50);
}

TEST_CASE("a file with only the required datasets reads with the documented defaults", "[unit]") {
  ScratchDir tmp("minimal");
  const std::string path = tmp.file("other_program.h5");
  {
    // Written with the raw C API, with choices another program might make: fixed-length strings,
    // a one-element int32 array for the version, int64 ids, no zone, monitor, contacts or walls.
    hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    write_string_attribute_fixed(f, "format", "mhslide-state");
    write_string_attribute_fixed(f, "stage", "deposit");
    {
      const hsize_t one = 1;
      const int32_t version = 1;
      hid_t space = H5Screate_simple(1, &one, nullptr);
      hid_t attr = H5Acreate2(f, "format_version", H5T_STD_I32LE, space, H5P_DEFAULT, H5P_DEFAULT);
      H5Awrite(attr, H5T_NATIVE_INT32, &version);
      H5Aclose(attr);
      H5Sclose(space);
    }
    write_double_attribute_raw(f, "time", 0.25);
    write_double_attribute_raw(f, "gravity", 4905.0);
    write_double_attribute_raw(f, "scale_N", 500.0);
    const int64_t ids[3] = {10, 20, 30};
    const double pos[6] = {0.0, 0.0, 0.02, 0.0, 0.04, 0.01};
    const double vel[6] = {0.1, 0.0, 0.0, -0.1, 0.0, 0.0};
    const double zero[3] = {0, 0, 0};
    const double radius[3] = {0.005, 0.006, 0.004};
    const double density[3] = {2650, 2650, 2650};
    write_dataset_raw(f, "/particles/id", H5T_STD_I64LE, H5T_NATIVE_INT64, ids, {3});
    write_dataset_raw(f, "/particles/position", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, pos, {3, 2});
    write_dataset_raw(f, "/particles/velocity", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, vel, {3, 2});
    write_dataset_raw(f, "/particles/angle", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, zero, {3});
    write_dataset_raw(f, "/particles/omega", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, zero, {3});
    write_dataset_raw(f, "/particles/radius", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, radius, {3});
    write_dataset_raw(f, "/particles/density", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, density, {3});
    H5Fclose(f);
  }
  DemSystem sys;
  sys.walls = make_box_walls(0, 1, 0, 1, false);  // replaced by the file's (none)
  const StateFile sf = read_state(path, sys, {"deposit"});
  CHECK(sf.header.stage == "deposit");
  CHECK(sf.header.time == 0.25);
  CHECK(sf.header.gravity == 4905.0);
  CHECK(sf.header.scale_N == 500.0);
  CHECK(sf.format_version == 1);
  CHECK(sf.provenance.empty());
  CHECK_FALSE(sf.lists_restored);
  CHECK_FALSE(sf.forces_restored);
  CHECK(sf.contacts_read == 0);
  REQUIRE(sys.particles.size() == 3);
  CHECK(sys.particles.id == std::vector<uint64_t>{10, 20, 30});
  CHECK(sys.particles.x == std::vector<double>{0.0, 0.02, 0.04});
  CHECK(sys.particles.y == std::vector<double>{0.0, 0.0, 0.01});
  CHECK(sys.particles.vy == std::vector<double>{0.0, -0.1, 0.0});
  CHECK(sys.particles.radius == std::vector<double>{0.005, 0.006, 0.004});
  CHECK(sys.particles.zone == std::vector<int32_t>{0, 0, 0});
  CHECK(sys.particles.monitor == std::vector<int32_t>{0, 0, 0});
  CHECK(sys.walls.empty());
  CHECK(sys.time == 0.25);
  CHECK(sys.gravity.x == 0.0);
  CHECK(sys.gravity.y == -4905.0);
  CHECK(sys.step_count == 0);
  CHECK_FALSE(sys.lists_restored);
  CHECK_FALSE(sys.forces_restored);
  sys.initialize();
  CHECK_NOTHROW(sys.advance(10));

  // Missing a required dataset: named.
  {
    hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    H5Ldelete(f, "/particles/density", H5P_DEFAULT);
    H5Fclose(f);
  }
  DemSystem other;
  REQUIRE_THROWS_WITH(read_state(path, other, {}), Contains(path) && Contains("/particles/density"));
}

TEST_CASE("a checkpoint of another model revision is refused naming both revisions", "[unit]") {
  // The stamp's fingerprint begins "model <revision>|" (checkpoint_fingerprint; shake-couple puts the
  // input's identity before it). A checkpoint of an older model must not be continued under this one.
  const fs::path path = fs::temp_directory_path() / ("mhslide_revision_" + std::to_string(getpid()) + ".h5");
  const std::string here = std::string("model ") + kModelRevision + "|[shake-couple]|--in a.h5 ";
  const auto message = [&](const std::string& written, const std::string& now) -> std::string {
    {
      h5::Handle f = h5::create_file(path.string());
      h5::Handle g = h5::create_group(f, "/checkpoint");
      stamp_checkpoint(g, written, 1);
    }
    h5::Handle f = h5::open_file(path.string());
    h5::Handle g = h5::open_group(f, "/checkpoint");
    try {
      check_checkpoint_stamp(g, path.string(), now, 1);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  CHECK(message(here, here).empty());
  CHECK(message("input-7|" + here, "input-7|" + here).empty());
  const std::string older = message("model 2026-12-01 old|[shake-couple]|--in a.h5 ", here);
  CHECK(older.find("model revision '2026-12-01 old'") != std::string::npos);
  CHECK(older.find(std::string("this build is '") + kModelRevision + "'") != std::string::npos);
  const std::string legacy = message("input-7|[shake-couple]|--in a.h5 ", "input-7|" + here);
  CHECK(legacy.find("'before 2026-12-18'") != std::string::npos);
  const std::string options = message(std::string("model ") + kModelRevision + "|[shake-couple]|--in b.h5 ", here);
  CHECK(options.find("other inputs or options") != std::string::npos);
  fs::remove(path);
}

TEST_CASE("a state with an impossible disk is refused naming it: NaN position, inf spin, radius 1e-30 m or 0, density 0", "[unit]") {
  // Before, a NaN position ran to exit 0 and a radius of 1e-30 m asked for a 5e-34 s step (issue 17).
  ScratchDir tmp("impossible_disk");
  const auto message = [&](const std::function<void(ParticleStore&)>& spoil) {
    DemSystem sys = make_scene();
    spoil(sys.particles);
    return read_refusal(tmp.file("state.h5"), sys, {"deposit", 0.0, 9.81, 1.0});
  };
  CHECK(message([](ParticleStore&) {}).empty());
  const std::string id = "disk id ";
  CHECK_THAT(message([](ParticleStore& p) { p.x[1] = std::nan(""); }), Contains("non-finite position"));
  CHECK_THAT(message([](ParticleStore& p) { p.omega[0] = INFINITY; }), Contains("non-finite velocity, spin or angle"));
  CHECK_THAT(message([](ParticleStore& p) { p.radius[2] = 1e-30; }), Contains("outside 1e-6..100 m"));
  CHECK_THAT(message([](ParticleStore& p) { p.radius[2] = 0.0; }), Contains(id));
  CHECK_THAT(message([](ParticleStore& p) { p.density[0] = 0.0; }), Contains("density"));
}

TEST_CASE("a state whose disks overlap by more than half the smaller radius is refused naming both; 0.4 is read", "[unit]") {
  // Before, two disks overlapping by 90 % of a radius ran: shake-couple flung them apart at 140 m/s
  // and exited 0 (issue 17). No stage writes more than about 0.3 (the paper's worst shaken state).
  ScratchDir tmp("deep_overlap");
  const auto message = [&](double overlap_of_radius) {
    DemSystem sys = make_scene();
    auto& p = sys.particles;
    // Disk 1 moved onto disk 0 along x until they overlap by the given share of the smaller radius.
    const double r_small = std::min(p.radius[0], p.radius[1]);
    p.x[1] = p.x[0] + p.radius[0] + p.radius[1] - overlap_of_radius * r_small;
    p.y[1] = p.y[0];
    return read_refusal(tmp.file("state.h5"), sys, {"deposit", 0.0, 9.81, 1.0});
  };
  CHECK(message(0.4).empty());
  const std::string deep = message(0.6);
  CHECK_THAT(deep, Contains("disks id 7 and 14 overlap by 0.6"));
  CHECK_THAT(message(1.9), Contains("overlap by 1.9"));
}

TEST_CASE("a state with a NaN gravity, a zero scale_N, a wall at infinity or break positions of shape (M, 0) is refused", "[unit]") {
  // Before: a NaN gravity or a wall end at inf ran until the disks went NaN and exited 1
  // ("unstable"), a scale_N of 0 was carried on, and breaks of shape (M, 0) crashed read_breaks.
  ScratchDir tmp("damaged_root");
  const auto message = [&](StateHeader h, const std::function<void(DemSystem&)>& spoil,
                           const std::function<void(const std::string&)>& edit = {}) {
    DemSystem sys = make_scene();
    spoil(sys);
    return read_refusal(tmp.file("state.h5"), sys, h, edit);
  };
  const StateHeader good{"deposit", 0.0, 9.81, 1.0};
  const auto nothing = [](DemSystem&) {};
  const auto with_breaks = [](DemSystem& s) { s.breaks.push_back({0.001, 0.01, 0.02, 1, 1, 7, 14}); };
  CHECK(message(good, nothing).empty());
  CHECK(message(good, with_breaks).empty());
  CHECK_THAT(message({"deposit", 0.0, std::nan(""), 1.0}, nothing), Contains("gravity = nan"));
  CHECK_THAT(message({"deposit", 0.0, 9.81, 0.0}, nothing), Contains("scale_N"));
  CHECK_THAT(message({"deposit", -1.0, 9.81, 1.0}, nothing), Contains("root attribute time"));
  CHECK_THAT(message(good, [](DemSystem& s) { s.walls[0].b.x = INFINITY; }), Contains("non-finite end"));
  // A finite position kilometres outside the box (a flipped exponent bit): refused; one box size
  // outside the walls is the limit (the fluid domain reaches half a box width beyond them).
  CHECK_THAT(message(good, [](DemSystem& s) { s.particles.x[3] = -2.0e4; }), Contains("outside the walls' extent"));
  CHECK(message(good, [](DemSystem& s) { s.particles.y[3] += 0.05; }).empty());
  // /bonds/breaks/position rewritten as (1, 0): an error naming the dataset and the shape needed.
  const std::string shape = message(good, with_breaks, [](const std::string& path) {
    h5::Handle f(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
    H5Ldelete(f, "/bonds/breaks/position", H5P_DEFAULT);
    const hsize_t dims[2] = {1, 0};
    h5::Handle space(H5Screate_simple(2, dims, nullptr), H5Sclose);
    h5::Handle ds(H5Dcreate2(f, "/bonds/breaks/position", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                  H5Dclose);
  });
  CHECK_THAT(shape, Contains("/bonds/breaks/position has shape (1, 0) but (1, 2) is needed"));
  // An id array whose header claims 2^29 values (never written, so the file stays small): refused
  // as damaged before anything is allocated (it ended in std::bad_alloc, exit 1).
  const std::string huge = message(good, nothing, [](const std::string& path) {
    h5::Handle f(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
    H5Ldelete(f, "/particles/id", H5P_DEFAULT);
    const hsize_t dims[1] = {hsize_t{1} << 29};
    h5::Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose);
    h5::Handle ds(H5Dcreate2(f, "/particles/id", H5T_NATIVE_UINT64, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  });
  CHECK_THAT(huge, Contains("/particles/id claims 536870912 values"));
  // Ids as floats (2.5 was read as 2) or negative (-5 clipped to 0): refused.
  const auto rewrite_ids = [](hid_t mem_type, const void* values) {
    return [mem_type, values](const std::string& path) {
      h5::Handle f(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
      h5::Handle old(H5Dopen2(f, "/particles/id", H5P_DEFAULT), H5Dclose);
      h5::Handle space(H5Dget_space(old), H5Sclose);
      const hssize_t n = H5Sget_simple_extent_npoints(space);
      old = {};
      H5Ldelete(f, "/particles/id", H5P_DEFAULT);
      const hsize_t dims[1] = {static_cast<hsize_t>(n)};
      h5::Handle sp(H5Screate_simple(1, dims, nullptr), H5Sclose);
      h5::Handle ds(H5Dcreate2(f, "/particles/id", mem_type, sp, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
      H5Dwrite(ds, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values);
    };
  };
  std::vector<double> float_ids(50);
  std::vector<int64_t> negative_ids(50);
  for (int k = 0; k < 50; ++k) { float_ids[k] = 7 * (k + 1) + 0.5; negative_ids[k] = 7 * (k + 1); }
  negative_ids[3] = -5;
  CHECK_THAT(message(good, nothing, rewrite_ids(H5T_NATIVE_DOUBLE, float_ids.data())), Contains("is not an integer dataset"));
  CHECK_THAT(message(good, nothing, rewrite_ids(H5T_NATIVE_INT64, negative_ids.data())), Contains("holds -5; ids must be >= 0"));
}

TEST_CASE("writing a state removes the temporaries of this host's finished runs, and only those", "[unit]") {
  // A kill -9 mid-write leaves <path>.tmp.<host>.<pid> behind, full size (issue 17: one folder held
  // seven). The next write of the same path removes those whose process is gone; a live process's
  // and another host's (a shared folder) stay.
  ScratchDir tmp("stale_temporaries");
  const std::string path = tmp.file("state.h5");
  char host[256] = {0};
  REQUIRE(::gethostname(host, sizeof host - 1) == 0);
  const std::string dead = path + ".tmp." + host + ".999999999";  // above any pid_max: no such process
  const std::string live = path + ".tmp." + host + "." + std::to_string(::getppid());
  const std::string other = path + ".tmp.some-other-host.123";
  const std::string other_file = tmp.file("other.h5") + ".tmp." + host + ".999999999";
  for (const auto& f : {dead, live, other, other_file}) std::ofstream(f) << "partial";
  DemSystem sys = make_scene();
  write_state(path, sys, {"deposit", 0.0, 9.81, 1.0}, {});
  CHECK_FALSE(fs::exists(dead));
  CHECK(fs::exists(live));
  CHECK(fs::exists(other));
  CHECK(fs::exists(other_file));  // another file's temporaries are that file's business
  CHECK(fs::exists(path));
}
