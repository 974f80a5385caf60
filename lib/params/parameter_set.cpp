#include "params/parameter_set.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace mhslide {

namespace {
std::string fmt(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  std::ostringstream s;
  s << v;
  return s.str();
}
std::string with_unit(const std::string& doc, const std::string& unit) {
  return doc + " [" + (unit.empty() ? "-" : unit) + "]";
}
}  // namespace

std::string ParameterSet::names(const std::string& key) const {
  std::string hyphen = key;
  std::replace(hyphen.begin(), hyphen.end(), '_', '-');
  return hyphen == key ? "--" + key : "--" + key + ",--" + hyphen;
}

CLI::Option* ParameterSet::real(const std::string& key, double& value, const std::string& unit,
                                const std::string& doc, double lo, double hi) {
  auto* o = app_.add_option(names(key), value, with_unit(doc, unit))->capture_default_str();
  // NaN compares false with every bound, so a range check alone lets it through (and a NaN duration
  // or time step then hangs a run): refused for every real parameter, bounded or not.
  o->check(CLI::Validator(
      [key](std::string& in) -> std::string {
        const double v = std::strtod(in.c_str(), nullptr);
        return std::isnan(v) ? key + " = " + in + " is not a number; give a finite value" : std::string();
      },
      "", "not-nan"));
  std::string allowed;
  if (!std::isinf(lo) || !std::isinf(hi)) {
    o->check(CLI::Range(lo, hi));
    allowed = "[" + fmt(lo) + ", " + fmt(hi) + "]";
  }
  docs_.push_back({key, unit.empty() ? "-" : unit, doc, fmt(value), allowed});
  return o;
}

CLI::Option* ParameterSet::integer(const std::string& key, long& value, const std::string& unit,
                                   const std::string& doc, long lo, long hi) {
  auto* o = app_.add_option(names(key), value, with_unit(doc, unit))->capture_default_str();
  o->check(CLI::Range(lo, hi));
  std::string allowed = "[" + std::to_string(lo) + ", " +
                        (hi == std::numeric_limits<long>::max() ? std::string("inf") : std::to_string(hi)) + "]";
  docs_.push_back({key, unit.empty() ? "-" : unit, doc, std::to_string(value), allowed});
  return o;
}

CLI::Option* ParameterSet::choice(const std::string& key, std::string& value, const std::string& doc,
                                  const std::vector<std::string>& choices) {
  auto* o = app_.add_option(names(key), value, doc)->capture_default_str()->check(CLI::IsMember(choices));
  std::string allowed;
  for (const auto& c : choices) allowed += (allowed.empty() ? "" : " | ") + c;
  docs_.push_back({key, "-", doc, value, allowed});
  return o;
}

CLI::Option* ParameterSet::text(const std::string& key, std::string& value, const std::string& doc) {
  auto* o = app_.add_option(names(key), value, doc)->capture_default_str();
  docs_.push_back({key, "-", doc, value, ""});
  return o;
}

CLI::Option* ParameterSet::flag(const std::string& key, bool& value, const std::string& doc) {
  std::string hyphen = key;
  std::replace(hyphen.begin(), hyphen.end(), '_', '-');
  std::string spec = "--" + key + (hyphen == key ? "" : ",--" + hyphen) + ",!--no-" + hyphen;
  auto* o = app_.add_flag(spec, value, doc)->capture_default_str();
  docs_.push_back({key, "-", doc, value ? "true" : "false", "true | false"});
  return o;
}

std::string ParameterSet::markdown() const {
  std::ostringstream s;
  s << "| key | unit | default | allowed | meaning |\n| --- | --- | --- | --- | --- |\n";
  for (const auto& d : docs_)
    s << "| `" << d.key << "` | " << d.unit << " | " << d.default_value << " | " << d.allowed << " | " << d.doc << " |\n";
  return s.str();
}

}  // namespace mhslide
