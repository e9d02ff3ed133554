// Golden outputs (issue 12 acceptance): the JSON documents that `bumpless simulate --json`,
// `bumpless compare --json` and `bumpless commission` (report.json) write on the default
// scenario, compared with the ones captured from main before the library redesign
// (tests/apps/golden/*.json, tests/apps/golden/README.md says how they were made).
//
// Two documents agree when
//   - they have the same keys, in any order, modulo the renames of the "Changelog" table of
//     README.md (a golden key `old` of output `doc` is looked up as `new`; a row whose old key
//     is "(new)" names a key added since), and no key more; every row of that table must
//     rename a key of its golden document, or name an added key that the output has. An old
//     key renamed by several rows (a unit that depends on the row, e.g. rms_error ->
//     rms_error_m under position, rms_error_N under force) is looked up as the first of its new
//     keys the output has with a value that is not null, else the first it has, and the others
//     it has are not extra keys. An old key "parent.key" renames `key` only in the objects of
//     the array or object `parent`; a new key "(removed)" names a golden key dropped since
//     (e.g. a unit now in the key names);
//   - their arrays have the same length and agree element by element;
//   - their numbers agree to |a - b| <= kRelativeTolerance * max(|a|, |b|) (so integers and
//     zero exactly);
//   - their strings, booleans and nulls are equal;
// apart from the keys named in kIgnoredKeys, whose values are not results of the computation
// (the toolkit's version and commit, file hashes, file paths and the command line echoed).
#pragma once

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace bumpless::app::testing {

/// Numbers are equal to 1e-9 relative: the outputs are deterministic (same inputs, same seeds,
/// same bits on one build), and 1e-9 leaves room only for a changed order of floating-point
/// operations, not for a changed result. report.json prints 6 significant digits, so there a
/// changed number shows as a changed digit.
inline constexpr double kRelativeTolerance = 1e-9;

/// Keys skipped by name, wherever they are: version, commit, hashes, paths, the command line.
inline const std::set<std::string>& IgnoredKeys() {
  static const std::set<std::string> keys = {
      "bumpless_version", "git_commit", "log_sha256", "sha256", "scenario", "csv", "log", "path",
      "command"};
  return keys;
}

/// One row of README.md's changelog table: in output `document`, key `from` is now `to`.
struct Rename {
  std::string document;  // "simulate --json", "compare --json", "commission report.json"
  std::string from;
  std::string to;
};

/// The rows of the table under "## Changelog" in `readme` (markdown rows
/// "| `document` | `old` | `new` | why |"; the header and separator rows are skipped).
inline std::vector<Rename> ReadRenames(const std::string& readme) {
  std::istringstream in(readme);
  std::string line;
  bool inside = false;
  std::vector<Rename> out;
  auto cell = [](const std::string& row, std::size_t index) {
    std::size_t begin = 0;
    for (std::size_t i = 0; i <= index; ++i) begin = row.find('|', begin) + 1;
    const std::size_t end = row.find('|', begin);
    std::string c = row.substr(begin, end - begin);
    c.erase(std::remove(c.begin(), c.end(), '`'), c.end());
    const std::size_t first = c.find_first_not_of(' ');
    const std::size_t last = c.find_last_not_of(' ');
    return first == std::string::npos ? std::string() : c.substr(first, last - first + 1);
  };
  while (std::getline(in, line)) {
    if (line.starts_with("## ")) {
      inside = line == "## Changelog";
      continue;
    }
    if (!inside || !line.starts_with("| `")) continue;
    if (std::count(line.begin(), line.end(), '|') < 4) continue;
    out.push_back({cell(line, 0), cell(line, 1), cell(line, 2)});
  }
  return out;
}

/// Compares `actual` with `golden` (rules above); every difference is appended to `errors` as
/// "<JSON path>: <what>". `used` collects the renames applied ("from" keys).
class GoldenComparison {
 public:
  GoldenComparison(const std::string& document, const std::vector<Rename>& renames)
      : document_(document) {
    for (const Rename& r : renames) {
      if (r.document != document) continue;
      if (r.from == kAddedKey) {
        added_.insert(r.to);
      } else {
        renames_[r.from].push_back(r.to);
      }
    }
  }

  /// The old key of a changelog row that names a key added since the capture.
  static constexpr const char* kAddedKey = "(new)";
  /// The new key of a changelog row that names a golden key dropped since the capture.
  static constexpr const char* kRemovedKey = "(removed)";

  void Compare(const nlohmann::json& golden, const nlohmann::json& actual,
               const std::string& path = "") {
    if (golden.is_object()) {
      if (!actual.is_object()) return Error(path, "expected an object, got " + actual.dump());
      std::set<std::string> expected;
      const std::string parent = ParentName(path);
      for (const auto& [key, value] : golden.items()) {
        auto rename = renames_.find(parent + "." + key);
        if (rename == renames_.end()) rename = renames_.find(key);
        std::string name = key;
        if (rename != renames_.end()) {
          const std::vector<std::string>& to = rename->second;
          if (to.front() == kRemovedKey) {
            used_.insert(rename->first + " -> " + to.front());
            continue;
          }
          name = to.front();
          bool chosen = false;
          for (const std::string& candidate : to) {
            if (!actual.contains(candidate)) continue;
            expected.insert(candidate);
            if (!chosen && !actual.at(candidate).is_null()) {
              name = candidate;
              chosen = true;
            }
          }
          if (!chosen) {
            for (const std::string& candidate : to) {
              if (actual.contains(candidate)) {
                name = candidate;
                break;
              }
            }
          }
          used_.insert(rename->first + " -> " + name);
        }
        expected.insert(name);
        if (!actual.contains(name)) {
          Error(path + "." + name, rename == renames_.end()
                                       ? "missing (a key of the golden output)"
                                       : "missing (renamed from '" + key + "')");
          continue;
        }
        if (IgnoredKeys().contains(key)) continue;
        Compare(value, actual.at(name), path + "." + name);
      }
      for (const auto& [key, value] : actual.items()) {
        if (expected.contains(key)) continue;
        if (added_.contains(key)) {
          used_added_.insert(key);
        } else {
          Error(path + "." + key, "a key the golden output lacks");
        }
      }
    } else if (golden.is_array()) {
      if (!actual.is_array()) return Error(path, "expected an array, got " + actual.dump());
      if (golden.size() != actual.size()) {
        return Error(path, "expected " + std::to_string(golden.size()) + " elements, got " +
                               std::to_string(actual.size()));
      }
      for (std::size_t i = 0; i < golden.size(); ++i) {
        Compare(golden[i], actual[i], path + "[" + std::to_string(i) + "]");
      }
    } else if (golden.is_number()) {
      if (!actual.is_number()) return Error(path, "expected a number, got " + actual.dump());
      const double a = golden.get<double>();
      const double b = actual.get<double>();
      if (!(std::abs(a - b) <= kRelativeTolerance * std::max(std::abs(a), std::abs(b)))) {
        std::ostringstream msg;
        msg.precision(17);
        msg << "expected " << a << ", got " << b;
        Error(path, msg.str());
      }
    } else if (golden != actual) {
      Error(path, "expected " + golden.dump() + ", got " + actual.dump());
    }
  }

  /// Differences found so far, one per line.
  const std::vector<std::string>& errors() const { return errors_; }
  /// Renames of this document's table rows that matched no key of the golden output.
  std::vector<std::string> UnusedRenames() const {
    std::vector<std::string> out;
    for (const auto& [from, to] : renames_) {
      for (const std::string& t : to) {
        if (!used_.contains(from + " -> " + t)) out.push_back(from + " -> " + t);
      }
    }
    for (const std::string& key : added_) {
      if (!used_added_.contains(key)) out.push_back(std::string(kAddedKey) + " -> " + key);
    }
    return out;
  }

 private:
  void Error(const std::string& path, const std::string& what) {
    errors_.push_back(document_ + " " + (path.empty() ? "(root)" : path) + ": " + what);
  }

  /// The key holding the object at `path`: ".a.phases[2]" -> "phases", ".a.b" -> "b".
  static std::string ParentName(std::string path) {
    while (!path.empty() && path.back() == ']') path.erase(path.rfind('['));
    const std::size_t dot = path.rfind('.');
    return dot == std::string::npos ? path : path.substr(dot + 1);
  }

  std::string document_;
  std::map<std::string, std::vector<std::string>> renames_;  // old key -> new keys, in order
  std::set<std::string> used_;                               // "old -> new" applied
  std::set<std::string> added_;                              // keys added since the capture
  std::set<std::string> used_added_;                         // ... that the output has
  std::vector<std::string> errors_;
};

inline nlohmann::json ReadJsonFile(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
}

/// Compares the JSON file `actual` with tests/apps/golden/`golden_name` under the renames of
/// `document` in README.md's changelog (gtest expectations); a copy of the actual output is
/// kept in the test's working directory (golden-actual/) to diff.
inline void ExpectGolden(const std::string& document, const std::string& golden_name,
                         const std::filesystem::path& actual) {
  const std::string golden_file = BUMPLESS_SOURCE_DIR "/tests/apps/golden/" + golden_name;
  const nlohmann::json golden = ReadJsonFile(golden_file);
  ASSERT_FALSE(golden.is_discarded()) << golden_file;
  const nlohmann::json output = ReadJsonFile(actual.string());
  ASSERT_FALSE(output.is_discarded()) << actual;
  std::filesystem::create_directories("golden-actual");
  std::filesystem::copy_file(actual, "golden-actual/" + golden_name,
                             std::filesystem::copy_options::overwrite_existing);
  std::ifstream readme(BUMPLESS_SOURCE_DIR "/README.md");
  const std::string text((std::istreambuf_iterator<char>(readme)),
                         std::istreambuf_iterator<char>());
  GoldenComparison comparison(document, ReadRenames(text));
  comparison.Compare(golden, output);
  EXPECT_THAT(comparison.errors(), ::testing::IsEmpty())
      << "the output differs from " << golden_file
      << "; a change that legitimately changes it updates the golden file (with the reason "
         "in the commit) or, for a renamed key, README.md's changelog table";
  EXPECT_THAT(comparison.UnusedRenames(), ::testing::IsEmpty())
      << "README.md's changelog renames keys that " << golden_name << " does not have";
}

}  // namespace bumpless::app::testing
