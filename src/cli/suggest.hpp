#pragma once
// Suggestions for a mistyped command line (CLI11 names what it did not expect, but not what
// was meant): the known subcommand or option nearest to each unknown word, by edit distance,
// and the new names of renamed options. For src/cli/main.cpp only (it links CLI11).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <functional>
#include <string>
#include <vector>

#include <fmt/format.h>

namespace tremor::cli {

// The optimal-string-alignment distance: insertions, deletions, substitutions and swaps of
// two neighbouring characters, each counting 1 ("--overwirte" is 1 from "--overwrite").
inline std::size_t edit_distance(const std::string& a, const std::string& b) {
  const std::size_t n = a.size(), m = b.size();
  std::vector<std::vector<std::size_t>> d(n + 1, std::vector<std::size_t>(m + 1, 0));
  for (std::size_t i = 0; i <= n; ++i) d[i][0] = i;
  for (std::size_t j = 0; j <= m; ++j) d[0][j] = j;
  for (std::size_t i = 1; i <= n; ++i)
    for (std::size_t j = 1; j <= m; ++j) {
      const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
      d[i][j] = std::min({d[i - 1][j] + 1, d[i][j - 1] + 1, d[i - 1][j - 1] + cost});
      if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1])
        d[i][j] = std::min(d[i][j], d[i - 2][j - 2] + 1);
    }
  return d[n][m];
}

// The name of `names` nearest to `word`: within a third of the word's length (at least 1
// edit), or the one name the word begins; "" when none is, or two are equally near.
inline std::string closest_name(const std::string& word, const std::vector<std::string>& names) {
  std::vector<std::string> prefixed;
  for (const std::string& n : names)
    if (word.size() >= 3 && n.size() > word.size() && n.compare(0, word.size(), word) == 0) prefixed.push_back(n);
  if (prefixed.size() == 1) return prefixed.front();
  const std::size_t limit = std::max<std::size_t>(1, word.size() / 3);
  std::string best;
  std::size_t best_distance = limit + 1;
  bool tie = false;
  for (const std::string& n : names) {
    const std::size_t distance = edit_distance(word, n);
    if (distance < best_distance) {
      best = n;
      best_distance = distance;
      tie = false;
    } else if (distance == best_distance && n != best) {
      tie = true;
    }
  }
  return best_distance <= limit && !tie ? best : std::string();
}

// Options that have another name now; the hint says which and why.
struct RenamedOption {
  const char* subcommand;
  const char* name;
  const char* hint;
};
inline constexpr RenamedOption kRenamedOptions[] = {
    {"model", "--out", "the profile file is --file FILE.h5|FILE.csv (--out names a directory wherever it is taken)"},
    {"model", "-o", "the profile file is --file FILE.h5|FILE.csv (--out names a directory wherever it is taken)"},
    {"export", "--out", "the exported file is --file FILE (--out names a directory wherever it is taken)"},
    {"export", "-o", "the exported file is --file FILE (--out names a directory wherever it is taken)"},
    {"model", "--points",
     "the grid's nodes are --grid-points N (--points names campaign points, as in validate-model)"},
};

// A token that is a number ("-1", "-2.5e-3"): a value, not an option.
inline bool is_number(const std::string& token) {
  char* end = nullptr;
  std::strtod(token.c_str(), &end);
  return end != token.c_str() && *end == '\0';
}

// Every option name of `app` as typed: --long and -s, with --help.
inline std::vector<std::string> option_names(const CLI::App& app) {
  std::vector<std::string> names{"--help"};
  for (const CLI::Option* o : app.get_options()) {
    for (const std::string& l : o->get_lnames()) names.push_back("--" + l);
    for (const std::string& s : o->get_snames()) names.push_back("-" + s);
  }
  return names;
}

// One line per unknown subcommand or option of the command line argv (after a parse error):
// what was meant, when a known name is near.
inline std::vector<std::string> suggestions(const CLI::App& app, int argc, const char* const* argv) {
  std::vector<std::string> out;
  const std::vector<const CLI::App*> subcommands = app.get_subcommands(std::function<bool(const CLI::App*)>());
  std::vector<std::string> subcommand_names;
  for (const CLI::App* s : subcommands) subcommand_names.push_back(s->get_name());
  const CLI::App* sub = nullptr;
  int k = 1;
  for (; k < argc; ++k) {
    const std::string token = argv[k];
    if (!token.empty() && token[0] == '-') continue;
    for (const CLI::App* s : subcommands)
      if (s->get_name() == token) sub = s;
    if (sub == nullptr) {
      const std::string near = closest_name(token, subcommand_names);
      out.push_back(near.empty()
                        ? fmt::format("tremor: '{}' is not a subcommand: `tremor --help` lists them", token)
                        : fmt::format("tremor: '{}' is not a subcommand; did you mean `tremor {}`?", token, near));
      return out;
    }
    break;
  }
  if (sub == nullptr) return out;
  const std::vector<std::string> names = option_names(*sub);
  for (++k; k < argc; ++k) {
    const std::string token = argv[k];
    if (token == "--") break;
    if (token.size() < 2 || token[0] != '-' || is_number(token)) continue;
    // "--name=value" and "-tVALUE" (a short option's value may follow it directly) name "--name" and "-t".
    const std::string name = token[1] == '-' ? token.substr(0, token.find('=')) : token.substr(0, 2);
    if (std::find(names.begin(), names.end(), name) != names.end()) continue;
    bool renamed = false;
    for (const RenamedOption& r : kRenamedOptions)
      if (sub->get_name() == r.subcommand && name == r.name) {
        out.push_back(fmt::format("tremor {}: {} is not an option: {}", r.subcommand, name, r.hint));
        renamed = true;
      }
    if (renamed) continue;
    // One letter is too little to guess from: an unknown short option gets the list.
    const std::string near = token[1] == '-' ? closest_name(name, names) : std::string();
    out.push_back(near.empty()
                      ? fmt::format("tremor {}: {} is not an option: `tremor {} --help` lists them", sub->get_name(),
                                    name, sub->get_name())
                      : fmt::format("tremor {}: {} is not an option; did you mean {}?", sub->get_name(), name, near));
  }
  return out;
}

}  // namespace tremor::cli
