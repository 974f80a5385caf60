#include "io/xdmf_sidecar.hpp"

#include <cstdio>
#include <sstream>

namespace mhslide {

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char ch : s) {
    switch (ch) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += ch;
    }
  }
  return out;
}

// The sidecar: the particles as a point cloud (one vertex cell per particle). HDF references are
// relative to the .xdmf, so the pair can be moved together.
// The fluid grid and the frames are in postprocess's frames.xdmf (io/postprocess.cpp).
std::string xdmf_text(const std::string& h5_basename, const DemSystem& sys, const StateHeader& h) {
  const std::string n = std::to_string(sys.particles.size());
  const std::string file = xml_escape(h5_basename);
  auto item = [&](const std::string& dims, const char* type, int precision, const std::string& dataset) {
    return "<DataItem Dimensions=\"" + dims + "\" NumberType=\"" + type + "\" Precision=\"" +
           std::to_string(precision) + "\" Format=\"HDF\">" + file + ":" + dataset + "</DataItem>";
  };
  auto attribute = [&](const char* name, const char* kind, const std::string& dims, const char* type, int precision) {
    return std::string("      <Attribute Name=\"") + name + "\" AttributeType=\"" + kind +
           "\" Center=\"Node\">\n        " + item(dims, type, precision, std::string("/particles/") + name) +
           "\n      </Attribute>\n";
  };
  char time[64];
  std::snprintf(time, sizeof time, "%.17g", h.time);
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n"
    << "<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
    << "<Xdmf Version=\"3.0\">\n"
    << "  <Domain>\n"
    << "    <Grid Name=\"particles\" GridType=\"Uniform\">\n"
    << "      <Time Value=\"" << time << "\"/>\n"
    << "      <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\" NodesPerElement=\"1\"/>\n"
    << "      <Geometry GeometryType=\"XY\">\n"
    << "        " << item(n + " 2", "Float", 8, "/particles/position") << "\n"
    << "      </Geometry>\n"
    << attribute("radius", "Scalar", n, "Float", 8) << attribute("velocity", "Vector", n + " 2", "Float", 8)
    << attribute("omega", "Scalar", n, "Float", 8) << attribute("zone", "Scalar", n, "Int", 4)
    << attribute("monitor", "Scalar", n, "Int", 4) << "    </Grid>\n"
    << "  </Domain>\n"
    << "</Xdmf>\n";
  return x.str();
}

}  // namespace mhslide
