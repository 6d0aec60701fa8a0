// ConfigParams: the table of the config's model parameters. Each row names one parameter by
// its dotted config key ("comm.antenna_gain_dbi"), the Config member it sets, its type, its
// range and whether a section may leave it out. It is the one source of truth for reading
// them: parse_config reads every section through it, and `isac snapshot` params override
// parameters through it, with the same validation and the same messages.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "services/sim/config.hpp"
#include "services/sim/json_reader.hpp"

namespace isac::sim {

// The type of one parameter's value, and so how it is checked.
enum class ParamKind {
  // A number in [min, max].
  kNumber,
  // An integer in [min, max].
  kInteger,
  // An array of numbers, each in [min, max], of min_length to max_length entries.
  kNumberList,
  // Two numbers [low, high], each in [min, max], low below high (or equal unless strict);
  // with pair_from_number also one number v, meaning [v, v].
  kOrderedPair,
  // One name of `choices`.
  kChoice,
};

// One model parameter of the config.
struct ConfigParam {
  // Dotted key as written in config files: the section, a dot, the field.
  std::string key;
  // The type of its value.
  ParamKind kind = ParamKind::kNumber;
  // False when a section may leave it out (the Config default then stays).
  bool required = true;
  // Range of the value (of each element of a list or a pair).
  double min = 0, max = 0;
  // Length range of a number list.
  size_t min_length = 0, max_length = 0;
  // A pair's order: true when low < high is required (else low <= high), and the form the
  // error message names ("[g1, g2] with g1 < g2").
  bool strict_order = false;
  std::string order_form;
  // True when a pair may also be written as one number v, read as [v, v].
  bool pair_from_number = false;
  // Allowed names of a choice, in the order of the enum values they select.
  std::vector<std::string> choices;
  // The member it sets, by kind: a number (the low end of a pair), an integer, a list, the
  // high end of a pair, or the enum a choice's index selects.
  double& (*number)(Config&) = nullptr;
  int& (*integer)(Config&) = nullptr;
  std::vector<double>& (*numbers)(Config&) = nullptr;
  double& (*pair_high)(Config&) = nullptr;
  void (*choose)(Config&, int index) = nullptr;

  // The section part of the key ("comm").
  std::string section() const;
  // The field part of the key ("antenna_gain_dbi").
  std::string field() const;
};

// Every model parameter, section by section in config-file order.
const std::vector<ConfigParam>& config_params();

// The parameter with dotted key `key`, or nullptr.
const ConfigParam* find_config_param(const std::string& key);

// Reads `param` from key `field` of `reader` into `config`, validated as in a config file
// (messages name reader's path and `field`); an absent optional parameter leaves `config` as is.
void read_config_param(const ConfigParam& param, JsonReader& reader, const std::string& field, Config& config);

}  // namespace isac::sim
