#pragma once
// Verlet neighbour lists with contact history. Disk pairs: a CSR half list (for particle i the
// partners j > i within r_i + r_j + skin), built from exact cell lists (cells >= 2 r_max + skin,
// so no contact is ever missed). Disk-wall candidates: a CSR list per particle. History lives in
// arrays parallel to the lists and is carried across rebuilds by matching pairs, so tangential and
// rolling springs and plastic overlaps survive any number of rebuilds.
#include <cstdint>
#include <vector>

#include "contact/contact_state.hpp"

namespace mhslide {

struct ContactList {
  std::vector<uint32_t> start;      // N + 1
  std::vector<uint32_t> partner;    // j > i
  std::vector<ContactHistory> history;
  std::vector<uint32_t> wall_start; // N + 1
  std::vector<uint32_t> wall_id;
  std::vector<ContactHistory> wall_history;
  std::vector<double> reference_x, reference_y;  // positions at the last build, m
  uint64_t builds = 0;

  std::size_t pair_entries() const { return partner.size(); }
  void clear() { *this = ContactList{}; }
};

inline bool history_is_active(const ContactHistory& h) {
  return h.max_overlap != 0.0 || h.shear_force != 0.0 || h.rolling_moment != 0.0 || h.bond >= 0;
}

// A contact with history, addressed by particle indices (j is a wall index when is_wall).
struct ContactRecord {
  uint32_t i = 0, j = 0;
  bool is_wall = false;
  ContactHistory history;
};

}  // namespace mhslide
