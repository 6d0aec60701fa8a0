// Every relative link of README.md and docs/**/*.md names a file of the checkout, and every
// `#anchor` names a heading of its page (GitHub's slug: lower case, spaces to '-', other
// punctuation and non-ASCII characters dropped), so moving a passage cannot leave a dead link.
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace {

namespace fs = std::filesystem;

// The whole text of a file (empty when it cannot be read).
std::string read_file(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// GitHub's anchor of a heading's text, for ASCII headings.
std::string slug(const std::string& heading) {
  std::string out;
  for (unsigned char c : heading) {
    if (std::isalnum(c)) {
      out += static_cast<char>(std::tolower(c));
    } else if (c == ' ' || c == '-') {
      out += '-';
    } else if (c == '_') {
      out += '_';
    }
  }
  return out;
}

// The anchors of every heading of a page (headings inside fenced code skipped).
std::set<std::string> anchors_of(const fs::path& page) {
  std::set<std::string> anchors;
  std::istringstream in(read_file(page));
  std::string line;
  bool in_code = false;
  while (std::getline(in, line)) {
    if (line.rfind("```", 0) == 0) in_code = !in_code;
    if (in_code || line.rfind("#", 0) != 0) continue;
    const auto text = line.find_first_not_of('#');
    if (text == std::string::npos || line[text] != ' ') continue;
    anchors.insert(slug(line.substr(text + 1)));
  }
  return anchors;
}

// README.md and every .md file under docs/.
std::vector<fs::path> pages() {
  const fs::path root = ISAC_SOURCE_DIR;
  std::vector<fs::path> out = {root / "README.md"};
  for (const auto& e : fs::recursive_directory_iterator(root / "docs")) {
    if (e.path().extension() == ".md") out.push_back(e.path());
  }
  return out;
}

TEST(DocLinks, SlugIsGitHubs) {
  EXPECT_EQ(slug("Comparison at M = 5, q = 100"), "comparison-at-m--5-q--100");
  EXPECT_EQ(slug("Restarts (Fast DDS 2.9.1)"), "restarts-fast-dds-291");
}

TEST(DocLinks, EveryRelativeLinkAndAnchorExists) {
  static const std::regex link(R"(\]\(([^)\s]+)\))");
  int checked = 0;
  for (const auto& page : pages()) {
    const std::string text = read_file(page);
    for (auto it = std::sregex_iterator(text.begin(), text.end(), link); it != std::sregex_iterator(); ++it) {
      const std::string target = (*it)[1];
      if (target.find("://") != std::string::npos || target.rfind("mailto:", 0) == 0) continue;
      const auto hash = target.find('#');
      const std::string file = target.substr(0, hash);
      const fs::path resolved = file.empty() ? page : page.parent_path() / file;
      EXPECT_TRUE(fs::exists(resolved)) << page << ": link to " << target;
      if (hash != std::string::npos && fs::exists(resolved)) {
        EXPECT_TRUE(anchors_of(resolved).count(target.substr(hash + 1))) << page << ": no heading for " << target;
      }
      ++checked;
    }
  }
  EXPECT_GE(checked, 5);
}

}  // namespace
