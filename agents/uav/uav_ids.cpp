#include "agents/uav/uav_ids.hpp"

#include <algorithm>
#include <set>
#include <sstream>
#include <stdexcept>

#include "services/sim/config.hpp"

namespace isac::uav {

namespace {

// An item of --uav as error messages name it ("" shown as a pair of quotes).
std::string quoted_item(const std::string& item) { return item.empty() ? "\"\"" : item; }

// The id `text` (one end of an item), or -1 when it is not a decimal integer in [0, kMaxUavCount).
int uav_id_of(const std::string& text) {
  if (text.empty() || text.size() > 4 ||
      !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return -1;
  const int id = std::stoi(text);
  return id < sim::kMaxUavCount ? id : -1;
}

}  // namespace

std::vector<int> parse_uav_ids(const std::string& text) {
  const std::string max_id = std::to_string(sim::kMaxUavCount - 1);
  std::vector<int> ids;
  std::set<int> seen;
  std::stringstream in(text);
  std::string item;
  bool any = false;
  while (std::getline(in, item, ',')) {
    any = true;
    const size_t dash = item.find('-');
    int low = -1, high = -1;
    if (dash == std::string::npos) {
      low = high = uav_id_of(item);
      if (low < 0) {
        throw std::invalid_argument(quoted_item(item) + ": expected an id from 0 to " + max_id +
                                    " (a scenario has at most " + std::to_string(sim::kMaxUavCount) +
                                    " UAVs) or a range LOW-HIGH");
      }
    } else {
      low = uav_id_of(item.substr(0, dash));
      high = uav_id_of(item.substr(dash + 1));
      if (low < 0 || high < 0) {
        throw std::invalid_argument(quoted_item(item) + ": expected LOW-HIGH with ids from 0 to " + max_id);
      }
      if (low > high) throw std::invalid_argument(item + ": expected LOW-HIGH with LOW <= HIGH");
    }
    for (int id = low; id <= high; ++id) {
      if (!seen.insert(id).second) {
        throw std::invalid_argument(item + ": UAV id = " + std::to_string(id) +
                                    ": expected distinct ids (given twice)");
      }
      ids.push_back(id);
    }
  }
  if (!any || (!text.empty() && text.back() == ',')) {
    throw std::invalid_argument(quoted_item(text) + ": expected ID[,ID...] with ids or ranges LOW-HIGH");
  }
  return ids;
}

std::string filter_expression(const std::vector<int>& ids) {
  std::string e;
  for (int id : ids) {
    if (!e.empty()) e += " OR ";
    e += "uav_id = ";
    e += std::to_string(id);
  }
  return e;
}

// "9 12": ids for log lines.
std::string id_list(const std::vector<int>& ids) {
  std::string text;
  for (int id : ids) {
    if (!text.empty()) text += ' ';
    text += std::to_string(id);
  }
  return text;
}

std::string compact_id_list(const std::vector<int>& ids) {
  std::string text;
  for (size_t i = 0; i < ids.size();) {
    size_t j = i;
    while (j + 1 < ids.size() && ids[j + 1] == ids[j] + 1) ++j;
    if (!text.empty()) text += ',';
    if (j - i >= 2) {
      text += std::to_string(ids[i]) + "-" + std::to_string(ids[j]);
      i = j + 1;
    } else {
      text += std::to_string(ids[i]);
      ++i;
    }
  }
  return text;
}

}  // namespace isac::uav
