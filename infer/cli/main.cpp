// `decouple`: the animator's command line. Errors are printed as one line on stderr, exit code 1;
// usage errors come from CLI11 with exit code 2 or more.

#include "cli/commands.h"
#include "config/config_reader.h"
#include "core/file_io.h"

#include <CLI/CLI.hpp>

#include <exception>
#include <filesystem>
#include <iostream>
#include <new>
#include <system_error>

int main(int argc, char** argv) {
  CLI::App app{"decouple: split motion capture into body mechanics and expressiveness, and edit the layers"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "decouple 0.1.0");
  decouple::cli::Reporter reporter;
  decouple::cli::add_clip_commands(app, reporter);
  decouple::cli::add_data_commands(app, reporter);
  decouple::cli::add_layer_commands(app, reporter);
  decouple::cli::add_calibrate_command(app, reporter);
  decouple::cli::add_adapt_command(app, reporter);
  decouple::cli::add_evaluate_command(app, reporter);
  decouple::cli::add_metrics_command(app, reporter);
  decouple::cli::add_stream_command(app, reporter);
  decouple::cli::add_view_command(app, reporter);
  // CLI11 reports an unknown command as "A subcommand is required"; name it, and the closest one.
  bool known = argc < 2 || argv[1][0] == '-';
  for (const CLI::App* sub : app.get_subcommands({})) known = known || sub->check_name(argv[1]);
  if (!known) {
    std::string names, closest;
    int best = 3;  // suggest only near misses
    for (const CLI::App* sub : app.get_subcommands({})) {
      names += (names.empty() ? "" : ", ") + sub->get_name();
      if (const int d = decouple::edit_distance(argv[1], sub->get_name()); d < best) {
        best = d;
        closest = sub->get_name();
      }
    }
    std::cerr << decouple::error_at("decouple", "unknown command " + decouple::quoted(argv[1]) +
                                                    (closest.empty() ? "" : " (did you mean '" + closest + "'?)") + "; commands: " + names)
                     .message
              << '\n';
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    // --help and --version print to stdout too: a full disk there is a failure, not exit 0.
    if (const decouple::Status out = decouple::finish_standard_output(); code == 0 && !out.ok()) {
      std::cerr << out.message() << '\n';
      return 1;
    }
    return code;
  } catch (const std::bad_alloc&) {
    // Inputs are capped before they are allocated, but the caps are generous for a machine with
    // little memory: say which input it was.
    std::string inputs;
    for (int i = 2; i < argc; ++i)
      if (std::error_code ec; argv[i][0] != '-' && std::filesystem::is_regular_file(argv[i], ec))
        inputs += (inputs.empty() ? "" : ", ") + std::string(argv[i]);
    std::cerr
        << decouple::error_at("decouple", std::string("out of memory (") + argv[1] + (inputs.empty() ? "" : " on " + inputs) + ")").message
        << '\n';
    return 1;
  } catch (const std::exception& e) {
    // Only programmer errors or resource exhaustion get here; user-input errors are Results.
    std::cerr << decouple::error_at("decouple", e.what()).message << '\n';
    return 1;
  }
  // Output that never arrived (a full disk, a closed pipe) is a failure, whatever the command did.
  if (const decouple::Status out = decouple::finish_standard_output(); !out.ok()) {
    // A command that failed has said why (a stream stopped by the full disk says it once).
    if (reporter.exit_code() == 0) std::cerr << out.message() << '\n';
    return 1;
  }
  return reporter.exit_code();
}
