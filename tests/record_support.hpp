#pragma once
// Episode records compared in tests: the JSON record (m3p run --json's) without what measures time.

#include <nlohmann/json.hpp>
#include <string>

namespace m3p::test {

/// Removes every key ending in "_s" (seconds), recursively.
inline void StripTimings(nlohmann::json* j) {
  if (j->is_object()) {
    for (auto it = j->begin(); it != j->end();) {
      const std::string& k = it.key();
      if (k.size() > 2 && k.compare(k.size() - 2, 2, "_s") == 0) {
        it = j->erase(it);
      } else {
        StripTimings(&it.value());
        ++it;
      }
    }
  } else if (j->is_array()) {
    for (nlohmann::json& x : *j) StripTimings(&x);
  }
}

/// The record's text parsed, its timings removed.
inline nlohmann::json TimingFree(const std::string& record) {
  nlohmann::json j = nlohmann::json::parse(record);
  StripTimings(&j);
  return j;
}

}  // namespace m3p::test
