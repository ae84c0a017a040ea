#pragma once
// A small JSON object builder for the reports (analyze, collapse, model, validate-model):
// keys in insertion order, non-finite numbers as null (json_number), strings escaped
// (json_string). Host code only.
#include <cstdint>
#include <string>
#include <vector>

#include "src/analysis/report.hpp"
#include "src/analysis/statistics.hpp"

namespace tremor::analysis {

// "[a, b, ...]" of numbers (null for non-finite ones).
inline std::string json_array(const std::vector<double>& values) {
  std::string out = "[";
  for (std::size_t i = 0; i < values.size(); ++i) out += (i == 0 ? "" : ", ") + json_number(values[i]);
  return out + "]";
}

// "[item, item, ...]" of already formatted JSON values.
inline std::string json_list(const std::vector<std::string>& items, const char* separator = ",\n  ") {
  std::string out = "[";
  for (std::size_t i = 0; i < items.size(); ++i) out += (i ? separator : "") + items[i];
  return out + "]";
}

struct JsonObject {
  std::string text;
  void raw(const std::string& key, const std::string& value) {
    text += (text.empty() ? "" : ", ") + json_string(key) + ": " + value;
  }
  void number(const std::string& key, double value) { raw(key, json_number(value)); }
  void integer(const std::string& key, std::int64_t value) { raw(key, std::to_string(value)); }
  void boolean(const std::string& key, bool value) { raw(key, value ? "true" : "false"); }
  void string(const std::string& key, const std::string& value) { raw(key, json_string(value)); }
  // {"value": v, "error": e}
  void estimate(const std::string& key, Estimate e) {
    JsonObject o;
    o.number("value", e.value);
    o.number("error", e.error);
    raw(key, o.str());
  }
  void array(const std::string& key, const std::vector<double>& values) { raw(key, json_array(values)); }
  std::string str() const { return "{" + text + "}"; }
};

}  // namespace tremor::analysis
