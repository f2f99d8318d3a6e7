#pragma once
// Errors for bad user input. Three tiers of checks in m3p (as in Drake): assert() for internal
// invariants in debug builds, M3P_CHECK for always-on invariants (a bug if it fires), and
// InputError for bad input, which the command line reports as one line and exit code 2.

#include <stdexcept>
#include <string>

namespace m3p {

/// Bad user input: names the source (file), the field and what was expected.
class InputError : public std::runtime_error {
 public:
  InputError(const std::string& source, const std::string& field, const std::string& expected)
      : std::runtime_error(source + ": " + (field.empty() ? std::string() : field + ": ") + expected),
        source_(source),
        field_(field),
        expected_(expected) {}
  const std::string& source() const { return source_; }
  const std::string& field() const { return field_; }
  const std::string& expected() const { return expected_; }

 private:
  std::string source_;
  std::string field_;
  std::string expected_;
};

/// An always-on invariant: a failure is a bug in m3p, not bad input.
class InvariantError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

}  // namespace m3p

#define M3P_STRINGIFY_(x) #x
#define M3P_STRINGIFY(x) M3P_STRINGIFY_(x)
#define M3P_CHECK(cond, msg)                                                                                  \
  do {                                                                                                        \
    if (!(cond)) throw ::m3p::InvariantError(std::string(__FILE__ ":" M3P_STRINGIFY(__LINE__) ": ") + (msg)); \
  } while (0)
