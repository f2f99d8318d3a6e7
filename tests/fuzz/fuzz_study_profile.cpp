// libFuzzer target: m3p::fuzz::StudyProfile (see fuzz_entries.hpp for the contract and profiles/HARDENING.md for
// how to run it).

#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_entries.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  m3p::fuzz::SilenceWarnings();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  m3p::fuzz::StudyProfile(std::string(reinterpret_cast<const char*>(data), size));
  return 0;
}
