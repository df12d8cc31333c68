#include "app/cli.hpp"

#include <map>
#include <ostream>

#include <CLI/CLI.hpp>

#include "app/exit_codes.hpp"

namespace impsph {

namespace {

std::string type_name(const options::Row<RunConfig>& r) {
  switch (r.kind) {
    case options::Kind::integer: return "INT";
    case options::Kind::real: return "FLOAT";
    case options::Kind::text: return "TEXT";
    case options::Kind::flag: return "";
    case options::Kind::choice: {
      std::string s;
      for (const auto& c : r.choices) s += (s.empty() ? "" : "|") + c;
      return "{" + s + "}";
    }
  }
  return "";
}

}  // namespace

Command parse_command_line(int argc, const char* const* argv, std::ostream& out, std::ostream& err) {
  Command cmd;
  CLI::App app{"impsph: energy-consistent implicit mid-point WCSPH"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "impsph " IMPSPH_VERSION);

  CLI::App* run = app.add_subcommand("run", "run a scene, or continue one from a checkpoint");
  auto* restart_opt = run->add_option("--restart", cmd.checkpoint, "continue the run saved in this checkpoint");
  // Every option is read as text and converted by its row, so the messages are the table's and
  // numbers are read strictly (CLI11 would read "024" as octal).
  const RunConfig defaults;
  std::map<std::string, std::string> text;
  std::vector<std::pair<const options::Row<RunConfig>*, CLI::Option*>> bound;
  for (const auto& g : option_groups()) {
    CLI::App* group = run->add_option_group(g.name, g.description);
    for (const auto& r : g.rows) {
      CLI::Option* o = nullptr;
      if (r.kind == options::Kind::flag) {
        o = group->add_flag(r.flag(), r.help);
      } else {
        o = group->add_option(r.flag(), text[r.name], r.help)->type_name(type_name(r));
        o->default_str(options::format(r.get(defaults)));
      }
      bound.emplace_back(&r, o);
    }
  }

  CLI::App* info = app.add_subcommand("info", "print build and machine information");

  try {
    // CLI11 2.1 loops forever on an empty positional argument and reads an empty option value as
    // 0; an empty argument is never meaningful here, so it is refused before CLI11 sees it.
    for (int i = 1; i < argc; ++i)
      if (argv[i][0] == '\0') throw CLI::ValidationError("argument " + std::to_string(i), "is empty");
    app.parse(argc, argv);
    if (info->parsed()) {
      cmd.kind = Command::Kind::info;
      return cmd;
    }
    bool scene_given = false;
    for (const auto& [row, opt] : bound) {
      if (opt->count() == 0) continue;
      if (row->positional) scene_given = true;
      else cmd.given.push_back(row->flag());
      try {
        row->set(cmd.config, options::parse(*row, text[row->name]));
      } catch (const std::invalid_argument& e) {
        throw CLI::ValidationError(e.what());
      }
    }
    if (restart_opt->count() > 0) {
      if (scene_given) throw CLI::ValidationError("--restart", "takes the scene from the checkpoint; give no scene");
      cmd.kind = Command::Kind::restart;
      return cmd;
    }
    if (!scene_given) throw CLI::RequiredError("scene (or --restart FILE)");
    if (cmd.config.output.out.empty()) throw CLI::RequiredError("--out");
    cmd.kind = Command::Kind::run;
  } catch (const CLI::ParseError& e) {
    cmd.kind = Command::Kind::done;
    const int rc = app.exit(e, out, err);
    cmd.exit_code = rc == 0 ? 0 : exit_code::bad_input;
  }
  return cmd;
}

}  // namespace impsph
