#pragma once
// Parameters declared beside the structs they configure (OMPL's declareParam, Drake's Serialize): a
// module declares the fields of its parameter struct once, with their name, unit, valid range (or
// choices) and one line of documentation, next to the struct (e.g. RrtStarParamDecls() in
// planning/rrt_star.hpp); sim/params.cpp mounts every module's declarations under a prefix ("rrt.")
// into the one list of an episode's configuration, which studies, `m3p run --set`, error messages,
// the results database and the report read.
//
//   const ParamDecls<RrtStarParams>& RrtStarParamDecls() {
//     static const ParamDecls<RrtStarParams> d = [] {
//       ParamDecls<RrtStarParams> d;
//       d.Int("iterations", "", 1, 1e7, "RRT* iteration budget", &RrtStarParams::iterations);
//       return d;
//     }();
//     return d;
//   }
//
// Defaults are the structs' own initialisers (one source of truth). Values are read from text and
// checked against the declared range; reals round-trip as %.17g.

#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace m3p {

enum class ParamKind { kReal, kInt, kBool, kChoice };

/// What every declared parameter says of itself, whatever struct it configures.
struct ParamSpec {
  std::string name;  ///< dotted once mounted, e.g. "rollout.c_fail"
  ParamKind kind = ParamKind::kReal;
  std::string unit;  ///< "m", "s", "rad", "m/s", "" (dimensionless or a count)
  double min = 0.0;  ///< valid closed range for kReal and kInt
  double max = 0.0;
  std::vector<std::string> choices;  ///< kChoice
  std::string doc;
  /// false: the parameter changes how fast, never what (a task grain); a registry test checks that it
  /// changes no record (tests/param_registry_test.cpp), where every other parameter must change one.
  bool changes_results = true;
  /// A value that, set instead of the default, should change the probe corpus' records (the registry
  /// test); empty: derived from the kind and range.
  std::string probe;

  /// "a number in [0, 1e+06] (m)" and the like, for error messages and the docs.
  std::string Expected() const;
};

/// One declared field of a struct S.
template <typename S>
struct FieldParam : ParamSpec {
  std::function<std::string(const S&)> get;         ///< the field's value as canonical text
  std::function<bool(S*, const std::string&)> set;  ///< parses, checks and stores; false: invalid
};

// Value parsing shared by every declaration (exactly one value: the whole text, no trailing garbage).
std::string ParamRealText(double v);
bool ParseParamReal(const std::string& text, double* out);
bool ParseParamInteger(const std::string& text, long long* out);  ///< accepts "1e3" as a count
bool ParseParamBool(const std::string& text, bool* out);          ///< true/false, yes/no, on/off, 1/0

template <typename S>
class ParamDecls {
 public:
  template <typename T>
  using Access = T& (*)(S&);

  ParamDecls& Real(std::string name, std::string unit, double lo, double hi, std::string doc, double S::*field) {
    return Real(std::move(name), std::move(unit), lo, hi, std::move(doc), Bind(field));
  }
  ParamDecls& Real(std::string name, std::string unit, double lo, double hi, std::string doc,
                   std::function<double&(S&)> field) {
    FieldParam<S>& p = Add(std::move(name), ParamKind::kReal, std::move(unit), lo, hi, std::move(doc));
    p.get = [field](const S& s) { return ParamRealText(field(const_cast<S&>(s))); };
    p.set = [field, lo, hi](S* s, const std::string& text) {
      double v = 0.0;
      if (!ParseParamReal(text, &v) || v < lo || v > hi) return false;
      field(*s) = v;
      return true;
    };
    return *this;
  }

  template <typename Int>
  ParamDecls& Integer(std::string name, std::string unit, double lo, double hi, std::string doc, Int S::*field) {
    return Integer<Int>(std::move(name), std::move(unit), lo, hi, std::move(doc), Bind(field));
  }
  template <typename Int>
  ParamDecls& Integer(std::string name, std::string unit, double lo, double hi, std::string doc,
                      std::function<Int&(S&)> field) {
    FieldParam<S>& p = Add(std::move(name), ParamKind::kInt, std::move(unit), lo, hi, std::move(doc));
    p.get = [field](const S& s) { return std::to_string(field(const_cast<S&>(s))); };
    p.set = [field, lo, hi](S* s, const std::string& text) {
      long long v = 0;
      if (!ParseParamInteger(text, &v) || static_cast<double>(v) < lo || static_cast<double>(v) > hi) return false;
      field(*s) = static_cast<Int>(v);
      return true;
    };
    return *this;
  }
  ParamDecls& Int(std::string name, std::string unit, double lo, double hi, std::string doc, int S::*field) {
    return Integer<int>(std::move(name), std::move(unit), lo, hi, std::move(doc), field);
  }
  ParamDecls& Size(std::string name, std::string unit, double lo, double hi, std::string doc, std::size_t S::*field) {
    return Integer<std::size_t>(std::move(name), std::move(unit), lo, hi, std::move(doc), field);
  }

  ParamDecls& Bool(std::string name, std::string doc, bool S::*field) {
    return Bool(std::move(name), std::move(doc), Bind(field));
  }
  ParamDecls& Bool(std::string name, std::string doc, std::function<bool&(S&)> field) {
    FieldParam<S>& p = Add(std::move(name), ParamKind::kBool, "", 0, 1, std::move(doc));
    p.get = [field](const S& s) { return std::string(field(const_cast<S&>(s)) ? "true" : "false"); };
    p.set = [field](S* s, const std::string& text) {
      bool v = false;
      if (!ParseParamBool(text, &v)) return false;
      field(*s) = v;
      return true;
    };
    return *this;
  }

  ParamDecls& Choice(std::string name, std::vector<std::string> choices, std::string doc, std::string S::*field) {
    return Choice(std::move(name), std::move(choices), std::move(doc), Bind(field));
  }
  ParamDecls& Choice(std::string name, std::vector<std::string> choices, std::string doc,
                     std::function<std::string&(S&)> field) {
    FieldParam<S>& p = Add(std::move(name), ParamKind::kChoice, "", 0, 0, std::move(doc));
    p.choices = choices;
    p.get = [field](const S& s) { return field(const_cast<S&>(s)); };
    p.set = [field, choices](S* s, const std::string& text) {
      for (const std::string& c : choices)
        if (c == text) {
          field(*s) = text;
          return true;
        }
      return false;
    };
    return *this;
  }

  /// A choice bound to an enum field: `names` lists (text, value) in the documented order.
  template <typename E>
  ParamDecls& Enum(std::string name, std::vector<std::pair<std::string, E>> names, std::string doc, E S::*field) {
    FieldParam<S>& p = Add(std::move(name), ParamKind::kChoice, "", 0, 0, std::move(doc));
    for (const auto& [text, value] : names) p.choices.push_back(text);
    p.get = [field, names](const S& s) {
      for (const auto& [text, value] : names)
        if (value == s.*field) return text;
      return std::string("?");
    };
    p.set = [field, names](S* s, const std::string& text) {
      for (const auto& [t, value] : names)
        if (t == text) {
          s->*field = value;
          return true;
        }
      return false;
    };
    return *this;
  }

  /// Marks the last declaration as changing no result (ParamSpec::changes_results).
  ParamDecls& ComputeOnly() {
    items_.back().changes_results = false;
    return *this;
  }
  /// Sets the last declaration's probe value (ParamSpec::probe).
  ParamDecls& Probe(std::string value) {
    items_.back().probe = std::move(value);
    return *this;
  }

  /// Every declaration of `sub`, named prefix + its name, on the sub-struct `access` returns.
  template <typename Sub>
  ParamDecls& Mount(const std::string& prefix, Sub& (*access)(S&), const ParamDecls<Sub>& sub) {
    for (const FieldParam<Sub>& q : sub.items()) {
      FieldParam<S> p;
      static_cast<ParamSpec&>(p) = q;
      p.name = prefix + q.name;
      const auto get = q.get;
      const auto set = q.set;
      p.get = [access, get](const S& s) { return get(access(const_cast<S&>(s))); };
      p.set = [access, set](S* s, const std::string& text) { return set(&access(*s), text); };
      items_.push_back(std::move(p));
    }
    return *this;
  }

  const std::vector<FieldParam<S>>& items() const { return items_; }

 private:
  template <typename T>
  static std::function<T&(S&)> Bind(T S::*field) {
    return [field](S& s) -> T& { return s.*field; };
  }
  FieldParam<S>& Add(std::string name, ParamKind kind, std::string unit, double lo, double hi, std::string doc) {
    FieldParam<S> p;
    p.name = std::move(name);
    p.kind = kind;
    p.unit = std::move(unit);
    p.min = lo;
    p.max = hi;
    p.doc = std::move(doc);
    items_.push_back(std::move(p));
    return items_.back();
  }
  std::vector<FieldParam<S>> items_;
};

}  // namespace m3p
