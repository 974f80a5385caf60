#include "scene/deposit_output.hpp"

#include <cstdio>

#include "core/error.hpp"
#include "io/hdf5.hpp"

namespace mhslide {

void write_deposit_report(hid_t file, const DepositReport& rep) {
  auto g = h5::create_group(file, "/results/deposit");
  h5::write_1d(g, "layer_bottom", rep.layer_bottom);
  h5::write_1d(g, "layer_top", rep.layer_top);
  h5::write_1d(g, "layer_target_void_ratio", rep.layer_target_void_ratio);
  h5::write_1d(g, "layer_void_ratio", rep.layer_void_ratio);
  h5::write_attribute(g, "interior_void_ratio", rep.interior_void_ratio);
  h5::write_attribute(g, "mean_overlap_ratio", rep.mean_overlap_ratio);
  h5::write_attribute(g, "final_unbalanced_ratio", rep.final_unbalanced_ratio);
  h5::write_attribute(g, "final_max_speed", rep.final_max_speed);
  h5::write_attribute(g, "final_fast_disks", static_cast<int64_t>(rep.final_fast_disks));
  h5::write_attribute(g, "total_steps", static_cast<int64_t>(rep.total_steps));
}

void check_deposit_fingerprint(const std::string& checkpoint_path, const std::string& fingerprint) {
  auto f = h5::open_file(checkpoint_path);
  auto g = h5::open_group(f, "/checkpoint");
  if (!h5::has_attribute(g, "fingerprint") || h5::read_string_attribute(g, "fingerprint") != fingerprint)
    throw InputError("the checkpoint " + checkpoint_path + " was written with another case or options; delete it to "
                     "start over, or rerun with the same command");
}

void print_deposit_report(const DepositReport& rep, std::size_t disks, double dt, double target_void_ratio) {
  std::fprintf(stderr, "deposit: %zu disks, %ld steps of %.3g s\n", disks, rep.total_steps, dt);
  std::fprintf(stderr, "  layer  bottom[m]  top[m]  e_i(compaction)  e(final)\n");
  for (std::size_t k = 0; k < rep.layer_void_ratio.size(); ++k)
    std::fprintf(stderr, "  %5zu  %9.4f  %6.4f  %15.4f  %8.4f\n", k + 1, rep.layer_bottom[k], rep.layer_top[k],
                 rep.layer_target_void_ratio[k], rep.layer_void_ratio[k]);
  std::fprintf(stderr, "  interior void ratio %.4f (target %.4f), mean overlap %.3f %% of mean radius, vmax %.2e m/s\n",
               rep.interior_void_ratio, target_void_ratio, 100 * rep.mean_overlap_ratio, rep.final_max_speed);
}

}  // namespace mhslide
