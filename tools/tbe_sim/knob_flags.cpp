#include "knob_flags.hpp"

#include <algorithm>
#include <tuple>

#include "tbe/engine/core/errors.hpp"

namespace tbe::cli {
namespace {

const Knob<SimulatedEpisodeConfig>& row_of(std::string_view key) {
  const auto* k = find_knob(simulated_knobs(), key);
  if (k == nullptr) throw std::logic_error("tbe_sim: no knob '" + std::string(key) + "'");
  return *k;
}

std::string help_of(const KnobSpec& s) {
  std::string h(s.doc);
  if (s.kind != KnobKind::flag && s.kind != KnobKind::section) h += "; " + describe_knob_domain(s);
  return h;
}

// "KEY=VALUE" split, the key checked against the table. The messages name no option: CLI11's
// validator puts "--set: " before them.
std::pair<const Knob<SimulatedEpisodeConfig>*, std::string> setting_of(const std::string& s) {
  const auto eq = s.find('=');
  if (eq == std::string::npos) throw InputError("takes KEY=VALUE (got " + s + ")");
  const auto* k = find_knob(simulated_knobs(), std::string_view(s).substr(0, eq));
  if (k == nullptr) {
    throw InputError("unknown key '" + s.substr(0, eq) +
                     "' (tools/example_config.yaml lists them)");
  }
  return {k, s.substr(eq + 1)};
}

}  // namespace

std::string flag_of(std::string_view key) {
  std::string f = "--" + std::string(key);
  std::replace(f.begin(), f.end(), '_', '-');
  return f;
}

KnobFlags::KnobFlags(CLI::App& cmd,
                     const std::vector<std::pair<std::string_view, std::string>>& keys) {
  const SimulatedEpisodeConfig defaults;
  for (const auto& [key, name] : keys) {
    const auto& k = row_of(key);
    Flag& f = flags_.emplace_back(Flag{key, {}, nullptr});
    const std::string names = name.empty() ? flag_of(key) : name;
    f.option = cmd.add_option(names, f.text, help_of(k.spec))
                   ->default_str(format_knob_value(k.spec, k.get(defaults)))
                   ->check(CLI::Validator(
                       [spec = k.spec](std::string& text) -> std::string {
                         try {
                           (void)parse_knob_text(spec, text);
                         } catch (const InputError& e) {
                           return e.what();
                         }
                         return {};
                       },
                       ""));
    std::string type = k.spec.kind == KnobKind::count  ? "INT"
                       : k.spec.kind == KnobKind::real ? "FLOAT"
                       : k.spec.kind == KnobKind::list ? "LIST"
                                                       : "WORD";
    if (!k.spec.unit.empty()) type += " [" + std::string(k.spec.unit) + "]";
    f.option->type_name(type);
  }
  cmd.add_option("--set", sets_,
                 "KEY=VALUE: any key of the --config file (tools/example_config.yaml), after the "
                 "file and the flags; repeatable")
      ->check(CLI::Validator(
          [](std::string& s) -> std::string {
            const Knob<SimulatedEpisodeConfig>* k = nullptr;
            try {
              std::string text;
              std::tie(k, text) = setting_of(s);
              (void)parse_knob_text(k->spec, text);
            } catch (const InputError& e) {
              return k == nullptr ? e.what() : std::string(k->spec.key) + ": " + e.what();
            }
            return {};
          },
          ""))
      ->type_name("KEY=VALUE");
  cmd.add_option("--config", config_file_,
                 "YAML file of episode and simulated-robot parameters (tools/example_config.yaml "
                 "lists every key); the flags given here override it");
}

std::string KnobFlags::settings_yaml() const {
  std::string out;
  for (const std::string& s : sets_) {
    const auto [k, text] = setting_of(s);
    out += std::string(k->spec.key) + ": " +
           format_knob_value(k->spec, parse_knob_text(k->spec, text)) + "\n";
  }
  return out;
}

SimulatedEpisodeConfig KnobFlags::config() const {
  SimulatedEpisodeConfig c;
  if (!config_file_.empty()) c = load_simulated_config(config_file_);
  for (const Flag& f : flags_) {
    if (f.option->count() == 0) continue;
    const auto& k = row_of(f.key);
    try {
      k.set(c, parse_knob_text(k.spec, f.text));
    } catch (const InputError& e) {
      throw InputError(flag_of(f.key) + ": " + e.what());
    }
  }
  for (const std::string& s : sets_) {
    const auto [k, text] = setting_of(s);
    try {
      k->set(c, parse_knob_text(k->spec, text));
    } catch (const InputError& e) {
      throw InputError("--set: " + std::string(k->spec.key) + ": " + e.what());
    }
  }
  validate(c);
  return c;
}

}  // namespace tbe::cli
