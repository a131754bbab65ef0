// The `kiln preview` and `kiln check` subcommands (cli/preview_cli.cpp; docs/cli.md).
#pragma once

#include <CLI/CLI.hpp>

#include <memory>

struct PreviewCommands;

// Adds both subcommands to `app`; the returned object holds their options.
std::shared_ptr<PreviewCommands> add_preview_commands(CLI::App& app);

// Runs the one that was given and returns its exit code; -1 when neither was.
int run_preview_commands(PreviewCommands& commands);
