#pragma once
// One declaration per parameter (name, unit, default, allowed range, one-line doc) drives the
// CLI11 option (--name and --name-with-hyphens), the case-file key (the same name, in the tool's
// TOML section), validation (out of range -> exit 2, never a silent clamp), --help and the docs
// page (markdown()).
#include <CLI/CLI.hpp>
#include <limits>
#include <string>
#include <vector>

namespace mhslide {

struct ParameterDoc {
  std::string key, unit, doc, default_value, allowed;
};

class ParameterSet {
 public:
  explicit ParameterSet(CLI::App& app) : app_(app) {}
  static constexpr double kInf = std::numeric_limits<double>::infinity();

  CLI::Option* real(const std::string& key, double& value, const std::string& unit, const std::string& doc,
                    double lo = -kInf, double hi = kInf);
  CLI::Option* integer(const std::string& key, long& value, const std::string& unit, const std::string& doc,
                       long lo = std::numeric_limits<long>::min(), long hi = std::numeric_limits<long>::max());
  CLI::Option* choice(const std::string& key, std::string& value, const std::string& doc,
                      const std::vector<std::string>& choices);
  CLI::Option* text(const std::string& key, std::string& value, const std::string& doc);
  CLI::Option* flag(const std::string& key, bool& value, const std::string& doc);

  const std::vector<ParameterDoc>& docs() const { return docs_; }
  // A markdown table of every parameter: the docs page of a tool.
  std::string markdown() const;

 private:
  std::string names(const std::string& key) const;
  CLI::App& app_;
  std::vector<ParameterDoc> docs_;
};

}  // namespace mhslide
