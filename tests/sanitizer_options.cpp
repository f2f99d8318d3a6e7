// Linked into every GoogleTest executable of the sanitizer build (tests/CMakeLists.txt): UBSan's
// options, which its runtime reads from this function before UBSAN_OPTIONS (the discovered tests get
// one environment variable only, LeakSanitizer's suppressions).
extern "C" __attribute__((visibility("default"), used)) const char* __ubsan_default_options() {
  return "print_stacktrace=1";
}
