#include "scene/tool_runner.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "core/error.hpp"
#include "core/progress.hpp"
#include "params/case_file.hpp"
#include "mhslide/version.hpp"

namespace mhslide {

std::string iso8601_now() {
  std::time_t t = std::time(nullptr);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return buf;
}

ProvenanceEntry ToolContext::provenance(const std::string& status) const {
  ProvenanceEntry p;
  p.tool = tool;
  p.version = kVersion;
  p.git = kGitHash;
  p.command = command_line;
  p.config = config_text;
  p.started = started;
  p.finished = iso8601_now();
  p.status = status;
  return p;
}

namespace {

// The value of --name VALUE or --name=VALUE in argv, if present.
bool prescan(int argc, char** argv, const std::string& name, std::string& value) {
  for (int k = 1; k < argc; ++k) {
    std::string a = argv[k];
    if (a == name && k + 1 < argc) { value = argv[k + 1]; return true; }
    if (a.rfind(name + "=", 0) == 0) { value = a.substr(name.size() + 1); return true; }
  }
  return false;
}

void check_output_path(const std::string& out, bool folder) {
  // Before any work: a folder (or nothing) as --out would only fail at the final rename.
  if (out.empty()) throw InputError("--out is empty: give the path of the output file (e.g. --out shake.h5)");
  struct stat ost{};
  if (!folder && (out.back() == '/' || (stat(out.c_str(), &ost) == 0 && S_ISDIR(ost.st_mode))))
    throw InputError("--out " + out + " is a folder: give a file path in it (e.g. --out " + out +
                     (out.back() == '/' ? "" : "/") + "state.h5)");
  std::string dir = ".";
  auto slash = out.find_last_of('/');
  if (slash != std::string::npos) dir = slash == 0 ? "/" : out.substr(0, slash);
  struct stat st{};
  if (stat(dir.c_str(), &st) != 0 || !S_ISDIR(st.st_mode))
    throw InputError("--out " + out + ": folder " + dir + " does not exist; create it first");
  if (access(dir.c_str(), W_OK) != 0) throw InputError("--out " + out + ": folder " + dir + " is not writable");
}

}  // namespace

int run_tool(int argc, char** argv, const ToolSpec& spec,
             const std::function<void(ParameterSet&, ToolContext&)>& declare,
             const std::function<void(ToolContext&)>& body) {
  const std::string me = spec.name;
  ToolContext ctx;
  ctx.tool = spec.name;
  ctx.started = iso8601_now();
  for (int k = 0; k < argc; ++k) ctx.command_line += (k ? " " : "") + std::string(argv[k]);

  CLI::App app{spec.description + "\nUnits are SI at model scale unless an option says prototype. Options override "
               "the case file (--config, section [" + spec.name + "] or --section). --parameters-markdown prints the "
               "parameter table (key, unit, default, allowed, meaning; docs/parameters.md) and exits."};
  app.set_version_flag("--version", std::string(me) + " (mhslide " + kVersion + ", git " + kGitHash + ")");
  app.add_option("--config", ctx.config_path, "Case file (TOML); its section [--section] supplies the options");
  ctx.section = spec.name;
  app.add_option("--section", ctx.section, "Section of the case file to read")->capture_default_str();
  if (!spec.input_stages.empty()) {
    std::string stages;
    for (const auto& s : spec.input_stages) stages += (stages.empty() ? "" : ", ") + s;
    auto* o = app.add_option("--in", ctx.in_path, "Input state file (HDF5) of stage: " + stages);
    if (spec.input_required) o->required();
  }
  app.add_option("--out", ctx.out_path, "Output state file (HDF5); written atomically, with an .xdmf sidecar")
      ->required();
  app.add_option("--threads", ctx.threads, "OpenMP threads (0 = all cores) [-]")
      ->capture_default_str()->check(CLI::Range(0, 1024));
  ParameterSet ps(app);

  try {
    // The input's format and stage come first, before any other option or config validation.
    std::string in;
    if (!spec.input_stages.empty() && prescan(argc, argv, "--in", in)) {
      std::string stage = read_stage(in);
      bool ok = false;
      for (const auto& s : spec.input_stages) ok = ok || s == stage;
      if (!ok) {
        std::string stages;
        for (const auto& s : spec.input_stages) stages += (stages.empty() ? "" : ", ") + s;
        throw InputError(in + " is a '" + stage + "' state; " + me + " needs one of: " + stages +
                         " (run the stages in order)");
      }
    }
    std::string section;
    if (prescan(argc, argv, "--section", section)) ctx.section = section;
    declare(ps, ctx);
    // docs/parameters.md is generated from these declarations (scripts/parameters-doc.sh; a test
    // fails when the committed page is stale): the tool's table in Markdown, nothing run.
    for (int k = 1; k < argc; ++k)
      if (std::string(argv[k]) == "--parameters-markdown") {
        std::printf("## %s\n\n%s\n\n%s\n", me.c_str(), spec.description.c_str(), ps.markdown().c_str());
        return 0;
      }
    // The case file's section becomes option arguments placed before the command line's, for
    // the options the command line does not set (the command line overrides the case file).
    std::vector<std::string> args;
    for (int k = argc - 1; k >= 1; --k) args.emplace_back(argv[k]);  // CLI11 parses a reversed vector
    std::string config;
    if (prescan(argc, argv, "--config", config)) {
      std::ifstream f(config);
      if (!f) throw InputError("cannot read case file " + config + ": no such file (give the path of a pipelines/*.toml)");
      std::stringstream ss;
      ss << f.rdbuf();
      ctx.config_text = ss.str();
      auto sections = case_sections(ctx.config_text);
      bool found = false;
      for (const auto& s : sections) found = found || s == ctx.section;
      if (!found)
        throw InputError("case file " + config + " has no section [" + ctx.section + "] (use --section to pick one)");
      for (const auto& e : case_section_entries(ctx.config_text, ctx.section, config)) {
        if (e.key == "config" || e.key == "section" || e.key == "in" || e.key == "out")
          throw InputError(config + ":" + std::to_string(e.line) + ": '" + e.key + "' belongs on the command line");
        const CLI::Option* opt = nullptr;
        try { opt = app.get_option("--" + e.key); } catch (const CLI::OptionNotFound&) { opt = nullptr; }
        if (!opt)
          throw InputError(config + ":" + std::to_string(e.line) + ": unknown key '" + e.key + "' in [" + ctx.section +
                           "] (see " + me + " --help for the keys)");
        // Checked even when the command line overrides the key: the case file is wrong either way.
        if (e.is_bool && opt->get_expected_min() > 0)
          throw InputError(config + ":" + std::to_string(e.line) + ": " + e.key + " = " + e.value + ", but " + e.key +
                           " takes a value, not true or false (see " + me + " --help for its unit)");
        bool on_command_line = false;
        for (const auto& name : opt->get_lnames()) {
          std::string v;
          on_command_line = on_command_line || prescan(argc, argv, "--" + name, v);
          for (int k = 1; k < argc; ++k) on_command_line = on_command_line || std::string(argv[k]) == "--" + name ||
                                                               std::string(argv[k]) == "--no-" + name;
        }
        if (on_command_line) continue;
        if (e.is_bool) {
          // "--no-" + the hyphenated key, as ParameterSet::flag declares it (the option's last long
          // name is that negation itself, so it cannot be prefixed again).
          std::string hyphen = e.key;
          for (auto& ch : hyphen) if (ch == '_') ch = '-';
          args.push_back(e.value == "true" ? "--" + e.key : "--no-" + hyphen);
        }
        else args.push_back("--" + e.key + "=" + e.value);
      }
    }
    try {
      app.parse(args);
    } catch (const CLI::CallForHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
      return app.exit(e);
    } catch (const CLI::ParseError& e) {
      std::string msg = e.what();
      for (auto& ch : msg) if (ch == '\n') ch = ' ';
      std::fprintf(stderr, "%s: %s (see %s --help)\n", me.c_str(), msg.c_str(), me.c_str());
      return 2;
    }
    for (const CLI::Option* o : app.get_options())
      if (o->count() > 0 && !o->get_lnames().empty()) ctx.given.push_back(o->get_lnames().front());
    check_output_path(ctx.out_path, spec.output_is_folder);
    // --out naming the input (the same file by another spelling, or a link to it) would replace
    // the input the stage is still reading from: refused before anything runs.
    if (!ctx.in_path.empty() && !ctx.out_path.empty()) {
      std::error_code e1, e2;
      const auto in = std::filesystem::weakly_canonical(ctx.in_path, e1);
      const auto out = std::filesystem::weakly_canonical(ctx.out_path, e2);
      if (!e1 && !e2 && in == out)
        throw InputError("--out " + ctx.out_path + " is the input file " + ctx.in_path +
                         "; give another output path (the input is left as it is)");
      // The checkpoint of this --out is removed once the output is written: as --in it would be lost.
      std::error_code e3;
      const auto own_checkpoint = std::filesystem::weakly_canonical(checkpoint_path_for(ctx.out_path), e3);
      if (!e1 && !e3 && in == own_checkpoint)
        throw InputError("--in " + ctx.in_path + " is the checkpoint of --out " + ctx.out_path +
                         ", which a finished run deletes: continue it with --resume and the command that wrote it, or "
                         "give another --out");
    }
    if (!ctx.config_path.empty()) {
      std::error_code e1, e2;
      const auto cfg = std::filesystem::weakly_canonical(ctx.config_path, e1);
      const auto out = std::filesystem::weakly_canonical(ctx.out_path, e2);
      if (!e1 && !e2 && cfg == out)
        throw InputError("--out " + ctx.out_path + " is the case file " + ctx.config_path + "; give another output path");
    }
    body(ctx);
    return 0;
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s: %s\n", me.c_str(), e.what());
    return 2;
  } catch (const RunError& e) {
    std::fprintf(stderr, "%s: %s\n", me.c_str(), e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", me.c_str(), e.what());
    return 1;
  }
}

std::string input_identity(const StateFile& in, std::size_t disks) {
  return std::to_string(disks) + "|" + std::to_string(in.header.time) + "|" +
         (in.provenance.empty() ? std::string() : in.provenance.back().finished);
}

bool ToolContext::was_given(const std::string& key) const { return std::find(given.begin(), given.end(), key) != given.end(); }

void reconcile_contact_law(const StateFile& in, const ToolContext& ctx, UnbondedJiangParams& law) {
  for (const auto& [key, recorded] : in.contact_law)
    for (const auto& k : kContactLawMaterialKeys) {
      if (key != k.key || law.*k.member == recorded) continue;
      char line[300];
      if (ctx.was_given(key)) {
        std::snprintf(line, sizeof line, "%s = %.6g %s here, but the input %s was made with %.6g %s: the contacts change law now",
                      k.key, law.*k.member, k.unit, ctx.in_path.c_str(), recorded, k.unit);
        log_warning(line);
      } else {
        std::snprintf(line, sizeof line, "%s: %s = %.6g %s, as the input was made with (this tool's default is %.6g)",
                      ctx.tool.c_str(), k.key, recorded, k.unit, law.*k.member);
        log_info(line);
        law.*k.member = recorded;
      }
    }
}

std::string checkpoint_path_for(const std::string& out) {
  std::string base = out;
  if (base.size() > 3 && base.substr(base.size() - 3) == ".h5") base.resize(base.size() - 3);
  return base + ".checkpoint.h5";
}

std::string resumable_command(const std::string& command) {
  std::istringstream ss(command);
  std::string tok, out;
  bool skip_next = false;
  bool first = true;
  while (ss >> tok) {
    if (first) { first = false; continue; }  // the executable's path
    if (skip_next) { skip_next = false; continue; }
    const std::string key = tok.substr(0, tok.find('='));
    const bool with_value = tok.find('=') == std::string::npos;
    if (key == "--resume" || key == "--stop_after_checkpoint" || key == "--stop-after-checkpoint") continue;
    if (key == "--threads" || key == "--checkpoint_minutes" || key == "--checkpoint-minutes" || key == "--stop_at" ||
        key == "--stop-at") { skip_next = with_value; continue; }
    out += tok + " ";
  }
  return out;
}

std::string checkpoint_fingerprint(const ToolContext& ctx) {
  std::string fp = std::string("model ") + kModelRevision + "|[" + ctx.section + "]";
  if (!ctx.config_text.empty())
    for (const auto& e : case_section_entries(ctx.config_text, ctx.section, ctx.config_path)) fp += e.key + "=" + e.value + ";";
  return fp + "|" + resumable_command(ctx.command_line);
}

void stamp_checkpoint(hid_t checkpoint_group, const std::string& fingerprint, uint64_t threads) {
  h5::write_attribute(checkpoint_group, "fingerprint", fingerprint);
  h5::write_uint_attribute(checkpoint_group, "threads", threads);
}

void check_checkpoint_stamp(hid_t checkpoint_group, const std::string& path, const std::string& fingerprint,
                            uint64_t threads) {
  const std::string written =
      h5::has_attribute(checkpoint_group, "fingerprint") ? h5::read_string_attribute(checkpoint_group, "fingerprint") : "";
  if (written != fingerprint) {
    // checkpoint_fingerprint's part begins "model <revision>|" (shake-couple puts the input's identity
    // before it); a checkpoint of before 2026-12-18 has none.
    const auto revision_of = [](const std::string& f) {
      std::size_t at = f.rfind("model ", 0) == 0 ? 0 : f.find("|model ");
      if (at == std::string::npos) return std::string("before 2026-12-18");
      at = f.find("model ", at) + 6;
      return f.substr(at, f.find('|', at) - at);
    };
    if (revision_of(written) != revision_of(fingerprint))
      throw InputError("the checkpoint " + path + " was written by model revision '" + revision_of(written) +
                       "' and this build is '" + revision_of(fingerprint) +
                       "' (a default or a law changed since); delete it to start the stage over with this build");
    throw InputError("the checkpoint " + path + " was written with other inputs or options; delete it to start over, or "
                     "rerun with the same command");
  }
  if (h5::has_attribute(checkpoint_group, "threads")) {
    const uint64_t written_threads = h5::read_uint_attribute(checkpoint_group, "threads");
    if (written_threads != threads)
      log_warning("the checkpoint was written with " + std::to_string(written_threads) + " threads and this run uses " +
                  std::to_string(threads) + ": the result will not be bit-identical to an uninterrupted run");
  }
}

}  // namespace mhslide
