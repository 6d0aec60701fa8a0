// ConfigPath: where an executable finds the shipped config/ folder at run time (never a path
// compiled into the binary): $ISAC_CONFIG_DIR when set, else ./config in the working
// directory, else the nearest config/ in a folder above the executable (a build tree inside
// the checkout, or an install prefix's share/isac/config).
#pragma once

#include <string>

namespace isac::cli {

// The config folder by the rule above; "config" (relative) when none is found, so that a
// later load names the path it tried.
std::string config_dir();

// config_dir() + "/paper.json": the default scenario of every program.
std::string default_config_path();

// One line for --help texts saying where the default config comes from.
extern const char* const kDefaultConfigHelp;

}  // namespace isac::cli
