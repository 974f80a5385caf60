// shake-couple's lock-in monitoring on the shared tiny slope (docs/shaking.md, "Monitoring: A, B,
// lock-in, soil pore pressure"): A and B as 10-disk means at their depths below the toe, amp_A/amp_B
// and the soil pressure columns once per input period (the input's own amplitude known exactly),
// the lock-in profile, the low-passed frames, a resumed run bit for bit, and the fluid-off columns.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>

#include "core/constants.hpp"
#include "io/hdf5.hpp"
#include "scene/slope.hpp"
#include "stage_helpers.hpp"
#include "tiny_slope.hpp"

using namespace mhslide;
using namespace mhslide::testing;
namespace fs = std::filesystem;

namespace {
// As the shake stage test, with the input's hold reached within the 2 s prototype run: 1 cycle up,
// 3 held (6 cycles in 2 s at 3 Hz).
std::string monitoring_options(const std::string& in, const std::string& out) {
  return bin("shake-couple") + " --in " + in + " --out " + out +
         " --fluid_x0 -0.1 --fluid_width 0.6 --fluid_height 0.30 --fluid_nx 20 --fluid_ny 10 --threads 1"
         " --duration 2 --frame_times 1 --base_ramp_up_cycles 1 --base_hold_cycles 3";
}
// Equal to the bit (NaN == NaN).
bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}
const char* const kMonitoringColumns[] = {"amp_input", "amp_A", "amp_B", "soil_pressure_p01", "soil_pressure_p50",
                                          "soil_pressure_p99", "soil_pressure_amp_p50", "soil_pressure_amp_p99",
                                          "soil_cells"};
}  // namespace

TEST_CASE("shake-couple monitoring: A and B, lock-in amplitudes and soil p' once per input period, resumed bit for bit",
          "[stage]") {
  // The study's A and B (docs/physics.md 11): 10-disk means 100 and 200 m below the toe (model 0.1, 0.2 m at N = 1000).
  const SlopeParams defaults;
  CHECK(defaults.monitor_count == 10);
  CHECK(defaults.monitor_a_depth * 1000 == Approx(100.0));
  CHECK(defaults.monitor_b_depth * 1000 == Approx(200.0));

  const auto dir = tiny_slope_dir();
  const auto work = scratch("shake-monitoring");
  const std::string in = (dir / "consolidate.h5").string(), out = (work / "m.h5").string();
  {
    // The tiny slope tags 10 disks at A and B, 0.02 and 0.04 m below its toe (tiny_slope_case).
    auto c = h5::open_file(in);
    const auto tag = h5::read_1d<int32_t>(c, "/particles/monitor");
    CHECK(std::count(tag.begin(), tag.end(), 1) == 10);
    CHECK(std::count(tag.begin(), tag.end(), 2) == 10);
  }
  REQUIRE(run(monitoring_options(in, out), (work / "log").string()) == 0);
  auto f = h5::open_file(out);
  for (const char* name : kMonitoringColumns) CHECK(h5::exists(f, std::string("/history/") + name));
  {
    // Their depths below the ground in front of the toe after 1000 g, within one median diameter
    // (the disks are 6-9 mm; the ground there is the mean top of the disks of each column).
    auto g = h5::open_group(f, "/results/shake-couple");
    CHECK(h5::read_int_attribute(g, "monitor_A_disks") == 10);
    CHECK(h5::read_int_attribute(g, "monitor_B_disks") == 10);
    CHECK(h5::read_double_attribute(g, "monitor_A_depth") == Approx(0.02).margin(0.0075));
    CHECK(h5::read_double_attribute(g, "monitor_B_depth") == Approx(0.04).margin(0.0075));
    CHECK(h5::read_int_attribute(g, "row_A_disks") >= 10);
    CHECK(h5::read_int_attribute(g, "row_B_disks") >= 10);
  }
  const auto t = h5::read_1d<double>(f, "/history/time");
  const auto amp_input = h5::read_1d<double>(f, "/history/amp_input");
  const auto amp_A = h5::read_1d<double>(f, "/history/amp_A"), amp_B = h5::read_1d<double>(f, "/history/amp_B");
  const auto p01 = h5::read_1d<double>(f, "/history/soil_pressure_p01");
  const auto p50 = h5::read_1d<double>(f, "/history/soil_pressure_p50");
  const auto p99 = h5::read_1d<double>(f, "/history/soil_pressure_p99");
  const auto a50 = h5::read_1d<double>(f, "/history/soil_pressure_amp_p50");
  const auto a99 = h5::read_1d<double>(f, "/history/soil_pressure_amp_p99");
  const auto cells = h5::read_1d<double>(f, "/history/soil_cells");
  REQUIRE(t.size() > 150);
  const double T = 1.0 / 3000.0;  // the input's period, model s
  std::size_t held_rows = 0;
  std::map<long, int> soil_updates;  // changes within a period after its first row
  for (std::size_t k = 0; k < t.size(); ++k) {
    const double w = t[k] / T;
    if (std::abs(w - std::round(w)) < 1e-6) continue;  // on a window's edge
    const long window = static_cast<long>(std::floor(w));
    INFO("row " << k << " t = " << t[k] << " s, input period " << window);
    if (window == 0) {  // the first period is not complete yet
      CHECK(std::isnan(amp_input[k]));
      CHECK(std::isnan(amp_A[k]));
      CHECK(std::isnan(p50[k]));
      CHECK(std::isnan(a50[k]));
      continue;
    }
    // Updated once per period: amp_* at the period's first row (they are sampled at the rows), the
    // soil columns at its first fluid step (they are sampled at the fluid steps), so at most once.
    if (k > 0 && std::floor(t[k - 1] / T) == window) {
      CHECK(same_bits({amp_input[k], amp_A[k], amp_B[k]}, {amp_input[k - 1], amp_A[k - 1], amp_B[k - 1]}));
      if (!same_bits({p01[k], p50[k], p99[k], a50[k], a99[k]}, {p01[k - 1], p50[k - 1], p99[k - 1], a50[k - 1], a99[k - 1]}))
        ++soil_updates[window];
    }
    // A known value: in periods 2 and 3 the rows show periods 1 and 2, inside the hold, where the
    // box's acceleration is exactly 0.5 g N sin(wt): its lock-in amplitude is 4905 m/s^2 to round-off.
    if (window == 2 || window == 3) {
      CHECK(amp_input[k] == Approx(0.5 * 9.81 * 1000).epsilon(1e-9));
      ++held_rows;
    }
    CHECK(std::isfinite(amp_A[k]));
    CHECK(amp_A[k] > 0);
    CHECK(std::isfinite(amp_B[k]));
    CHECK(cells[k] > 0);
    CHECK(p01[k] <= p50[k]);
    CHECK(p50[k] <= p99[k]);
    CHECK(a50[k] >= 0);
    CHECK(a50[k] <= a99[k]);
  }
  CHECK(held_rows > 50);  // about 33 rows a period
  for (const auto& [window, changes] : soil_updates) {
    INFO("input period " << window);
    CHECK(changes <= 1);
  }
  // The lock-in profile over the 3 hold cycles: 16 depths from the surface down, every ratio finite.
  REQUIRE(h5::exists(f, "/results/shake-couple/lockin_profile"));
  const auto prof = h5::read_2d<double>(f, "/results/shake-couple/lockin_profile");
  REQUIRE(prof.rows == 16);
  REQUIRE(prof.cols == 2);
  for (std::size_t r = 0; r < prof.rows; ++r) {
    if (r > 0) CHECK(prof(r, 0) > prof(r - 1, 0));
    CHECK(std::isfinite(prof(r, 1)));
    CHECK(prof(r, 1) > 0);
  }
  CHECK(h5::read_double_attribute(h5::open_object(f, "/results/shake-couple/lockin_profile"), "input_amplitude") ==
        Approx(4905.0).epsilon(1e-9));
  // Each depth's lag behind the input, wrapped to (-pi, pi] (postprocess's travel-time V_s reads them).
  const auto lag = h5::read_1d<double>(f, "/results/shake-couple/lockin_profile_phase");
  REQUIRE(lag.size() == 16);
  for (double v : lag) {
    CHECK(v > -kPi);
    CHECK(v <= kPi);
  }
  // The frames carry the low-passed field: NaN in the first (no complete period yet), finite in soil at the last.
  const auto frames = h5::child_names(f, "/frames");
  REQUIRE(frames.size() == 3);
  const auto first = h5::read_2d<double>(f, "/frames/" + frames.front() + "/fluid/excess_pressure_lowpass").data;
  const auto last = h5::read_2d<double>(f, "/frames/" + frames.back() + "/fluid/excess_pressure_lowpass").data;
  const auto last_amp = h5::read_2d<double>(f, "/frames/" + frames.back() + "/fluid/excess_pressure_amplitude").data;
  REQUIRE(first.size() == 200);
  CHECK(std::all_of(first.begin(), first.end(), [](double v) { return std::isnan(v); }));
  CHECK(std::all_of(last.begin(), last.end(), [](double v) { return std::isfinite(v); }));
  CHECK(std::all_of(last_amp.begin(), last_amp.end(), [](double v) { return v >= 0; }));
  CHECK(*std::min_element(last.begin(), last.end()) <= p01.back());
  CHECK(*std::max_element(last.begin(), last.end()) >= p99.back());

  // Interrupted in the middle of a period (500 of 1250 steps) and resumed: the same columns bit for bit.
  const std::string parts = (work / "parts.h5").string();
  REQUIRE(run(monitoring_options(in, parts) + " --checkpoint_every_steps 500 --stop_after_checkpoint",
              (work / "log.1").string()) == 0);
  REQUIRE(run(monitoring_options(in, parts) + " --checkpoint_every_steps 500 --resume", (work / "log.2").string()) == 0);
  auto b = h5::open_file(parts);
  for (const char* name : kMonitoringColumns) {
    INFO(name);
    CHECK(same_bits(h5::read_1d<double>(f, std::string("/history/") + name), h5::read_1d<double>(b, std::string("/history/") + name)));
  }
  CHECK(same_bits(prof.data, h5::read_2d<double>(b, "/results/shake-couple/lockin_profile").data));
  CHECK(same_bits(lag, h5::read_1d<double>(b, "/results/shake-couple/lockin_profile_phase")));
  CHECK(same_bits(last, h5::read_2d<double>(b, "/frames/" + frames.back() + "/fluid/excess_pressure_lowpass").data));

  // postprocess: the seismic histories, the profile's table with the 1-D reference, Fig 9 of the
  // low-passed field where a frame has one (the first has none: drawn unfiltered, with a note).
  const auto figs = work / "figs";
  REQUIRE(run(bin("postprocess") + " --in " + out + " --out " + figs.string() +
                  " --pressure_map lowpass --reference_shear_speed 150 --reference_damping_ratio 0.01",
              (work / "log.post").string()) == 0);
  for (const char* name : {"seismic.csv", "seismic.gp", "lockin_profile.csv", "lockin_profile.gp"}) {
    INFO(name);
    CHECK(fs::exists(figs / name));
  }
  auto text = [](const fs::path& path) {
    std::ifstream in(path);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  CHECK(text(figs / "lockin_profile.csv").rfind("depth_model_m,depth_proto_m,amplitude_over_input,reference_1d,phase_lag_rad", 0) == 0);
  CHECK(text(figs / ("frame" + frames.back() + "_fluid_pressure.csv")).find("excess_pressure_lowpass_kPa") != std::string::npos);
  CHECK(text(figs / ("fig09_frame" + frames.back() + ".gp")).find("using 1:2:5") != std::string::npos);
  CHECK(text(figs / ("fig09_frame" + frames.front() + ".gp")).find("using 1:2:3") != std::string::npos);
  CHECK(text(figs / "notes.txt").find("drawn unfiltered") != std::string::npos);
  CHECK(run(bin("postprocess") + " --in " + out + " --out " + (work / "figs2").string() + " --pressure_map smooth",
            (work / "log.post2").string()) == 2);
  fs::remove_all(work);
}

TEST_CASE("shake-couple monitoring with the fluid off: amp_A and amp_B, no soil pressure columns", "[stage]") {
  const auto dir = tiny_slope_dir();
  const auto work = scratch("shake-monitoring-dry");
  const std::string in = (dir / "consolidate.h5").string(), out = (work / "dry.h5").string();
  REQUIRE(run(monitoring_options(in, out) + " --fluid off", (work / "log").string()) == 0);
  auto f = h5::open_file(out);
  for (const char* name : kMonitoringColumns) {
    INFO(name);
    CHECK(h5::exists(f, std::string("/history/") + name) == (std::string(name).rfind("soil_", 0) != 0));
  }
  const auto t = h5::read_1d<double>(f, "/history/time");
  const auto amp_A = h5::read_1d<double>(f, "/history/amp_A");
  const auto amp_input = h5::read_1d<double>(f, "/history/amp_input");
  REQUIRE(t.size() == amp_A.size());
  CHECK(std::isnan(amp_A.front()));
  CHECK(std::isfinite(amp_A.back()));
  CHECK(amp_A.back() > 0);
  // Rows in period 3 show period 2, held: the input's amplitude exactly.
  std::size_t held = 0;
  for (std::size_t k = 0; k < t.size(); ++k)
    if (t[k] * 3000.0 > 3.1 && t[k] * 3000.0 < 3.9) {
      CHECK(amp_input[k] == Approx(4905.0).epsilon(1e-9));
      ++held;
    }
  CHECK(held > 20);
  CHECK(h5::exists(f, "/results/shake-couple/lockin_profile"));
  fs::remove_all(work);
}
