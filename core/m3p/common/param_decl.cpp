#include "m3p/common/param_decl.hpp"

#include <cmath>

#include "m3p/common/format.hpp"
#include "m3p/common/tolerant_xml.hpp"

namespace m3p {

std::string ParamRealText(double v) { return Format("%.17g", v); }

bool ParseParamReal(const std::string& text, double* out) {
  const std::optional<double> v = ParseDouble(text);
  if (!v || !std::isfinite(*v)) return false;
  *out = *v;
  return true;
}

bool ParseParamInteger(const std::string& text, long long* out) {
  const std::optional<double> v = ParseDouble(text);  // accepts "1e3" as a count
  if (!v || !std::isfinite(*v) || std::floor(*v) != *v || std::abs(*v) > 9.0e15) return false;
  *out = static_cast<long long>(*v);
  return true;
}

bool ParseParamBool(const std::string& text, bool* out) {
  if (text == "true" || text == "yes" || text == "on" || text == "1") return *out = true, true;
  if (text == "false" || text == "no" || text == "off" || text == "0") return *out = false, true;
  return false;
}

std::string ParamSpec::Expected() const {
  const std::string u = unit.empty() ? std::string() : " [" + unit + "]";
  switch (kind) {
    case ParamKind::kReal:
      return Format("a number in [%g, %g]", min, max) + u;
    case ParamKind::kInt:
      return Format("an integer in [%.0f, %.0f]", min, max) + u;
    case ParamKind::kBool:
      return "true or false";
    case ParamKind::kChoice: {
      std::string s = "one of ";
      for (std::size_t i = 0; i < choices.size(); ++i) s += (i ? ", " : "") + choices[i];
      return s;
    }
  }
  return "a value";
}

}  // namespace m3p
