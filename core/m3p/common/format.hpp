#pragma once
// Text formatting shared by reports, pictures and error messages.

#include <chrono>
#include <cstdio>
#include <sstream>
#include <string>

namespace m3p {

/// printf-style formatting into a std::string (no truncation).
template <typename... Args>
std::string Format(const char* fmt, Args... args) {
  const int n = std::snprintf(nullptr, 0, fmt, args...);
  if (n <= 0) return {};
  std::string out(static_cast<std::size_t>(n) + 1, '\0');
  std::snprintf(out.data(), out.size(), fmt, args...);
  out.resize(static_cast<std::size_t>(n));
  return out;
}

/// A number as error messages and generated names print it: up to 10 significant digits, no
/// trailing zeros ("0.46", "1e+06").
inline std::string Num(double v) {
  std::ostringstream out;
  out.precision(10);
  out << v;
  return out.str();
}

/// Seconds between two steady-clock instants (the unit of every *_s field of the records).
inline double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace m3p
