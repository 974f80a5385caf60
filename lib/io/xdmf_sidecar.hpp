#pragma once
// The XDMF sidecar of a state file (docs/state-format.md, "The XDMF sidecar"): the particles as a
// point cloud ParaView opens, with HDF references relative to the .xdmf so the pair can be moved.
#include <string>

#include "integrate/dem_system.hpp"
#include "io/state_file.hpp"

namespace mhslide {

// &, <, >, " as XML entities (file names and notes inside attributes).
std::string xml_escape(const std::string& s);
// The sidecar's text for the state file h5_basename holding sys.
std::string xdmf_text(const std::string& h5_basename, const DemSystem& sys, const StateHeader& h);

}  // namespace mhslide
