// UAV ids of an agent: the --uav syntax ("0,2,5", ranges "0-49", mixes "0-9,20,30-39") and
// how logs and participant names write a set of ids.
#pragma once

#include <string>
#include <vector>

namespace isac::uav {

// Parses "0,2,5", ranges "0-49" and mixes "0-9,20,30-39" into UAV ids in the given order;
// throws std::invalid_argument naming the bad item ("5-2: expected LOW-HIGH with LOW <= HIGH")
// for an empty, malformed, reversed, repeated or too large id (ids 0 .. sim::kMaxUavCount - 1).
std::vector<int> parse_uav_ids(const std::string& text);

// "uav_id = 0 OR uav_id = 3": ids for log lines.
std::string filter_expression(const std::vector<int>& ids);

// "9 12": ids for log lines.
std::string id_list(const std::vector<int>& ids);

// "0,1,5" and "0-49,60" (runs of three or more consecutive ids as ranges): the served ids in
// an agent's participant name.
std::string compact_id_list(const std::vector<int>& ids);

}  // namespace isac::uav
